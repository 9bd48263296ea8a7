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
//! so the `r -> 0` guard and the support cut-off are written once. Kernels provided:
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
mod wendland;

pub use cubic_spline::CubicSpline;
pub use gaussian::TruncatedGaussian;
pub use lattice::{LatticeSums, lattice_sums};
pub use quintic_spline::QuinticSpline;
pub use wendland::{WendlandC2, WendlandC4, WendlandC6};

use sph_core::{Real, Vector};

/// A radially symmetric smoothing kernel `W(r, h) = sigma_D / h^D f(r / h)` in `D`
/// dimensions.
///
/// Implementors provide the shape (`f`, `df_dq`, `sigma`, [`Kernel::SUPPORT`],
/// [`Kernel::NAME`]); the evaluation methods are derived and should not be overridden.
/// `f` and `df_dq` are only called for `0 <= q <= SUPPORT` (`q` can round up to
/// `SUPPORT` just inside the support radius).
pub trait Kernel<R: Real, const D: usize>:
    Copy + Default + std::fmt::Debug + Send + Sync + 'static
{
    /// A short name for tables and errors.
    const NAME: &'static str;

    /// The support radius in units of `h`: `W = 0` for `r >= SUPPORT h`.
    const SUPPORT: f64;

    /// The normalisation `sigma_D` making the integral of `W` over its support 1.
    fn sigma() -> f64;

    /// The dimensionless profile `f(q)`, for `0 <= q <= SUPPORT`.
    fn f(q: R) -> R;

    /// Its derivative `df/dq`, for `0 <= q <= SUPPORT`.
    fn df_dq(q: R) -> R;

    /// The support radius in units of `h`, as a value of `R`.
    #[inline(always)]
    fn support(&self) -> R {
        R::of(Self::SUPPORT)
    }

    /// The support radius `SUPPORT * h` for a given `h`.
    #[inline(always)]
    fn support_radius(&self, h: R) -> R {
        R::of(Self::SUPPORT) * h
    }

    /// `W(r, h)`.
    #[inline(always)]
    fn w(&self, r: R, h: R) -> R {
        // Compared in r, not q = r / h: r = SUPPORT * h must give 0 even where r / h
        // rounds to just below SUPPORT.
        if r >= R::of(Self::SUPPORT) * h {
            return R::zero();
        }
        R::of(Self::sigma()) / h.powi(D as i32) * Self::f(r / h)
    }

    /// `dW/dr(r, h)`, non-positive for the kernels provided.
    #[inline(always)]
    fn dw_dr(&self, r: R, h: R) -> R {
        if r >= R::of(Self::SUPPORT) * h {
            return R::zero();
        }
        R::of(Self::sigma()) / h.powi(D as i32 + 1) * Self::df_dq(r / h)
    }

    /// `grad_i W(x_i - x_j, h) = dW/dr r_ij / r` with `r_ij = x_i - x_j` and `r = |r_ij|`
    /// passed in (callers have it from the neighbour test).
    ///
    /// Zero for `r <= epsilon h`, where the direction is undefined; antisymmetric in `r_ij`
    /// to the last bit.
    #[inline(always)]
    fn grad(&self, r_ij: &Vector<R, D>, r: R, h: R) -> Vector<R, D> {
        if r <= R::EPSILON * h {
            return Vector::<R, D>::zeros();
        }
        r_ij * (self.dw_dr(r, h) / r)
    }
}

/// Picks a per-dimension constant, rejecting other dimensions at compile time.
#[inline(always)]
pub(crate) const fn per_dim<const D: usize>(d1: f64, d2: f64, d3: f64) -> f64 {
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
}
