//! IISPH (Ihmsen, Cornelis, Solenthaler, Horvath & Teschner 2014): the formulation and its
//! equations (`ihmsen2014.rs`), the per-step arrays (`buffers.rs`), the relaxed and
//! Chebyshev-accelerated Jacobi sweeps (`jacobi.rs`) and the faer BiCGSTAB solve
//! (`faer.rs`, with the crate's `faer` feature). The solvers read the buffers and the
//! formulation calls the solvers: the imports run one way.

mod buffers;
#[cfg(feature = "faer")]
mod faer;
mod ihmsen2014;
mod jacobi;

pub use ihmsen2014::{Iisph, IisphSolver};
