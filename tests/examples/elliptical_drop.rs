//! The evolving elliptical drop (Monaghan 1994) through every weakly compressible
//! formulation: `cargo run --release -p sph-tests --example elliptical_drop [dx]`.

use sph_kernels::{QuinticSpline, WendlandC2};
use sph_schemes::{DeltaSph, RiemannSph, Viscosity, Wcsph};
use sph_tests::validation::{EllipticalDropConfig, run_elliptical_drop};

fn main() -> Result<(), String> {
    let mut config = EllipticalDropConfig::default();
    if let Some(dx) = std::env::args().nth(1) {
        config.dx = dx.parse().map_err(|e| format!("dx: {e}"))?;
    }
    println!(
        "dx = {}, h = {} dx, c0 = {}, {:?}",
        config.dx, config.h_over_dx, config.c0, config.integrator
    );
    let delta = DeltaSph::new(0.0).map_err(|e| e.to_string())?;
    let t = std::time::Instant::now();
    println!(
        "{}",
        run_elliptical_drop(Wcsph::new(Viscosity::None), QuinticSpline, &config)?
    );
    println!(
        "{}",
        run_elliptical_drop(Wcsph::new(Viscosity::None), WendlandC2, &config)?
    );
    println!(
        "{}",
        run_elliptical_drop(delta.clone(), QuinticSpline, &config)?
    );
    println!("{}", run_elliptical_drop(delta, WendlandC2, &config)?);
    println!(
        "{}",
        run_elliptical_drop(RiemannSph::new(), QuinticSpline, &config)?
    );
    println!(
        "{}",
        run_elliptical_drop(RiemannSph::new(), WendlandC2, &config)?
    );
    println!("wall time {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}
