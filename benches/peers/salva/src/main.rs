//! Times salva3d 0.10 (DFSPH, Bender & Koschier 2017; cubic spline; one layer of
//! boundary particles whose volumes salva computes, Akinci et al. 2012) on issue 8's
//! SPlisHSPlasH scene: a water column 0.5 x 1.0 x 0.5 m (y up) in a closed box
//! 1.6 x 1.0 x 0.67 m, particle spacing 2 r = 0.0125 m, output off.
//!
//! salva takes the step it is given (its CFL substepping is disabled in 0.10), so the
//! step follows SPlisHSPlasH's rule here: `dt = 0.4 (2 r) / max |v + g dt|`, at most
//! 5 ms (SPlisHSPlasH's `cflMaxTimeStepSize` in `splishsplash.py`). Its pressure
//! solve stops at an average compression of `--max-error` (a fraction: salva compares
//! it with `mean max(rho/rho0 - 1, 0)`, not a percentage as its doc comment says).
//!
//! After `--warmup` steps, `--steps` steps are timed; one JSON line goes to stdout.
//! Threads: `RAYON_NUM_THREADS` (salva's `parallel` feature).
//!
//!     cargo run --release --manifest-path benches/peers/salva/Cargo.toml -- --steps 30

use std::time::Instant;

use salva3d::kernel::CubicSplineKernel;
use salva3d::math::{Real, Vector};
use salva3d::object::interaction_groups::InteractionGroups;
use salva3d::object::{Boundary, Fluid};
use salva3d::solver::{DFSPHSolver, DfsphParameters};
use salva3d::LiquidWorld;

const BOX: [Real; 3] = [1.6, 1.0, 0.67];
const COLUMN: [Real; 3] = [0.5, 1.0, 0.5];
const GRAVITY: Real = -9.81;

struct Options {
    spacing: Real,
    steps: usize,
    warmup: usize,
    max_error: Real,
}

fn options() -> Result<Options, String> {
    let mut o = Options {
        spacing: 0.0125,
        steps: 30,
        warmup: 3,
        max_error: 1e-3,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--spacing" => o.spacing = value.parse().map_err(|e| bad(&e))?,
            "--steps" => o.steps = value.parse().map_err(|e| bad(&e))?,
            "--warmup" => o.warmup = value.parse().map_err(|e| bad(&e))?,
            "--max-error" => o.max_error = value.parse().map_err(|e| bad(&e))?,
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    Ok(o)
}

/// Lattice points `(k + 1/2) dx` filling `[0, upper)` along each axis.
fn column(dx: Real) -> Vec<Vector<Real>> {
    let n = COLUMN.map(|l| (l / dx).round() as usize);
    let mut points = Vec::with_capacity(n[0] * n[1] * n[2]);
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let at = |c: usize| (c as Real + 0.5) * dx;
                points.push(Vector::new(at(i), at(j), at(k)));
            }
        }
    }
    points
}

/// One layer of wall particles on the six faces of the box, half a spacing outside it
/// (one spacing from the first fluid layer), on the lattice of the fluid.
fn walls(dx: Real) -> Vec<Vector<Real>> {
    let n = BOX.map(|l| (l / dx).round() as i64);
    let mut points = Vec::new();
    for i in -1..=n[0] {
        for j in -1..=n[1] {
            for k in -1..=n[2] {
                let outside = |c: i64, m: i64| c == -1 || c == m;
                if outside(i, n[0]) || outside(j, n[1]) || outside(k, n[2]) {
                    let at = |c: i64| (c as Real + 0.5) * dx;
                    points.push(Vector::new(at(i), at(j), at(k)));
                }
            }
        }
    }
    points
}

fn main() -> Result<(), String> {
    let o = options()?;
    let r = o.spacing / 2.0;
    let parameters = DfsphParameters {
        max_density_error: o.max_error,
        ..DfsphParameters::default()
    };
    // Smoothing factor 2: support 4 r = 2 dx, SPlisHSPlasH's.
    let mut world = LiquidWorld::new(
        DFSPHSolver::<CubicSplineKernel, CubicSplineKernel>::with_parameters(parameters),
        r,
        2.0,
        1.0,
    );
    let fluid = world.add_fluid(Fluid::new(
        column(o.spacing),
        r,
        1000.0,
        InteractionGroups::all(),
    ));
    let wall_points = walls(o.spacing);
    let n_walls = wall_points.len();
    world.add_boundary(Boundary::new(wall_points, InteractionGroups::all()));
    let n_fluid = world.fluids()[fluid].num_particles();
    let g = Vector::new(0.0, GRAVITY, 0.0);

    let mut dt: Real = 0.001;
    let (mut timed, mut simulated) = (0.0_f64, 0.0_f64);
    for step in 0..o.warmup + o.steps {
        let f = &world.fluids()[fluid];
        let v_max = f
            .velocities
            .iter()
            .map(|v| (v + g * dt).norm())
            .fold(0.0, Real::max);
        dt = if v_max > 0.0 {
            (0.4 * o.spacing / v_max).min(0.005)
        } else {
            0.005
        };
        let start = Instant::now();
        world.step(dt, &g);
        if step >= o.warmup {
            timed += start.elapsed().as_secs_f64();
            simulated += f64::from(dt);
        }
        let f = &world.fluids()[fluid];
        if let Some(bad) = f
            .positions
            .iter()
            .position(|x| !x.iter().all(|c| c.is_finite()))
        {
            return Err(format!("blew up at step {step}: particle {bad}"));
        }
    }
    let ns = timed * 1e9 / (n_fluid as f64 * o.steps as f64);
    println!(
        "{{\"code\": \"salva3d 0.10.0\", \"method\": \"DFSPH\", \"fluid\": {n_fluid}, \"walls\": {n_walls}, \
         \"steps\": {}, \"threads\": {}, \"wall_s\": {timed}, \"simulated_s\": {simulated}, \
         \"ns_per_particle_step\": {ns}, \"wall_s_per_simulated_s\": {}}}",
        o.steps,
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into()),
        timed / simulated
    );
    Ok(())
}
