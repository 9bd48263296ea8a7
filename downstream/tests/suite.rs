//! The sph property suite on a kernel defined in this crate, as a researcher runs it.

use sph_downstream::Lucy;
use sph_tests::{KernelCheckConfig, check_kernel};

/// Lattice bounds claimed for Lucy's kernel for `1 <= h/dx <= 2`: about 1.25 times the
/// maxima the measure-only run reports (Shepard 1.48e-2 in 2D, gradient 7.92e-2 in 1D,
/// the largest over D = 1, 2, 3).
const SHEPARD: f64 = 1.9e-2;
const GRADIENT: f64 = 0.1;

#[test]
fn lucy_passes_the_kernel_suite_in_every_dimension() {
    let config = KernelCheckConfig::for_precision::<f64>(SHEPARD, GRADIENT);
    for report in [
        check_kernel::<f64, Lucy, 1>(Lucy, &config).map(|r| r.to_string()),
        check_kernel::<f64, Lucy, 2>(Lucy, &config).map(|r| r.to_string()),
        check_kernel::<f64, Lucy, 3>(Lucy, &config).map(|r| r.to_string()),
    ] {
        match report {
            Ok(line) => println!("{line}"),
            Err(failure) => panic!("{failure}"),
        }
    }
}

/// The measure-only mode checks the exact properties (normalisation, derivative, support)
/// and reports the lattice maxima without bounding them.
#[test]
fn measure_only_reports_the_lattice_maxima() {
    let config = KernelCheckConfig::measure_only::<f64>();
    let report = check_kernel::<f64, Lucy, 2>(Lucy, &config).unwrap_or_else(|f| panic!("{f}"));
    println!("{report}");
    assert!(
        report.shepard_error.0 > 0.0 && report.shepard_error.0 < SHEPARD,
        "{report}"
    );
}
