//! Temporary probe: steady Poiseuille row errors per wall model.
use sph_boundaries::{BoundaryIntegral, DummyParticles, WallBox};
use sph_core::{Error, SurfaceClosure, Vector};
use sph_kernels::QuinticSpline;
use sph_schemes::{Viscosity, Wcsph};
use sph_tests::{ChannelGeometry, PoiseuilleConfig, run_poiseuille};

fn channel_dummies(c: &ChannelGeometry) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)?
    .layers(c.dx, c.support)?;
    DummyParticles::fixed(walls, c.dx * c.dx)
}

fn channel_integral(
    c: &ChannelGeometry,
    closure: SurfaceClosure,
) -> Result<BoundaryIntegral<f64, 2>, Error> {
    let surface = WallBox::new(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(c.length, c.width),
    )?
    .open(0)?
    .surface_quadrature(c.dx, 3)?;
    Ok(BoundaryIntegral::new(surface)?.with_closure(closure))
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    if which == "bias" {
        bias_table();
        return;
    }
    let across: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(40);
    let h_over_dx: f64 = std::env::args()
        .nth(3)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.2);
    let config = PoiseuilleConfig {
        across,
        h_over_dx,
        ..PoiseuilleConfig::default()
    };
    let f = || {
        Wcsph::new(Viscosity::Morris {
            mu: 1e-3,
            regularisation: 1e-4,
        })
    };
    let r = match which.as_str() {
        "mg" => run_poiseuille(
            f(),
            QuinticSpline,
            |c: &ChannelGeometry| {
                sph_boundaries::MirroredGhosts::new(
                    WallBox::new(
                        Vector::<f64, 2>::zeros(),
                        Vector::<f64, 2>::new(c.length, c.width),
                    )?
                    .open(0)?
                    .planes(),
                    c.support,
                    sph_boundaries::WallSlip::NoSlip,
                    sph_boundaries::GhostPressure::Copied,
                )
            },
            &config,
        ),
        "fg" => run_poiseuille(f(), QuinticSpline, channel_dummies, &config),
        "cl" => run_poiseuille(
            f(),
            QuinticSpline,
            |c: &ChannelGeometry| {
                Ok(channel_integral(c, SurfaceClosure::Exact)?
                    .with_wall_shear(sph_core::WallShear::ParticleClosed))
            },
            &config,
        ),
        "bi" => run_poiseuille(
            f(),
            QuinticSpline,
            |c: &ChannelGeometry| channel_integral(c, SurfaceClosure::Exact),
            &config,
        ),
        _ => run_poiseuille(
            f(),
            QuinticSpline,
            |c: &ChannelGeometry| channel_integral(c, SurfaceClosure::LatticeCorrected),
            &config,
        ),
    }
    .unwrap();
    println!("{r}");
    for (y, e) in &r.steady_rows {
        println!("{y:.4} {:+.4}", 100.0 * e);
    }
}

#[allow(dead_code)]
fn bias_table() {
    for hdx in [1.0, 1.1, 1.2, 1.3, 1.4, 1.5] {
        let b: Vec<String> = [0.0, 1e-6, 1e-4, 1e-2]
            .iter()
            .map(|&r| {
                format!(
                    "{:+.4}",
                    100.0 * (1.0 / sph_tests::morris_lattice_response(QuinticSpline, hdx, r) - 1.0)
                )
            })
            .collect();
        println!("h/dx {hdx}: {}", b.join(" "));
    }
}
