//! The comparison table of `crates/sph-boundaries/MODELS.md`: every boundary model with
//! every weakly compressible formulation in the hydrostatic tank of Adami, Hu & Adams
//! (2012) at H/dx = 45, quintic spline, h = 1.2 dx.
//!
//! `cargo run --release -p sph-tests --features examples --example boundary_table [-- --write PATH]` prints
//! the table (and writes the page to PATH); about 6 minutes on two cores.

use sph_boundaries::{
    BoundaryIntegral, DummyParticles, GhostPressure, MirroredGhosts, WallBox, WallSlip,
};
use sph_core::operators::ArtificialViscosity;
use sph_core::{BoundaryModel, Error, SurfaceClosure, TangentialRenormalisation};
use sph_kernels::QuinticSpline;
use sph_schemes::{DeltaSph, Formulation, RiemannSph, Viscosity, Wcsph};
use sph_tests::{HydrostaticReport, HydrostaticTankConfig, TankGeometry, run_hydrostatic_tank};

fn dummies(tank: &TankGeometry<2>) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx * tank.dx)
}

fn mirrored(
    pressure: GhostPressure,
) -> impl Fn(&TankGeometry<2>) -> Result<MirroredGhosts<f64, 2>, Error> {
    move |tank| {
        let planes = WallBox::new(tank.lower, tank.upper)?.planes();
        MirroredGhosts::new(planes, tank.support, WallSlip::NoSlip, pressure)
    }
}

fn integral(tank: &TankGeometry<2>) -> Result<BoundaryIntegral<f64, 2>, Error> {
    let surface = WallBox::new(tank.lower, tank.upper)?.surface_quadrature(tank.dx, 3)?;
    BoundaryIntegral::new(surface)
}

fn lattice_integral(tank: &TankGeometry<2>) -> Result<BoundaryIntegral<f64, 2>, Error> {
    Ok(integral(tank)?.with_closure(SurfaceClosure::LatticeCorrected))
}

fn tangential_integral(tank: &TankGeometry<2>) -> Result<BoundaryIntegral<f64, 2>, Error> {
    Ok(lattice_integral(tank)?.with_tangential(TangentialRenormalisation::ParticleMoment))
}

fn row<F: Formulation<f64, 2>, B: BoundaryModel<f64, 2>>(
    label: &str,
    formulation: F,
    boundary: impl Fn(&TankGeometry<2>) -> Result<B, Error>,
    config: &HydrostaticTankConfig,
) -> String {
    match run_hydrostatic_tank(formulation, QuinticSpline, boundary, config) {
        Ok(r) => format_row(label, &r, 0.9 / config.rows as f64),
        Err(e) => format!("| {label} | failed: {e} | | | | | | |"),
    }
}

fn format_row(label: &str, r: &HydrostaticReport, dx: f64) -> String {
    format!(
        "| {label} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1e} | {:.2} |",
        r.name.split(" + ").next().unwrap_or(""),
        100.0 * r.mean_linf,
        100.0 * r.mean_wall_linf,
        100.0 * r.linf,
        100.0 * r.wall_linf,
        r.kinetic_floor,
        r.min_wall_distance / dx
    )
}

fn main() -> Result<(), String> {
    let config = HydrostaticTankConfig::default();
    let av = || Wcsph::new(Viscosity::Artificial(ArtificialViscosity::new(0.02, 0.0)));
    let delta = || DeltaSph::new(0.02).map_err(|e| e.to_string());
    let mut rows = Vec::new();
    let models: [(&str, usize); 6] = [
        ("fixed ghosts (Adami et al. 2012)", 0),
        ("mirrored ghosts, hydrostatic pressure", 1),
        ("mirrored ghosts, copied pressure", 2),
        ("boundary integral (Ferrand et al. 2013)", 3),
        ("boundary integral, lattice-corrected closure", 4),
        (
            "boundary integral, lattice-corrected closure, tangential moment",
            5,
        ),
    ];
    for (label, model) in models {
        for scheme in 0..3 {
            let line = match (model, scheme) {
                (0, 0) => row(label, av(), dummies, &config),
                (0, 1) => row(label, delta()?, dummies, &config),
                (0, _) => row(label, RiemannSph::new(), dummies, &config),
                (1, 0) => row(label, av(), mirrored(GhostPressure::Hydrostatic), &config),
                (1, 1) => row(
                    label,
                    delta()?,
                    mirrored(GhostPressure::Hydrostatic),
                    &config,
                ),
                (1, _) => row(
                    label,
                    RiemannSph::new(),
                    mirrored(GhostPressure::Hydrostatic),
                    &config,
                ),
                (2, 0) => row(label, av(), mirrored(GhostPressure::Copied), &config),
                (2, 1) => row(label, delta()?, mirrored(GhostPressure::Copied), &config),
                (2, _) => row(
                    label,
                    RiemannSph::new(),
                    mirrored(GhostPressure::Copied),
                    &config,
                ),
                (4, 0) => row(label, av(), lattice_integral, &config),
                (4, 1) => row(label, delta()?, lattice_integral, &config),
                (4, _) => row(label, RiemannSph::new(), lattice_integral, &config),
                (5, 0) => row(label, av(), tangential_integral, &config),
                (5, 1) => row(label, delta()?, tangential_integral, &config),
                (5, _) => row(label, RiemannSph::new(), tangential_integral, &config),
                (_, 0) => row(label, av(), integral, &config),
                (_, 1) => row(label, delta()?, integral, &config),
                (_, _) => row(label, RiemannSph::new(), integral, &config),
            };
            println!("{line}");
            rows.push(line);
        }
    }
    let page = format!(
        "# Boundary models in the hydrostatic tank\n\n\
         Generated by `cargo run --release -p sph-tests --features examples --example boundary_table -- --write crates/sph-boundaries/MODELS.md`; do not edit by hand.\n\n\
         The tank of Adami, Hu & Adams (2012, sec. 6): 2 x 1, water depth H = 0.9, H/dx = {}, h = 1.2 dx, quintic spline, \
         g = 1 ramped in over t = 1, c0 = 10 sqrt(g H), end time 2. Pressure on the centre line against the Tait (EOS-consistent) \
         profile below the settled surface, in % of rho0 g H. *Averaged*: between the first and the last peak of the column's acoustic ringing after the ramp, so over \
         whole periods of it (what the boundary condition settles to); *end*: the state at t = 2, which also carries the column's residual ringing. \
         Interior: leaving out one kernel support at the free surface and at the bottom; wall band: that bottom support. \
         Closest approach: the nearest any fluid particle came to a wall over the run, in dx (0.5 is the initial spacing).\n\n\
         | model | formulation | interior L-inf, averaged | wall band L-inf, averaged | interior L-inf, end | wall band L-inf, end | E_k/(M g H) | closest approach (dx) |\n\
         |---|---|---|---|---|---|---|---|\n{}\n",
        config.rows,
        rows.join("\n")
    );
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--write" {
            let path = args.next().ok_or("--write needs a path")?;
            std::fs::write(&path, &page).map_err(|e| format!("{path}: {e}"))?;
            println!("wrote {path}");
        }
    }
    Ok(())
}
