//! The sph property suite on a kernel defined in this crate, as a researcher runs it.

use sph_downstream::Lucy;
use sph_tests::{KernelCheckConfig, check_kernel};

#[test]
fn lucy_passes_the_kernel_suite_in_every_dimension() {
    // Lattice bounds for 1 <= h/dx <= 2, about 1.25 times the measured maxima.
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

const SHEPARD: f64 = 1.0;
const GRADIENT: f64 = 1.0;
