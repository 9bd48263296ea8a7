use sph_core::Real;

use crate::{Kernel, per_dim};

/// The quintic spline M6 (Morris, Fox & Zhu 1997; Morris 1996), support `3h`:
///
/// ```text
/// f(q) = (3 - q)^5 - 6 (2 - q)^5 + 15 (1 - q)^5,  each term only where its base is positive
/// sigma_1 = 1/120,  sigma_2 = 7 / (478 pi),  sigma_3 = 1 / (120 pi)
/// ```
///
/// The kernel of the Adami, Hu & Adams (2012) hydrostatic tank test.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct QuinticSpline;

#[inline(always)]
fn pow4<R: Real>(t: R) -> R {
    let t2 = t * t;
    t2 * t2
}

impl<R: Real, const D: usize> Kernel<R, D> for QuinticSpline {
    const NAME: &'static str = "quintic spline M6";
    const SUPPORT: f64 = 3.0;

    #[inline(always)]
    fn sigma() -> f64 {
        use std::f64::consts::PI;
        per_dim::<D>(1.0 / 120.0, 7.0 / (478.0 * PI), 1.0 / (120.0 * PI))
    }

    #[inline(always)]
    fn f(q: R) -> R {
        let t3 = R::of(3.0) - q;
        let mut f = pow4(t3) * t3;
        if q < R::of(2.0) {
            let t2 = R::of(2.0) - q;
            f -= R::of(6.0) * pow4(t2) * t2;
        }
        if q < R::one() {
            let t1 = R::one() - q;
            f += R::of(15.0) * pow4(t1) * t1;
        }
        f
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        let mut d = R::of(-5.0) * pow4(R::of(3.0) - q);
        if q < R::of(2.0) {
            d += R::of(30.0) * pow4(R::of(2.0) - q);
        }
        if q < R::one() {
            d -= R::of(75.0) * pow4(R::one() - q);
        }
        d
    }
}
