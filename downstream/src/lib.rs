//! Lucy's kernel (Lucy 1977), written outside the sph workspace against `sph_core::Kernel`.

use sph_core::{Kernel, Real};

/// Lucy's quartic kernel (Lucy 1977) with support `2h`:
///
/// ```text
/// f(q) = (1 + 3q/2) (1 - q/2)^3          0 <= q < 2
/// f'(q) = -3 q (1 - q/2)^2
/// sigma_1 = 5/8,  sigma_2 = 5 / (4 pi),  sigma_3 = 105 / (128 pi)
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct Lucy;

impl<R: Real, const D: usize> Kernel<R, D> for Lucy {
    const NAME: &'static str = "Lucy quartic";
    const SUPPORT: f64 = 2.0;

    fn sigma() -> f64 {
        use std::f64::consts::PI;
        sph_kernels::per_dim::<D>(5.0 / 8.0, 5.0 / (4.0 * PI), 105.0 / (128.0 * PI))
    }

    fn f(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        (R::one() + R::of(1.5) * q) * t * t * t
    }

    fn df_dq(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        R::of(-3.0) * q * t * t
    }

    fn df_dq_over_q(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        R::of(-3.0) * t * t
    }
}
