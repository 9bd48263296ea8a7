//! The evolving elliptical drop (Monaghan 1994) through every weakly compressible
//! formulation, compared with the ODE solution in `shared/reference/`:
//!
//! `cargo run --release -p sph-tests --features examples --example elliptical_drop [dx] [wendland]`
//!
//! `dx` defaults to 0.025 (5025 particles); `wendland` swaps the quintic spline for
//! Wendland C2.

use sph_core::Kernel;
use sph_kernels::{QuinticSpline, WendlandC2};
use sph_schemes::{DeltaSph, RiemannSph, Viscosity, Wcsph};
use sph_tests::SuiteError;
use sph_tests::validation::{EllipticalDropConfig, run_elliptical_drop};

fn run<K: Kernel<f64, 2>>(kernel: K, config: &EllipticalDropConfig) -> Result<(), SuiteError> {
    println!(
        "elliptical drop: dx = {}, h = {} dx, c0 = {}, {}, {:?}, t = {}",
        config.dx,
        config.h_over_dx,
        config.c0,
        K::NAME,
        config.integrator,
        config.end_time
    );
    let delta = DeltaSph::new(0.0)?;
    println!(
        "{}",
        run_elliptical_drop(Wcsph::new(Viscosity::None), kernel, config)?
    );
    println!("{}", run_elliptical_drop(delta, kernel, config)?);
    println!(
        "{}",
        run_elliptical_drop(RiemannSph::new(), kernel, config)?
    );
    Ok(())
}

fn main() -> Result<(), String> {
    let mut config = EllipticalDropConfig::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(dx) = args.iter().find(|a| a.parse::<f64>().is_ok()) {
        config.dx = dx.parse().map_err(|e| format!("dx: {e}"))?;
    }
    let start = std::time::Instant::now();
    if args.iter().any(|a| a == "wendland") {
        run(WendlandC2, &config).map_err(|e| e.to_string())?;
    } else {
        run(QuinticSpline, &config).map_err(|e| e.to_string())?;
    }
    println!("wall time {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}
