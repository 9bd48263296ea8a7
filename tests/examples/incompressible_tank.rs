//! The hydrostatic tank with the incompressible schemes: prints the report of every
//! scheme x solver x boundary model (`cargo run --release -p sph-tests --example
//! incompressible_tank -- ROWS`).

use sph_boundaries::{BoundaryIntegral, DummyParticles, WallBox};
use sph_core::Error;
use sph_core::operators::ArtificialViscosity;
use sph_kernels::QuinticSpline;
use sph_schemes::{Iisph, IisphSolver, Pcisph, Viscosity};
use sph_tests::{HydrostaticTankConfig, TankGeometry, run_hydrostatic_tank};

fn dummies(tank: &TankGeometry<2>) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx * tank.dx)
}

fn integral(tank: &TankGeometry<2>) -> Result<BoundaryIntegral<f64, 2>, Error> {
    let surface = WallBox::new(tank.lower, tank.upper)?.surface_quadrature(tank.dx, 2)?;
    BoundaryIntegral::new(surface)
}

fn main() {
    let rows = std::env::args().nth(1).map_or(22, |a| a.parse().unwrap());
    let config = HydrostaticTankConfig {
        rows,
        ..HydrostaticTankConfig::default()
    };
    let alpha: f64 = std::env::var("ALPHA").map_or(0.02, |a| a.parse().unwrap());
    let viscosity = Viscosity::Artificial(ArtificialViscosity::new(alpha, 0.0));
    let jacobi = Iisph::<f64, 2>::new(viscosity);
    let cg = Iisph::<f64, 2>::new(viscosity)
        .with_solver(IisphSolver::Bicgstab)
        .unwrap();
    let pcisph = Pcisph::<f64, 2>::new(viscosity);
    for r in [
        run_hydrostatic_tank(jacobi.clone(), QuinticSpline, dummies, &config),
        run_hydrostatic_tank(cg.clone(), QuinticSpline, dummies, &config),
        run_hydrostatic_tank(pcisph.clone(), QuinticSpline, dummies, &config),
        run_hydrostatic_tank(jacobi, QuinticSpline, integral, &config),
        run_hydrostatic_tank(cg, QuinticSpline, integral, &config),
        run_hydrostatic_tank(pcisph, QuinticSpline, integral, &config),
    ] {
        match r {
            Ok(r) => println!("{r}"),
            Err(e) => println!("error: {e}"),
        }
    }
}
