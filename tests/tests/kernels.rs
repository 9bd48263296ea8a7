//! Every kernel of `sph-kernels` in 1, 2 and 3 dimensions and both precisions through
//! `check_kernel`, and deliberately wrong kernels that the suite must reject.

use sph_core::Real;
use sph_kernels::{
    CubicSpline, Kernel, KernelKind, KernelVisitor, QuinticSpline, RegisteredKernel,
};
use sph_tests::{KernelCheckConfig, PropertyFailure, check_kernel};

/// Every dimension and both precisions of a registered kernel against the lattice
/// tolerances its registry entry claims.
struct CheckEveryDimension;

impl KernelVisitor<f64, 1> for CheckEveryDimension {
    type Output = Vec<String>;
    fn visit<K: Kernel<f64, 1> + RegisteredKernel>(self) -> Vec<String> {
        let mut failures = check_all_dims::<f64, K>();
        failures.extend(check_all_dims::<f32, K>());
        failures
    }
}

fn check_all_dims<R: Real, K>() -> Vec<String>
where
    K: RegisteredKernel + Kernel<R, 1> + Kernel<R, 2> + Kernel<R, 3>,
{
    let tolerance = K::KIND.lattice_tolerance();
    let config = KernelCheckConfig::for_precision::<R>(tolerance.shepard, tolerance.gradient);
    let precision = std::any::type_name::<R>();
    let kernel = K::default();
    let reports = [
        check_kernel::<R, K, 1>(kernel, &config).map(|r| r.to_string()),
        check_kernel::<R, K, 2>(kernel, &config).map(|r| r.to_string()),
        check_kernel::<R, K, 3>(kernel, &config).map(|r| r.to_string()),
    ];
    let mut failures = Vec::new();
    for report in reports {
        match report {
            Ok(line) => println!("[{precision}] {line}"),
            Err(failure) => failures.push(format!("[{precision}] {}: {failure}", K::KIND.name())),
        }
    }
    failures
}

/// The registry's kernels, each in its own thread: a kernel added to the registry is
/// checked without an edit here.
#[test]
fn every_registered_kernel_passes_check_kernel() {
    let failures: Vec<String> = std::thread::scope(|scope| {
        let runs: Vec<_> = KernelKind::ALL
            .iter()
            .map(|&kind| scope.spawn(move || kind.visit::<f64, 1, _>(CheckEveryDimension)))
            .collect();
        runs.into_iter()
            .flat_map(|run| run.join().unwrap())
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_registered_kernel_is_named_in_case_files_by_its_registry_name() {
    for &kind in KernelKind::ALL {
        let parsed = sph_io::Case::parse(
            &format!(
                "[simulation]\ndimension = 2\nend_time = 0.1\n[kernel]\nkind = \"{}\"\n\
                 [fluid]\ndx = 0.1\n[[fluid.block]]\nlower = [0.0, 0.0]\nupper = [1.0, 1.0]\n",
                kind.name()
            ),
            "registry",
        );
        match parsed {
            Ok(case) => assert_eq!(case.kernel.kind, kind),
            Err(e) => panic!("{}: {e}", kind.name()),
        }
    }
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

/// A failure is named by the property that failed, and gives the worst value seen beside
/// the shrunk input: the cubic spline held to a gradient bound it cannot meet, with no
/// Shepard bound, fails "lattice gradient sum", not "Shepard sum".
#[test]
fn a_failure_names_the_property_that_failed_and_the_worst_value_seen() {
    let mut config = KernelCheckConfig::measure_only::<f64>();
    config.gradient_tolerance = 1e-6;
    match check_kernel::<f64, _, 2>(CubicSpline, &config) {
        Ok(report) => panic!("a gradient bound of 1e-6 was met: {report}"),
        Err(failure) => {
            assert_eq!(failure.property, "lattice gradient sum", "{failure}");
            assert!(
                failure.detail.contains("worst |h sum V grad W| seen"),
                "{failure}"
            );
        }
    }
    // Measure-only passes and reports the maxima.
    let report = check_kernel::<f64, _, 2>(CubicSpline, &KernelCheckConfig::measure_only::<f64>())
        .unwrap_or_else(|f| panic!("{f}"));
    assert!(
        report.gradient_error.0 > 1e-6 && report.shepard_error.0 > 0.0,
        "{report}"
    );
}
