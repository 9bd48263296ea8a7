use sph_core::Real;

use crate::{Kernel, per_dim};

/// erf(3), for the normalisation of the truncated Gaussian.
const ERF_3: f64 = 0.999_977_909_503_001_4;

/// The Gaussian kernel (Gingold & Monaghan 1977) truncated at `3h`:
///
/// ```text
/// f(q) = exp(-q^2)   for q < 3, and 0 beyond
/// sigma_D = 1 / integral of exp(-q^2) over the ball of radius 3:
///   sigma_1 = 1 / (sqrt(pi) erf 3)
///   sigma_2 = 1 / (pi (1 - e^-9))
///   sigma_3 = 1 / (pi^(3/2) erf 3 - 6 pi e^-9)
/// ```
///
/// **Renormalised to the truncated support**, so its integral is exactly 1 (the untruncated
/// normalisation `1 / (pi^(D/2))` would leave it short by up to 5e-4 in 3D). It is not
/// shifted: `W` jumps from `sigma_D e^-9 / h^D` (about 1.2e-4 of its peak) to 0 at `3h`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct TruncatedGaussian;

impl<R: Real, const D: usize> Kernel<R, D> for TruncatedGaussian {
    const NAME: &'static str = "truncated Gaussian";
    const SUPPORT: f64 = 3.0;

    #[inline(always)]
    fn sigma() -> f64 {
        use std::f64::consts::PI;
        let e9 = (-9.0_f64).exp();
        per_dim::<D>(
            1.0 / (PI.sqrt() * ERF_3),
            1.0 / (PI * (1.0 - e9)),
            1.0 / (PI.powf(1.5) * ERF_3 - 6.0 * PI * e9),
        )
    }

    #[inline(always)]
    fn f(q: R) -> R {
        (-q * q).exp()
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        R::of(-2.0) * q * (-q * q).exp()
    }

    #[inline(always)]
    fn df_dq_over_q(q: R) -> R {
        R::of(-2.0) * (-q * q).exp()
    }
}
