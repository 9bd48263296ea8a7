//! Smoothing kernels for SPH, each normalised in 1, 2 and 3 dimensions.
//!
//! A kernel is a zero-sized type that writes only its shape: the dimensionless profile
//! `f(q)` with `q = r / h`, its derivative `df/dq`, the normalisation `sigma_D` and the
//! support radius in units of `h`. The [`Kernel`] trait derives from these
//!
//! ```text
//! W(r, h)      = sigma_D / h^D       f(r / h)             for r < support * h, else 0
//! dW/dr(r, h)  = sigma_D / h^(D + 1) f'(r / h)
//! grad_i W_ij  = dW/dr (r_ij) r_ij / |r_ij|,   r_ij = x_i - x_j,   0 at r_ij = 0
//! ```
//!
//! so the `r -> 0` guard and the support cut-off are written once. The trait itself is
//! defined in `sph-core` (the discrete operators there are generic over it) and re-exported
//! here. Kernels provided:
//! [`CubicSpline`] (M4), [`QuinticSpline`] (M6), [`WendlandC2`], [`WendlandC4`],
//! [`WendlandC6`] and [`TruncatedGaussian`].
//!
//! ```
//! use sph_kernels::{Kernel, WendlandC2, lattice_sums};
//!
//! let h = 0.013_f64;
//! // The kernel vanishes at its support radius 2h and is positive inside it.
//! assert_eq!(<WendlandC2 as Kernel<f64, 3>>::w(&WendlandC2, 2.0 * h, h), 0.0);
//! assert!(<WendlandC2 as Kernel<f64, 3>>::w(&WendlandC2, h, h) > 0.0);
//! // Shepard sum sum_j V_j W_ij on a 2D lattice with h = 1.3 dx.
//! let sums = lattice_sums::<f64, WendlandC2, 2>(WendlandC2, 1.3, [0.0; 2]);
//! assert!((sums.shepard - 1.0).abs() < 0.02);
//! ```

mod cubic_spline;
mod gaussian;
mod lattice;
mod quintic_spline;
mod registry;
mod wendland;

pub use cubic_spline::CubicSpline;
pub use gaussian::TruncatedGaussian;
pub use lattice::{LatticeSums, lattice_sums};
pub use quintic_spline::QuinticSpline;
pub use registry::{KernelKind, KernelVisitor, LatticeTolerance, RegisteredKernel};
pub use wendland::{WendlandC2, WendlandC4, WendlandC6};

pub use sph_core::Kernel;

/// Picks a per-dimension constant (`d1`, `d2` or `d3` for `D = 1, 2, 3`), rejecting other
/// dimensions at compile time: the normalisation `sigma_D` of a kernel written outside this
/// crate, as of the ones in it.
#[inline(always)]
pub const fn per_dim<const D: usize>(d1: f64, d2: f64, d3: f64) -> f64 {
    sph_core::assert_supported_dim::<D>();
    match D {
        1 => d1,
        2 => d2,
        _ => d3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vector;

    #[test]
    fn gradient_is_zero_at_the_origin_and_antisymmetric() {
        let k = CubicSpline;
        let h = 0.7_f64;
        let z = Vector::<f64, 2>::zeros();
        assert_eq!(Kernel::<f64, 2>::grad(&k, &z, 0.0, h), z);
        let r = Vector::<f64, 2>::new(0.31, -0.17);
        let g = Kernel::<f64, 2>::grad(&k, &r, r.norm(), h);
        let gm = Kernel::<f64, 2>::grad(&k, &-r, r.norm(), h);
        assert_eq!(g, -gm);
        assert!(g.dot(&r) < 0.0, "gradient points away from the centre");
    }

    fn pair_matches<K: Kernel<f64, D>, const D: usize>(k: K) {
        let h = 0.37;
        for step in 0..=200 {
            let r = K::SUPPORT * h * step as f64 / 200.0;
            let r_ij = Vector::<f64, D>::from_fn(|a, _| if a == 0 { r } else { 0.0 });
            let (w, g) = k.w_and_grad(&r_ij, r, h);
            let (w0, g0) = (k.w(r, h), k.grad(&r_ij, r, h));
            let scale = k.w(0.0, h);
            assert!(
                (w - w0).abs() <= 1e-14 * scale,
                "{} {D}D r = {r}: {w} vs {w0}",
                K::NAME
            );
            assert!(
                (g - g0).norm() <= 1e-14 * scale / h,
                "{} {D}D r = {r}",
                K::NAME
            );
            assert_eq!(k.w_and_grad(&-r_ij, r, h).1, -g, "antisymmetry");
        }
    }

    #[test]
    fn w_and_grad_agree_with_w_and_grad() {
        fn all<const D: usize>() {
            pair_matches::<_, D>(CubicSpline);
            pair_matches::<_, D>(QuinticSpline);
            pair_matches::<_, D>(WendlandC2);
            pair_matches::<_, D>(WendlandC4);
            pair_matches::<_, D>(WendlandC6);
            pair_matches::<_, D>(TruncatedGaussian);
        }
        all::<1>();
        all::<2>();
        all::<3>();
    }
}
