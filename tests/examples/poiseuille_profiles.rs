//! Steady Poiseuille profiles per no-slip wall model (Morris, Fox & Zhu 1997 setup, WCSPH
//! with the Morris term at `eta^2 = 1e-4 h^2`, quintic spline): the signed error of every
//! row against the steady parabola, in % of `u_max`, and the Morris operator's own lattice
//! bias. The figures behind `PoiseuilleConfig`'s choice of `h = dx`.
//!
//! `cargo run --release -p sph-tests --features examples --example poiseuille_profiles -- [ACROSS] [H_OVER_DX]`
//! (defaults 40 and 1.0).

use sph_boundaries::{
    BoundaryIntegral, DummyParticles, GhostPressure, MirroredGhosts, WallBox, WallSlip,
};
use sph_core::{Error, Vector, WallShear};
use sph_kernels::QuinticSpline;
use sph_schemes::{Viscosity, Wcsph};
use sph_tests::{
    ChannelGeometry, PoiseuilleConfig, PoiseuilleReport, morris_lattice_response, run_poiseuille,
};

fn channel(c: &ChannelGeometry) -> Result<WallBox<f64, 2>, Error> {
    WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)
}

fn integral(c: &ChannelGeometry, wall_shear: WallShear) -> Result<BoundaryIntegral<f64, 2>, Error> {
    Ok(
        BoundaryIntegral::new(channel(c)?.surface_quadrature(c.dx, 3)?)?
            .with_wall_shear(wall_shear),
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let across = args
        .next()
        .map_or(Ok(40), |a| a.parse())
        .map_err(|e| format!("ACROSS: {e}"))?;
    let h_over_dx = args
        .next()
        .map_or(Ok(1.0), |a| a.parse())
        .map_err(|e| format!("H_OVER_DX: {e}"))?;
    let config = PoiseuilleConfig {
        across,
        h_over_dx,
        ..PoiseuilleConfig::default()
    };
    let regularisation = 1e-4;
    let wcsph = || {
        Wcsph::new(Viscosity::Morris {
            mu: 1e-3,
            regularisation,
        })
    };
    let response = morris_lattice_response(QuinticSpline, h_over_dx, regularisation);
    println!(
        "{across} across, h = {h_over_dx} dx: Morris operator bias on u_max {:+.4} %",
        100.0 * (1.0 / response - 1.0)
    );
    let runs: [(&str, PoiseuilleReport); 4] = [
        (
            "fixed ghosts",
            run_poiseuille(
                wcsph(),
                QuinticSpline,
                |c: &ChannelGeometry| {
                    DummyParticles::fixed(channel(c)?.layers(c.dx, c.support)?, c.dx * c.dx)
                },
                &config,
            )?,
        ),
        (
            "mirrored ghosts",
            run_poiseuille(
                wcsph(),
                QuinticSpline,
                |c: &ChannelGeometry| {
                    MirroredGhosts::new(
                        channel(c)?.planes(),
                        c.support,
                        WallSlip::NoSlip,
                        GhostPressure::Copied,
                    )
                },
                &config,
            )?,
        ),
        (
            "boundary integral, Ferrand's wall shear",
            run_poiseuille(
                wcsph(),
                QuinticSpline,
                |c: &ChannelGeometry| integral(c, WallShear::Continuous),
                &config,
            )?,
        ),
        (
            "boundary integral, closed wall shear",
            run_poiseuille(
                wcsph(),
                QuinticSpline,
                |c: &ChannelGeometry| integral(c, WallShear::ParticleClosed),
                &config,
            )?,
        ),
    ];
    for (name, r) in &runs {
        println!(
            "{name}: steady {:.3} %, worst start-up {:.3} %",
            100.0 * r.steady,
            100.0 * r.worst_start_up()
        );
    }
    println!("y/L | signed steady error per model, % of u_max");
    for row in 0..runs[0].1.steady_rows.len() {
        let y = runs[0].1.steady_rows[row].0;
        let errors: Vec<String> = runs
            .iter()
            .map(|(_, r)| {
                r.steady_rows
                    .get(row)
                    .map_or("-".into(), |&(_, e)| format!("{:+.4}", 100.0 * e))
            })
            .collect();
        println!("{y:.4} | {}", errors.join(" | "));
    }
    Ok(())
}
