//! The generated cross product: every formulation x every boundary model x every kernel of
//! the registries (`FormulationSection::KINDS`, `BoundarySection::KINDS`, `KernelKind::ALL`),
//! each built by the `sph` command's own dispatch from a case file and run for a short
//! property check. A component added to a registry is covered here without an edit.
//!
//! With walls, a still tank (0.2 m of water, 10 x 10 particles, hydrostatic start) must
//! stay still and inside its walls; without walls (integral neglect), a free patch under no
//! force, translating and spinning, must keep its linear momentum to round-off.

use sph_cli::driver::{Driver, Globals};
use sph_io::{BoundarySection, Case, FormulationSection, KernelKind};

/// Fluid column height and particle spacing, m.
const DEPTH: f64 = 0.2;
const DX: f64 = 0.02;
/// Simulated time of each run, s: about 40 steps of the weakly compressible schemes.
const END: f64 = 0.02;
const G: f64 = 9.81;
/// Largest particle speed a still tank may reach in `END`: the free-fall speed `g END`
/// (0.14 of the long-wave speed `sqrt(g H)`). A tank started hydrostatic carries a start-up
/// transient (the walls' kernel deficit, the lattice settling, a projection scheme's first
/// solve) of a few per cent of `sqrt(g H)`; a wall that lets the column fall, or a blow-up,
/// passes the bound.
const STILL_SPEED: f64 = G * END;

/// The combinations measured to exceed [`STILL_SPEED`]: the projection schemes beside the
/// boundary integral with Wendland kernels at `h = 1.3 dx` (below the `h/dx >= 1.5` these
/// kernels need, Dehnen & Aly 2012), whose first pressure solves kick the column (fastest
/// particle 1.1-2.3 `g END`). The test asserts they still fail, so this list shrinks when
/// they are fixed.
const KNOWN_UNSTILL: &[(&str, &str, KernelKind)] = &[
    ("iisph", "boundary_integral", KernelKind::WendlandC2),
    ("iisph", "boundary_integral", KernelKind::WendlandC4),
    ("iisph", "boundary_integral", KernelKind::WendlandC6),
    ("pcisph", "boundary_integral", KernelKind::WendlandC4),
    ("pcisph", "boundary_integral", KernelKind::WendlandC6),
];

fn case_text(formulation: &str, boundary: &str, kernel: KernelKind) -> String {
    let walls = boundary != "none";
    let (gravity, pressure, wall) = if walls {
        (
            format!("[0.0, {}]", -G),
            "pressure = \"hydrostatic\"\n",
            format!(
                "[[wall]]\nkind = \"box\"\nlower = [0.0, 0.0]\nupper = [{DEPTH}, {}]\n",
                1.5 * DEPTH
            ),
        )
    } else {
        // Translating and spinning about the patch's centre (0.1, 0.1) at 2 rad/s.
        (
            "[0.0, 0.0]".to_owned(),
            "velocity = [0.3, -0.2]\nvelocity_gradient = [[0.0, 2.0], [-2.0, 0.0]]\n",
            String::new(),
        )
    };
    format!(
        "[simulation]\ndimension = 2\nend_time = {END}\n\
         [kernel]\nkind = \"{}\"\nh_over_dx = 1.3\n\
         [fluid]\ndx = {DX}\n\
         [[fluid.block]]\nlower = [0.0, 0.0]\nupper = [{DEPTH}, {DEPTH}]\n{pressure}\
         [formulation]\nkind = \"{formulation}\"\n\
         [boundary]\nkind = \"{boundary}\"\n{wall}\
         [body_force]\ngravity = {gravity}\n",
        kernel.name()
    )
}

/// What went wrong with one combination that is not a known limitation, or `None`.
fn check(formulation: &str, boundary: &str, kernel: KernelKind) -> Option<String> {
    let outcome = run(formulation, boundary, kernel);
    let known = KNOWN_UNSTILL.contains(&(formulation, boundary, kernel));
    match (outcome, known) {
        (Some(problem), false) => Some(problem),
        (Some(problem), true) => {
            println!("known limitation: {problem}");
            None
        }
        (None, true) => Some(format!(
            "{formulation} x {boundary} x {}: listed in KNOWN_UNSTILL but now passes: \
             remove it from the list",
            kernel.name()
        )),
        (None, false) => None,
    }
}

/// Runs one combination; what went wrong with it, or `None`.
fn run(formulation: &str, boundary: &str, kernel: KernelKind) -> Option<String> {
    let label = format!("{formulation} x {boundary} x {}", kernel.name());
    let case = match Case::parse(&case_text(formulation, boundary, kernel), &label) {
        Ok(case) => case,
        Err(e) => return Some(format!("{label}: case refused: {e}")),
    };
    let mut sim = match sph_cli::driver::build(&case) {
        Ok(sim) => sim,
        Err(e) => return Some(format!("{label}: not built: {e}")),
    };
    let start = sim.globals();
    let mut last = start;
    while last.stats.time < END {
        last = match sim.step_towards(END) {
            Ok(g) => g,
            Err(e) => return Some(format!("{label}: {e}")),
        };
    }
    if boundary == "none" {
        momentum_kept(&label, &start, &last)
    } else {
        still_and_inside(&label, sim.as_ref())
    }
}

fn momentum_kept(label: &str, start: &Globals, last: &Globals) -> Option<String> {
    // Round-off of a momentum sum of N terms of size m v: relative to M v_max.
    let v_max = (2.0 * last.stats.kinetic_energy / last.mass)
        .sqrt()
        .max(1e-12);
    let change = (last.stats.linear_momentum - start.stats.linear_momentum).norm();
    let relative = change / (last.mass * v_max);
    (relative > 1e-10).then(|| {
        format!(
            "{label}: linear momentum changed by {relative:.2e} of M v_max (round-off: < 1e-10)"
        )
    })
}

fn still_and_inside(label: &str, sim: &dyn Driver) -> Option<String> {
    let cloud = sim.fluid_cloud();
    let mut problems = Vec::new();
    let scale = (G * DEPTH).sqrt();
    let v = cloud
        .vectors
        .iter()
        .find(|(name, _)| name == "velocity")
        .map(|(_, v)| {
            v.iter()
                .map(|u| (u[0] * u[0] + u[1] * u[1]).sqrt())
                .fold(0.0, f64::max)
        })
        .expect("the fluid cloud carries its velocity");
    if v > STILL_SPEED {
        problems.push(format!(
            "fastest particle {:.3} m/s, {:.3} of sqrt(g H) (bound g t = {STILL_SPEED:.3} m/s)",
            v,
            v / scale
        ));
    }
    let outside: Vec<_> = cloud
        .points
        .iter()
        .filter(|p| p[0] < 0.0 || p[0] > DEPTH || p[1] < 0.0)
        .collect();
    if let Some(p) = outside.first() {
        problems.push(format!(
            "{} particles beyond the walls, e.g. at ({:.4}, {:.4})",
            outside.len(),
            p[0],
            p[1]
        ));
    }
    (!problems.is_empty()).then(|| format!("{label}: {}", problems.join("; ")))
}

#[test]
fn every_formulation_boundary_model_and_kernel_passes_a_short_property_run() {
    let mut combinations = Vec::new();
    for &formulation in FormulationSection::KINDS {
        for &boundary in BoundarySection::KINDS {
            for &kernel in KernelKind::ALL {
                combinations.push((formulation, boundary, kernel));
            }
        }
    }
    let total = combinations.len();
    let failures: Vec<String> = std::thread::scope(|scope| {
        let half = combinations.len().div_ceil(2);
        let runs: Vec<_> = combinations
            .chunks(half)
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .filter_map(|&(f, b, k)| check(f, b, k))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        runs.into_iter().flat_map(|r| r.join().unwrap()).collect()
    });
    assert!(
        failures.is_empty(),
        "{} of {total} combinations failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
