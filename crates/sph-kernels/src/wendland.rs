//! Wendland (1995) compactly supported kernels with the normalisations of Dehnen & Aly
//! (2012, table 1), written with support radius `H = 2h` and `u = r / H = q / 2`.
//!
//! In one dimension the function of the same smoothness is a different polynomial
//! (`psi_{k+1,k}` instead of `psi_{k+2,k}`), as in Dehnen & Aly: the `f` below switches on
//! `D` at compile time.

use sph_core::Real;
use sph_core::lane::Lane;

use crate::{Kernel, per_dim};

/// `(1 - u)^n` by repeated multiplication for the small fixed exponents used here.
#[inline(always)]
fn one_minus_pow<R: Real, L: Lane<R>>(u: L, n: u32) -> L {
    let t = L::splat(R::one()) - u;
    let mut acc = L::splat(R::one());
    for _ in 0..n {
        acc = acc * t;
    }
    acc
}

/// A literal in lanes.
#[inline(always)]
fn c<R: Real, L: Lane<R>>(x: f64) -> L {
    L::splat(R::of(x))
}

// The shapes below are written once over lanes: the scalar `f` and `df_dq_over_q` of each
// kernel are them at `L = R`, so a lane holds the scalar bits.

#[inline(always)]
fn c2_f<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    if D == 1 {
        one_minus_pow(u, 3) * (c::<R, L>(1.0) + c::<R, L>(3.0) * u)
    } else {
        one_minus_pow(u, 4) * (c::<R, L>(1.0) + c::<R, L>(4.0) * u)
    }
}

#[inline(always)]
fn c2_df_dq_over_q<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    if D == 1 {
        c::<R, L>(-3.0) * one_minus_pow(u, 2)
    } else {
        c::<R, L>(-5.0) * one_minus_pow(u, 3)
    }
}

#[inline(always)]
fn c4_f<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    if D == 1 {
        one_minus_pow(u, 5) * (c::<R, L>(1.0) + u * (c::<R, L>(5.0) + c::<R, L>(8.0) * u))
    } else {
        one_minus_pow(u, 6) * (c::<R, L>(1.0) + u * (c::<R, L>(6.0) + c::<R, L>(35.0 / 3.0) * u))
    }
}

#[inline(always)]
fn c4_df_dq_over_q<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    if D == 1 {
        c::<R, L>(-3.5) * one_minus_pow(u, 4) * (c::<R, L>(1.0) + c::<R, L>(4.0) * u)
    } else {
        c::<R, L>(-14.0 / 3.0) * one_minus_pow(u, 5) * (c::<R, L>(1.0) + c::<R, L>(5.0) * u)
    }
}

#[inline(always)]
fn c6_f<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    let one = c::<R, L>(1.0);
    if D == 1 {
        one_minus_pow(u, 7)
            * (one + u * (c::<R, L>(7.0) + u * (c::<R, L>(19.0) + c::<R, L>(21.0) * u)))
    } else {
        one_minus_pow(u, 8)
            * (one + u * (c::<R, L>(8.0) + u * (c::<R, L>(25.0) + c::<R, L>(32.0) * u)))
    }
}

#[inline(always)]
fn c6_df_dq_over_q<R: Real, L: Lane<R>, const D: usize>(q: L) -> L {
    let u = q * c(0.5);
    if D == 1 {
        c::<R, L>(-1.5)
            * one_minus_pow(u, 6)
            * (c::<R, L>(3.0) + u * (c::<R, L>(18.0) + c::<R, L>(35.0) * u))
    } else {
        c::<R, L>(-5.5)
            * one_minus_pow(u, 7)
            * (c::<R, L>(1.0) + u * (c::<R, L>(7.0) + c::<R, L>(16.0) * u))
    }
}

/// Wendland C2, support `2h` (Wendland 1995; Dehnen & Aly 2012), `u = q / 2`:
///
/// ```text
/// D = 1:    f = (1 - u)^3 (1 + 3u),   sigma_1 = 5/4 / 2
/// D = 2, 3: f = (1 - u)^4 (1 + 4u),   sigma_2 = 7/pi / 4,  sigma_3 = 21/(2 pi) / 8
/// ```
///
/// Free of the pairing instability for any `h/dx` (Dehnen & Aly 2012).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct WendlandC2;

impl<R: Real, const D: usize> Kernel<R, D> for WendlandC2 {
    const NAME: &'static str = "Wendland C2";
    const SUPPORT: f64 = 2.0;

    #[inline(always)]
    fn sigma() -> f64 {
        use std::f64::consts::PI;
        per_dim::<D>(5.0 / 8.0, 7.0 / (4.0 * PI), 21.0 / (16.0 * PI))
    }

    #[inline(always)]
    fn f(q: R) -> R {
        c2_f::<R, R, D>(q)
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        // d/dq = 1/2 d/du.
        let u = q * R::of(0.5);
        if D == 1 {
            R::of(-6.0) * u * one_minus_pow(u, 2)
        } else {
            R::of(-10.0) * u * one_minus_pow(u, 3)
        }
    }

    #[inline(always)]
    fn df_dq_over_q(q: R) -> R {
        c2_df_dq_over_q::<R, R, D>(q)
    }

    #[inline(always)]
    fn f_lanes<L: Lane<R>>(q: L) -> L {
        c2_f::<R, L, D>(q)
    }

    #[inline(always)]
    fn df_dq_over_q_lanes<L: Lane<R>>(q: L) -> L {
        c2_df_dq_over_q::<R, L, D>(q)
    }
}

/// Wendland C4, support `2h` (Wendland 1995; Dehnen & Aly 2012), `u = q / 2`:
///
/// ```text
/// D = 1:    f = (1 - u)^5 (1 + 5u + 8u^2),        sigma_1 = 3/2 / 2
/// D = 2, 3: f = (1 - u)^6 (1 + 6u + 35/3 u^2),    sigma_2 = 9/pi / 4,  sigma_3 = 495/(32 pi) / 8
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct WendlandC4;

impl<R: Real, const D: usize> Kernel<R, D> for WendlandC4 {
    const NAME: &'static str = "Wendland C4";
    const SUPPORT: f64 = 2.0;

    #[inline(always)]
    fn sigma() -> f64 {
        use std::f64::consts::PI;
        per_dim::<D>(3.0 / 4.0, 9.0 / (4.0 * PI), 495.0 / (256.0 * PI))
    }

    #[inline(always)]
    fn f(q: R) -> R {
        c4_f::<R, R, D>(q)
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        let u = q * R::of(0.5);
        if D == 1 {
            // 1/2 * (-14 u (1 - u)^4 (1 + 4u))
            R::of(-7.0) * u * one_minus_pow(u, 4) * (R::one() + R::of(4.0) * u)
        } else {
            // 1/2 * (-56/3 u (1 - u)^5 (1 + 5u))
            R::of(-28.0 / 3.0) * u * one_minus_pow(u, 5) * (R::one() + R::of(5.0) * u)
        }
    }

    #[inline(always)]
    fn df_dq_over_q(q: R) -> R {
        c4_df_dq_over_q::<R, R, D>(q)
    }

    #[inline(always)]
    fn f_lanes<L: Lane<R>>(q: L) -> L {
        c4_f::<R, L, D>(q)
    }

    #[inline(always)]
    fn df_dq_over_q_lanes<L: Lane<R>>(q: L) -> L {
        c4_df_dq_over_q::<R, L, D>(q)
    }
}

/// Wendland C6, support `2h` (Wendland 1995; Dehnen & Aly 2012), `u = q / 2`:
///
/// ```text
/// D = 1:    f = (1 - u)^7 (1 + 7u + 19u^2 + 21u^3),   sigma_1 = 55/32 / 2
/// D = 2, 3: f = (1 - u)^8 (1 + 8u + 25u^2 + 32u^3),   sigma_2 = 78/(7 pi) / 4,  sigma_3 = 1365/(64 pi) / 8
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct WendlandC6;

impl<R: Real, const D: usize> Kernel<R, D> for WendlandC6 {
    const NAME: &'static str = "Wendland C6";
    const SUPPORT: f64 = 2.0;

    #[inline(always)]
    fn sigma() -> f64 {
        use std::f64::consts::PI;
        per_dim::<D>(55.0 / 64.0, 78.0 / (28.0 * PI), 1365.0 / (512.0 * PI))
    }

    #[inline(always)]
    fn f(q: R) -> R {
        c6_f::<R, R, D>(q)
    }

    #[inline(always)]
    fn df_dq(q: R) -> R {
        let u = q * R::of(0.5);
        if D == 1 {
            // 1/2 * (-6 u (1 - u)^6 (3 + 18u + 35u^2))
            R::of(-3.0)
                * u
                * one_minus_pow(u, 6)
                * (R::of(3.0) + u * (R::of(18.0) + R::of(35.0) * u))
        } else {
            // 1/2 * (-22 u (1 - u)^7 (1 + 7u + 16u^2))
            R::of(-11.0) * u * one_minus_pow(u, 7) * (R::one() + u * (R::of(7.0) + R::of(16.0) * u))
        }
    }

    #[inline(always)]
    fn df_dq_over_q(q: R) -> R {
        c6_df_dq_over_q::<R, R, D>(q)
    }

    #[inline(always)]
    fn f_lanes<L: Lane<R>>(q: L) -> L {
        c6_f::<R, L, D>(q)
    }

    #[inline(always)]
    fn df_dq_over_q_lanes<L: Lane<R>>(q: L) -> L {
        c6_df_dq_over_q::<R, L, D>(q)
    }
}
