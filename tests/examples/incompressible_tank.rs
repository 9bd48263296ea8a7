//! The hydrostatic tank with the incompressible schemes: prints the report of every
//! scheme x solver x boundary model (`cargo run --release -p sph-tests --features examples --example
//! incompressible_tank -- ROWS`).

use sph_boundaries::{BoundaryIntegral, DummyParticles, WallBox};
use sph_core::operators::ArtificialViscosity;
use sph_core::{BoundaryModel, Error};
use sph_kernels::QuinticSpline;
use sph_schemes::{Formulation, Iisph, IisphSolver, Pcisph, Viscosity};
use sph_tests::{
    HydrostaticReport, HydrostaticTankConfig, SuiteError, TankGeometry, run_hydrostatic_tank,
};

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
        .with_solver(IisphSolver::bicgstab())
        .unwrap();
    let pcisph = Pcisph::<f64, 2>::new(viscosity);
    // ONLY=substring picks runs by label, e.g. ONLY="BiCGSTAB, boundary integral".
    let only = std::env::var("ONLY").unwrap_or_default();
    let runs: Vec<(&str, Run)> = vec![
        (
            "Jacobi, fixed ghosts",
            tank(jacobi.clone(), dummies, config),
        ),
        ("BiCGSTAB, fixed ghosts", tank(cg.clone(), dummies, config)),
        (
            "PCISPH, fixed ghosts",
            tank(pcisph.clone(), dummies, config),
        ),
        ("Jacobi, boundary integral", tank(jacobi, integral, config)),
        ("BiCGSTAB, boundary integral", tank(cg, integral, config)),
        ("PCISPH, boundary integral", tank(pcisph, integral, config)),
    ];
    for (label, run) in runs.iter().filter(|(l, _)| l.contains(only.as_str())) {
        match run() {
            Ok(r) => println!("{label}:\n{r}"),
            Err(e) => println!("{label}: error: {e}"),
        }
    }
}

type Run = Box<dyn Fn() -> Result<HydrostaticReport, SuiteError>>;

/// The tank run of `formulation` with the walls `boundary` builds, deferred.
fn tank<F, B>(
    formulation: F,
    boundary: fn(&TankGeometry<2>) -> Result<B, Error>,
    config: HydrostaticTankConfig,
) -> Run
where
    F: Formulation<f64, 2> + Clone + 'static,
    B: BoundaryModel<f64, 2> + 'static,
{
    Box::new(move || run_hydrostatic_tank(formulation.clone(), QuinticSpline, boundary, &config))
}
