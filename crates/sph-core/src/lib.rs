//! Core types of the sph workspace: the [`Real`] scalar trait, dimension checks, the
//! structure-of-arrays [`Particles`] store, the CSR [`NeighborList`], the simulation
//! [`Domain`] (bounded, unbounded or periodic per axis) and the one [`Error`] type; the
//! [`Kernel`] trait, the [`EquationOfState`], the discrete-operator layer
//! ([`operators`]), pair equations over explicit SIMD lanes and their one evaluator
//! ([`lane`], [`equation`], [`terms`]) and the boundary-contributor interface
//! ([`boundary`]) that every formulation and boundary model meets through.
//!
//! Everything here is plain data with validating constructors; the numerical
//! components (kernels, neighbour finders, schemes, boundary models) live in their own
//! crates and meet through these types.
//!
//! ```
//! use sph_core::{Particles, SmoothingLength, Vector};
//!
//! // Four particles of a 2D lattice of spacing 0.1 at rest, density 1000.
//! let dx = 0.1_f64;
//! let x: Vec<Vector<f64, 2>> = (0..4)
//!     .map(|k| Vector::<f64, 2>::new((k % 2) as f64 * dx, (k / 2) as f64 * dx))
//!     .collect();
//! let n = x.len();
//! let particles = Particles::new(
//!     x,
//!     vec![Vector::<f64, 2>::zeros(); n],
//!     vec![1000.0 * dx * dx; n],
//!     vec![1000.0; n],
//!     SmoothingLength::Uniform(1.3 * dx),
//! )?;
//! assert_eq!(particles.len(), 4);
//! # Ok::<(), sph_core::Error>(())
//! ```

pub mod boundary;
mod dim;
mod domain;
mod eos;
pub mod equation;
mod error;
mod fields;
mod kernel;
pub mod lane;
mod neighbor_list;
pub mod operators;
pub mod parallel;
mod particles;
mod permutation;
mod real;
mod state;
pub mod terms;

pub use boundary::{
    BoundaryContext, BoundaryModel, ContributorKind, Contributors, IntegralNeglect, SurfaceClosure,
    TangentialRenormalisation, WallContact, WallShear,
};
pub use dim::{assert_supported_dim, determinant, try_inverse, unit_ball_volume};
pub use domain::{Axis, Domain};
pub use eos::{EquationOfState, sound_speed_for_max_velocity};
pub use error::{Error, Field};
pub use fields::{
    FieldKind, RegisteredField, RegisteredFields, RegisteredFieldsData, permute_strided,
};
pub use kernel::Kernel;
pub use neighbor_list::NeighborList;
pub use particles::{FieldsMut, ParticleFields, Particles, SmoothingLength};
pub use permutation::{Permutation, Permute};
pub use real::Real;
pub use state::{CachedRates, CachedRatesView, SimulationState, SimulationStateView};

/// A column vector of `D` reals: positions, velocities, gradients.
pub type Vector<R, const D: usize> = nalgebra::SVector<R, D>;

/// A `D x D` matrix: correction matrices, velocity gradients, stress.
pub type Matrix<R, const D: usize> = nalgebra::SMatrix<R, D, D>;
