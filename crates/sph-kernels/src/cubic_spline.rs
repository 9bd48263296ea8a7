use sph_core::Real;

use crate::{Kernel, per_dim};

/// The cubic B-spline M4 (Monaghan & Lattanzio 1985), support `2h`:
///
/// ```text
/// f(q) = 1 - 3/2 q^2 + 3/4 q^3     0 <= q < 1
///        1/4 (2 - q)^3             1 <= q < 2
/// sigma_1 = 2/3,  sigma_2 = 10 / (7 pi),  sigma_3 = 1 / pi
/// ```
///
/// Cheap and the historical default; its Shepard sum on a lattice is accurate only for
/// `h/dx >= 1.2` and it is prone to the pairing instability at large `h/dx`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct CubicSpline;

impl<R: Real, const D: usize> Kernel<R, D> for CubicSpline {
    const NAME: &'static str = "cubic spline M4";
    const SUPPORT: f64 = 2.0;

    #[inline(always)]
    fn sigma() -> f64 {
        per_dim::<D>(
            2.0 / 3.0,
            10.0 / (7.0 * std::f64::consts::PI),
            1.0 / std::f64::consts::PI,
        )
    }

    #[inline(always)]
    fn f(q: R) -> R {
        if q < R::one() {
            R::one() - R::of(1.5) * q * q + R::of(0.75) * q * q * q
        } else {
            let t = R::of(2.0) - q;
            R::of(0.25) * t * t * t
        }
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        if q < R::one() {
            q * (R::of(2.25) * q - R::of(3.0))
        } else {
            let t = R::of(2.0) - q;
            R::of(-0.75) * t * t
        }
    }
}
