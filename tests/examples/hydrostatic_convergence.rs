//! The hydrostatic tank's convergence study: fixed ghost particles (Adami et al. 2012) with
//! each weakly compressible formulation at H/dx = 22, 45 and 90, the pressure error on the
//! centre line against the Tait profile, and the observed L2 orders.
//!
//! `cargo run --release -p sph-tests --features examples --example hydrostatic_convergence` (about 10 minutes on
//! two cores).

use sph_boundaries::{DummyParticles, WallBox};
use sph_core::Error;
use sph_core::operators::ArtificialViscosity;
use sph_kernels::QuinticSpline;
use sph_schemes::{DeltaSph, RiemannSph, Viscosity, Wcsph};
use sph_tests::{HydrostaticReport, HydrostaticTankConfig, TankGeometry, run_hydrostatic_tank};

fn dummies(tank: &TankGeometry<2>) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx * tank.dx)
}

fn main() -> Result<(), String> {
    let resolutions = [22, 45, 90];
    println!(
        "| combination | H/dx | particles | steps | interior L-inf (end) | interior L2 (end) | interior L2 (averaged) | wall band (averaged) | E_k/(M g H) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for which in 0..3 {
        let mut reports: Vec<HydrostaticReport> = Vec::new();
        for &rows in &resolutions {
            let config = HydrostaticTankConfig {
                rows,
                ..HydrostaticTankConfig::default()
            };
            let r = match which {
                0 => run_hydrostatic_tank(
                    Wcsph::new(Viscosity::Artificial(ArtificialViscosity::new(0.02, 0.0))),
                    QuinticSpline,
                    dummies,
                    &config,
                ),
                1 => run_hydrostatic_tank(
                    DeltaSph::new(0.02).map_err(|e| e.to_string())?,
                    QuinticSpline,
                    dummies,
                    &config,
                ),
                _ => run_hydrostatic_tank(RiemannSph::new(), QuinticSpline, dummies, &config),
            }?;
            println!(
                "| {} | {rows} | {} | {} | {:.3} % | {:.3} % | {:.4} % | {:.3} % | {:.2e} |",
                r.name,
                r.particles,
                r.steps,
                100.0 * r.linf,
                100.0 * r.l2,
                100.0 * r.mean_l2,
                100.0 * r.mean_wall_linf,
                r.kinetic_floor
            );
            reports.push(r);
        }
        for (pair, rows) in reports.windows(2).zip(resolutions.windows(2)) {
            let ratio = rows[1] as f64 / rows[0] as f64;
            println!(
                "observed L2 order {} -> {}: end state {:.2}, averaged {:.2}",
                rows[0],
                rows[1],
                (pair[0].l2 / pair[1].l2).ln() / ratio.ln(),
                (pair[0].mean_l2 / pair[1].mean_l2).ln() / ratio.ln()
            );
        }
    }
    Ok(())
}
