//! Every kernel of `sph-kernels` in 1, 2 and 3 dimensions and both precisions through
//! `check_kernel`, and deliberately wrong kernels that the suite must reject.

use sph_core::Real;
use sph_kernels::{
    CubicSpline, Kernel, QuinticSpline, TruncatedGaussian, WendlandC2, WendlandC4, WendlandC6,
};
use sph_tests::{KernelCheckConfig, PropertyFailure, check_kernel};

/// Lattice tolerances claimed for `h/dx` in [1, 2], anywhere in a lattice cell: the
/// largest error of a sweep (h/dx in steps of 0.01, 6^D offsets per cell, f64) over
/// D = 1, 2, 3, times about 1.25. Measured maxima (Shepard | gradient):
/// M4 6.1e-3 | 3.5e-2, M6 2.1e-4 | 1.6e-3, C2 3.8e-2 | 1.4e-1, C4 6.7e-2 | 2.1e-1,
/// C6 1.7e-1 | 5.3e-1, Gaussian 4.7e-4 | 1.4e-3. Wendland kernels need h/dx >= 1.5 for
/// sub-percent consistency (Dehnen & Aly 2012).
fn tolerances<K>() -> (f64, f64)
where
    K: 'static,
{
    use std::any::TypeId;
    let t = TypeId::of::<K>();
    if t == TypeId::of::<CubicSpline>() {
        (7.5e-3, 4.5e-2)
    } else if t == TypeId::of::<QuinticSpline>() {
        (3e-4, 2e-3)
    } else if t == TypeId::of::<WendlandC2>() {
        (4.5e-2, 0.17)
    } else if t == TypeId::of::<WendlandC4>() {
        (8e-2, 0.25)
    } else if t == TypeId::of::<WendlandC6>() {
        (0.2, 0.65)
    } else {
        (6e-4, 1.7e-3)
    }
}

fn check_all_dims<R: Real, K>(kernel: K)
where
    K: Kernel<R, 1> + Kernel<R, 2> + Kernel<R, 3>,
{
    let (shepard, gradient) = tolerances::<K>();
    let config = KernelCheckConfig::for_precision::<R>(shepard, gradient);
    let precision = std::any::type_name::<R>();
    let reports = [
        check_kernel::<R, K, 1>(kernel, &config).map(|r| r.to_string()),
        check_kernel::<R, K, 2>(kernel, &config).map(|r| r.to_string()),
        check_kernel::<R, K, 3>(kernel, &config).map(|r| r.to_string()),
    ];
    for report in reports {
        match report {
            Ok(line) => println!("[{precision}] {line}"),
            Err(failure) => panic!("[{precision}] {failure}"),
        }
    }
}

macro_rules! kernel_tests {
    ($($name:ident: $kernel:expr;)*) => {
        $(
            #[test]
            fn $name() {
                check_all_dims::<f64, _>($kernel);
                check_all_dims::<f32, _>($kernel);
            }
        )*
    };
}

kernel_tests! {
    cubic_spline: CubicSpline;
    quintic_spline: QuinticSpline;
    wendland_c2: WendlandC2;
    wendland_c4: WendlandC4;
    wendland_c6: WendlandC6;
    truncated_gaussian: TruncatedGaussian;
}

/// The cubic spline with its 2D normalisation 5 % too large: a typical transcription
/// error the suite must catch.
#[derive(Clone, Copy, Debug, Default)]
struct MisnormalisedCubic;

impl<R: Real> Kernel<R, 2> for MisnormalisedCubic {
    const NAME: &'static str = "mis-normalised cubic";
    const SUPPORT: f64 = 2.0;
    fn sigma() -> f64 {
        1.05 * <CubicSpline as Kernel<R, 2>>::sigma()
    }
    fn f(q: R) -> R {
        <CubicSpline as Kernel<R, 2>>::f(q)
    }
    fn df_dq(q: R) -> R {
        <CubicSpline as Kernel<R, 2>>::df_dq(q)
    }
}

/// The quintic spline with the derivative of its outer term's sign flipped.
#[derive(Clone, Copy, Debug, Default)]
struct WrongDerivativeQuintic;

impl<R: Real> Kernel<R, 3> for WrongDerivativeQuintic {
    const NAME: &'static str = "quintic with a wrong derivative";
    const SUPPORT: f64 = 3.0;
    fn sigma() -> f64 {
        <QuinticSpline as Kernel<R, 3>>::sigma()
    }
    fn f(q: R) -> R {
        <QuinticSpline as Kernel<R, 3>>::f(q)
    }
    fn df_dq(q: R) -> R {
        let t = R::of(3.0) - q;
        <QuinticSpline as Kernel<R, 3>>::df_dq(q) + R::of(10.0) * t * t * t * t
    }
}

/// A "kernel" that dips below zero near its support: `f = (1 - q/2)^2 (1 - 3q/2)`,
/// normalised, so it passes the integral but not positivity.
#[derive(Clone, Copy, Debug, Default)]
struct NegativeLobe;

impl<R: Real> Kernel<R, 1> for NegativeLobe {
    const NAME: &'static str = "negative lobe";
    const SUPPORT: f64 = 2.0;
    fn sigma() -> f64 {
        // 2 * integral_0^2 (1 - q/2)^2 (1 - 3q/2) dq = 2 * (2/3 - 1/2) = 1/3.
        3.0
    }
    fn f(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        t * t * (R::one() - R::of(1.5) * q)
    }
    fn df_dq(q: R) -> R {
        let t = R::one() - q * R::of(0.5);
        -t * (R::one() - R::of(1.5) * q) - R::of(1.5) * t * t
    }
}

fn expect_rejected(result: Result<impl std::fmt::Display, PropertyFailure>, property: &str) {
    match result {
        Ok(report) => panic!("the suite accepted a wrong kernel: {report}"),
        Err(failure) => {
            println!("rejected as expected: {failure}");
            assert_eq!(
                failure.property, property,
                "rejected for another reason: {failure}"
            );
        }
    }
}

#[test]
fn suite_rejects_a_misnormalised_kernel() {
    let config = KernelCheckConfig::for_precision::<f64>(7.5e-3, 4.5e-2);
    expect_rejected(
        check_kernel::<f64, _, 2>(MisnormalisedCubic, &config),
        "normalisation",
    );
}

#[test]
fn suite_rejects_a_wrong_derivative() {
    let config = KernelCheckConfig::for_precision::<f64>(3e-4, 2e-3);
    expect_rejected(
        check_kernel::<f64, _, 3>(WrongDerivativeQuintic, &config),
        "derivative",
    );
}

#[test]
fn suite_rejects_a_negative_kernel() {
    let config = KernelCheckConfig::for_precision::<f64>(1.0, 10.0);
    expect_rejected(
        check_kernel::<f64, _, 1>(NegativeLobe, &config),
        "non-negative",
    );
}
