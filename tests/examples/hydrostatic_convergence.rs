//! The hydrostatic tank's convergence study: fixed ghost particles (Adami et al. 2012) with
//! the weakly compressible formulations at H/dx = 22, 45 and 90, the time-averaged pressure
//! on the centre line against the Tait profile, its error split into a surface offset and a
//! gradient excess, and the observed L2 orders.
//!
//! `cargo run --release -p sph-tests --features examples --example hydrostatic_convergence --
//! [wcsph] [delta_sph] [riemann_sph] [--h-over-dx 1.2,2.0] [--rows 22,45,90] [--write FILE]`
//!
//! Without formulations it runs all three. `--write` also writes the tables to `FILE` as
//! Markdown (`crates/sph-boundaries/CONVERGENCE.md` is made by `delta_sph --h-over-dx 1.2,2.0
//! --write crates/sph-boundaries/CONVERGENCE.md`, about 30 minutes on two cores: most of it
//! the H/dx = 90 runs).

use std::fmt::Write as _;

use sph_boundaries::{DummyParticles, WallBox};
use sph_core::Error;
use sph_core::operators::ArtificialViscosity;
use sph_kernels::QuinticSpline;
use sph_schemes::{DeltaSph, RiemannSph, Viscosity, Wcsph};
use sph_tests::{
    HydrostaticReport, HydrostaticTankConfig, SuiteError, TankGeometry, lattice_gradient_moment,
    run_hydrostatic_tank,
};

const FORMULATIONS: [&str; 3] = ["wcsph", "delta_sph", "riemann_sph"];

fn dummies(tank: &TankGeometry<2>) -> Result<DummyParticles<f64, 2>, Error> {
    let walls = WallBox::new(tank.lower, tank.upper)?.layers(tank.dx, tank.support)?;
    DummyParticles::fixed(walls, tank.dx * tank.dx)
}

/// What to run, from the command line.
struct Study {
    formulations: Vec<&'static str>,
    h_over_dx: Vec<f64>,
    rows: Vec<usize>,
    write: Option<String>,
}

fn list<T: std::str::FromStr>(flag: &str, value: Option<String>) -> Result<Vec<T>, String> {
    let value = value.ok_or(format!("{flag} needs a comma-separated list"))?;
    value
        .split(',')
        .map(|v| {
            v.trim()
                .parse()
                .map_err(|_| format!("{flag}: cannot read {v:?}"))
        })
        .collect()
}

fn parse() -> Result<Study, String> {
    let mut study = Study {
        formulations: Vec::new(),
        h_over_dx: vec![HydrostaticTankConfig::default().h_over_dx],
        rows: vec![22, 45, 90],
        write: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--h-over-dx" => study.h_over_dx = list("--h-over-dx", args.next())?,
            "--rows" => study.rows = list("--rows", args.next())?,
            "--write" => study.write = Some(args.next().ok_or("--write needs a file")?),
            name => {
                let known = FORMULATIONS.iter().find(|f| **f == name).ok_or(format!(
                    "unknown argument {name:?}: expected one of {FORMULATIONS:?} or a flag"
                ))?;
                study.formulations.push(known);
            }
        }
    }
    if study.formulations.is_empty() {
        study.formulations = FORMULATIONS.to_vec();
    }
    Ok(study)
}

fn run(name: &str, config: &HydrostaticTankConfig) -> Result<HydrostaticReport, SuiteError> {
    match name {
        "wcsph" => run_hydrostatic_tank(
            Wcsph::new(Viscosity::Artificial(ArtificialViscosity::new(0.02, 0.0))),
            QuinticSpline,
            dummies,
            config,
        ),
        "delta_sph" => run_hydrostatic_tank(DeltaSph::new(0.02)?, QuinticSpline, dummies, config),
        _ => run_hydrostatic_tank(RiemannSph::new(), QuinticSpline, dummies, config),
    }
}

/// The values as a comma-separated list, as `--h-over-dx` and `--rows` take them.
fn joined<T: ToString>(values: &[T]) -> String {
    values
        .iter()
        .map(T::to_string)
        .collect::<Vec<_>>()
        .join(",")
}

fn order(coarse: f64, fine: f64, ratio: f64) -> f64 {
    (coarse / fine).ln() / ratio.ln()
}

fn main() -> Result<(), String> {
    let study = parse()?;
    let mut out = String::new();
    for &h_over_dx in &study.h_over_dx {
        let lattice = 1.0 / lattice_gradient_moment(QuinticSpline, h_over_dx) - 1.0;
        writeln!(
            out,
            "\n### h = {h_over_dx} dx (quintic spline; on the lattice 1 / M - 1 = {lattice:.2e})\n"
        )
        .map_err(|e| e.to_string())?;
        out.push_str("| combination | H/dx | particles | steps | interior L2 | interior L-inf | surface offset | gradient excess | wall band L-inf | E_k/(M g H) | window |\n");
        out.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
        let mut orders = String::new();
        for name in &study.formulations {
            let mut reports: Vec<HydrostaticReport> = Vec::new();
            for &rows in &study.rows {
                let config = HydrostaticTankConfig {
                    rows,
                    h_over_dx,
                    ..HydrostaticTankConfig::default()
                };
                let r = run(name, &config).map_err(|e| e.to_string())?;
                let row = format!(
                    "| {} | {rows} | {} | {} | {:.4} % | {:.4} % | {:+.2e} | {:+.2e} | {:.3} % | {:.2e} | {:.3}-{:.3} |\n",
                    r.name,
                    r.particles,
                    r.steps,
                    100.0 * r.mean_l2,
                    100.0 * r.mean_linf,
                    r.mean_fit.offset,
                    r.mean_fit.gradient_excess,
                    100.0 * r.mean_wall_linf,
                    r.kinetic_floor,
                    r.averaging_window.0,
                    r.averaging_window.1
                );
                print!("{row}");
                out.push_str(&row);
                reports.push(r);
            }
            for (pair, rows) in reports.windows(2).zip(study.rows.windows(2)) {
                let ratio = rows[1] as f64 / rows[0] as f64;
                let line = format!(
                    "- {name}, H/dx {} -> {}: observed order of the interior L2 {:.2}, of the wall band {:.2}\n",
                    rows[0],
                    rows[1],
                    order(pair[0].mean_l2, pair[1].mean_l2, ratio),
                    order(pair[0].mean_wall_linf, pair[1].mean_wall_linf, ratio)
                );
                print!("{line}");
                orders.push_str(&line);
            }
        }
        out.push('\n');
        out.push_str(&orders);
    }
    if let Some(path) = study.write {
        let page = format!(
            "# The hydrostatic tank's convergence\n\n\
             Generated by `cargo run --release -p sph-tests --features examples --example \
             hydrostatic_convergence -- {} --h-over-dx {} --rows {} --write {path}`; do not edit.\n\n\
             The tank of Adami, Hu & Adams (2012, sec. 6) with fixed ghost particles, to t = 2. \
             The pressure is averaged between the first and the last peak of the column's \
             acoustic ringing after the ramp, and compared on the centre line with the Tait \
             profile below the settled surface, in units of rho0 g H, leaving out one kernel \
             support below the surface and above the floor (the wall band). The interior's \
             signed error is fitted by a line in depth: its value at the surface (surface \
             offset) and its growth per depth H (gradient excess). On a regular lattice the SPH \
             gradient of a linear field is M times the exact one, M the kernel's lattice \
             moment (`sph_tests::lattice_gradient_moment`), so at a fixed h / dx a column in \
             equilibrium keeps a gradient excess of about 1 / M - 1 at every dx: the error \
             that does not converge. At h = 2 dx, M is within 1e-5 of 1. The tank's lid is 0.1 \
             above the water: at H/dx = 22 with h = 2 dx a kernel support from the surface \
             reaches the lid's ghost particles, so that row is not a clean point of the \
             sequence.\n{out}",
            study.formulations.join(" "),
            joined(&study.h_over_dx),
            joined(&study.rows),
        );
        std::fs::write(&path, page).map_err(|e| format!("cannot write {path}: {e}"))?;
    }
    Ok(())
}
