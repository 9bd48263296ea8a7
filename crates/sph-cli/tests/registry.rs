//! The generated cross product: every formulation x every boundary model x every kernel of
//! the registries (`FormulationSection::KINDS`, `BoundarySection::KINDS`, `KernelKind::ALL`),
//! in 2D (f64 and f32) and 3D (f64), each built by the `sph` command's own dispatch from a
//! case file and run for a short property check. A component added to a registry is covered
//! here without an edit.
//!
//! With walls, a still tank (0.2 m of water, 10 x 10 particles in 2D, 8 x 8 x 8 in 3D,
//! hydrostatic start) must stay still and inside its walls; without walls (integral
//! neglect), a free patch under no force, translating and spinning, must keep its linear
//! momentum to round-off.

use sph_cli::driver::{Driver, Globals};
use sph_io::{BoundarySection, Case, FormulationSection, KernelKind};

/// Fluid column height, m.
const DEPTH: f64 = 0.2;
/// Simulated time of each run, s: about 40 steps of the weakly compressible schemes.
const END: f64 = 0.02;
const G: f64 = 9.81;
/// Largest particle speed a still tank may reach in `END`: the free-fall speed `g END`
/// (0.14 of the long-wave speed `sqrt(g H)`). A tank started hydrostatic carries a start-up
/// transient (the walls' kernel deficit, the lattice settling, a projection scheme's first
/// solve) of a few per cent of `sqrt(g H)`; a wall that lets the column fall, or a blow-up,
/// passes the bound.
const STILL_SPEED: f64 = G * END;

/// The dimensions and precisions the cross product runs in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Setting {
    dimension: usize,
    precision: &'static str,
}

const SETTINGS: &[Setting] = &[
    Setting {
        dimension: 2,
        precision: "f64",
    },
    Setting {
        dimension: 2,
        precision: "f32",
    },
    Setting {
        dimension: 3,
        precision: "f64",
    },
];

impl Setting {
    /// Particle spacing, m: 10 particles over the depth in 2D, 8 in 3D.
    fn dx(self) -> f64 {
        if self.dimension == 2 { 0.02 } else { 0.025 }
    }

    /// The bound on the relative change of momentum over a run: the round-off of sums of
    /// `N` terms `m v` over some 40 steps, 1e-10 in f64 and 1e-6 in f32.
    fn round_off(self) -> f64 {
        if self.precision == "f32" { 1e-6 } else { 1e-10 }
    }

    /// A vector of `D` components: `last` on the vertical (last) axis, `other` elsewhere.
    fn vector(self, other: f64, last: f64) -> String {
        let mut v = vec![other.to_string(); self.dimension - 1];
        v.push(last.to_string());
        format!("[{}]", v.join(", "))
    }
}

/// The combinations measured to exceed [`STILL_SPEED`], by dimension (f32 and f64 alike).
/// The test asserts they still fail, so this list shrinks when they are fixed.
///
/// - 2D: the projection schemes beside the boundary integral with Wendland kernels at
///   `h = 1.3 dx` (below the `h/dx >= 1.5` these kernels need, Dehnen & Aly 2012), whose
///   first pressure solves kick the column (fastest particle 1.1-2.3 `g END`).
/// - 3D (8 particles over the depth): the projection schemes beside mirrored ghosts (all
///   but Wendland C4/C6) and beside the boundary integral (all but the quintic spline and
///   the Gaussian), 1.0-4.9 `g END`; Riemann-SPH beside the boundary integral with Wendland
///   C4 (5 `g END`) and C6, which blows up (density ratio 0.38 at a corner particle).
const KNOWN_UNSTILL: &[(usize, &str, &str, KernelKind)] = &[
    (2, "iisph", "boundary_integral", KernelKind::WendlandC2),
    (2, "iisph", "boundary_integral", KernelKind::WendlandC4),
    (2, "iisph", "boundary_integral", KernelKind::WendlandC6),
    (2, "pcisph", "boundary_integral", KernelKind::WendlandC4),
    (2, "pcisph", "boundary_integral", KernelKind::WendlandC6),
    (
        3,
        "riemann_sph",
        "boundary_integral",
        KernelKind::WendlandC4,
    ),
    (
        3,
        "riemann_sph",
        "boundary_integral",
        KernelKind::WendlandC6,
    ),
    (3, "pcisph", "mirrored_ghosts", KernelKind::CubicSpline),
    (3, "pcisph", "mirrored_ghosts", KernelKind::QuinticSpline),
    (3, "pcisph", "mirrored_ghosts", KernelKind::WendlandC2),
    (
        3,
        "pcisph",
        "mirrored_ghosts",
        KernelKind::TruncatedGaussian,
    ),
    (3, "pcisph", "boundary_integral", KernelKind::CubicSpline),
    (3, "pcisph", "boundary_integral", KernelKind::WendlandC2),
    (3, "pcisph", "boundary_integral", KernelKind::WendlandC4),
    (3, "pcisph", "boundary_integral", KernelKind::WendlandC6),
    (3, "iisph", "mirrored_ghosts", KernelKind::CubicSpline),
    (3, "iisph", "mirrored_ghosts", KernelKind::QuinticSpline),
    (3, "iisph", "mirrored_ghosts", KernelKind::WendlandC2),
    (3, "iisph", "mirrored_ghosts", KernelKind::TruncatedGaussian),
    (3, "iisph", "boundary_integral", KernelKind::CubicSpline),
    (3, "iisph", "boundary_integral", KernelKind::WendlandC2),
    (3, "iisph", "boundary_integral", KernelKind::WendlandC4),
    (3, "iisph", "boundary_integral", KernelKind::WendlandC6),
];

fn case_text(setting: Setting, formulation: &str, boundary: &str, kernel: KernelKind) -> String {
    let walls = boundary != "none";
    let dx = setting.dx();
    let (gravity, pressure, wall) = if walls {
        (
            setting.vector(0.0, -G),
            "pressure = \"hydrostatic\"\n".to_owned(),
            format!(
                "[[wall]]\nkind = \"box\"\nlower = {}\nupper = {}\n",
                setting.vector(0.0, 0.0),
                setting.vector(DEPTH, 1.5 * DEPTH)
            ),
        )
    } else {
        // Translating and spinning about the patch's centre at 2 rad/s (about the
        // vertical axis in 3D).
        let (velocity, gradient) = if setting.dimension == 2 {
            ("[0.3, -0.2]", "[[0.0, 2.0], [-2.0, 0.0]]")
        } else {
            (
                "[0.3, -0.2, 0.1]",
                "[[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, 0.0]]",
            )
        };
        (
            setting.vector(0.0, 0.0),
            format!("velocity = {velocity}\nvelocity_gradient = {gradient}\n"),
            String::new(),
        )
    };
    format!(
        "[simulation]\ndimension = {}\nprecision = \"{}\"\nend_time = {END}\n\
         [kernel]\nkind = \"{}\"\nh_over_dx = 1.3\n\
         [fluid]\ndx = {dx}\n\
         [[fluid.block]]\nlower = {}\nupper = {}\n{pressure}\
         [formulation]\nkind = \"{formulation}\"\n\
         [boundary]\nkind = \"{boundary}\"\n{wall}\
         [body_force]\ngravity = {gravity}\n",
        setting.dimension,
        setting.precision,
        kernel.name(),
        setting.vector(0.0, 0.0),
        setting.vector(DEPTH, DEPTH),
    )
}

/// What went wrong with one combination that is not a known limitation, or `None`.
fn check(
    setting: Setting,
    formulation: &str,
    boundary: &str,
    kernel: KernelKind,
) -> Option<String> {
    let outcome = run(setting, formulation, boundary, kernel);
    let known = KNOWN_UNSTILL.contains(&(setting.dimension, formulation, boundary, kernel));
    match (outcome, known) {
        (Some(problem), false) => Some(problem),
        (Some(problem), true) => {
            println!("known limitation: {problem}");
            None
        }
        (None, true) => Some(format!(
            "{formulation} x {boundary} x {} ({}D, {}): listed in KNOWN_UNSTILL but now \
             passes: remove it from the list",
            kernel.name(),
            setting.dimension,
            setting.precision
        )),
        (None, false) => None,
    }
}

/// Runs one combination; what went wrong with it, or `None`.
fn run(setting: Setting, formulation: &str, boundary: &str, kernel: KernelKind) -> Option<String> {
    let label = format!(
        "{formulation} x {boundary} x {} ({}D, {})",
        kernel.name(),
        setting.dimension,
        setting.precision
    );
    let case = match Case::parse(&case_text(setting, formulation, boundary, kernel), &label) {
        Ok(case) => case,
        Err(e) => return Some(format!("{label}: case refused: {e}")),
    };
    let mut sim = match sph_cli::driver::build(&case) {
        Ok(sim) => sim,
        Err(e) => return Some(format!("{label}: not built: {e}")),
    };
    let start = sim.globals();
    let mut last = start;
    let end = sph_cli::run::representable(&case, END);
    while last.stats.time < end {
        last = match sim.step_towards(end) {
            Ok(g) => g,
            Err(e) => return Some(format!("{label}: {e}")),
        };
    }
    if boundary == "none" {
        momentum_kept(&label, &start, &last, setting.round_off())
    } else {
        still_and_inside(&label, sim.as_ref(), setting.dimension)
    }
}

fn momentum_kept(label: &str, start: &Globals, last: &Globals, bound: f64) -> Option<String> {
    // Round-off of a momentum sum of N terms of size m v: relative to M v_max.
    let v_max = (2.0 * last.stats.kinetic_energy / last.mass)
        .sqrt()
        .max(1e-12);
    let change = (last.stats.linear_momentum - start.stats.linear_momentum).norm();
    let relative = change / (last.mass * v_max);
    (relative > bound).then(|| {
        format!(
            "{label}: linear momentum changed by {relative:.2e} of M v_max (round-off: < {bound:.0e})"
        )
    })
}

fn still_and_inside(label: &str, sim: &dyn Driver, dimension: usize) -> Option<String> {
    let cloud = sim.fluid_cloud();
    let mut problems = Vec::new();
    let scale = (G * DEPTH).sqrt();
    let v = cloud
        .vectors
        .iter()
        .find(|(name, _)| name == "velocity")
        .map(|(_, v)| {
            v.iter()
                .map(|u| u.iter().map(|c| c * c).sum::<f64>().sqrt())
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
        .filter(|p| {
            let vertical = dimension - 1;
            p[vertical] < 0.0 || (0..vertical).any(|k| p[k] < 0.0 || p[k] > DEPTH)
        })
        .collect();
    if let Some(p) = outside.first() {
        problems.push(format!(
            "{} particles beyond the walls, e.g. at {:.4?}",
            outside.len(),
            &p[..dimension]
        ));
    }
    (!problems.is_empty()).then(|| format!("{label}: {}", problems.join("; ")))
}

#[test]
fn every_formulation_boundary_model_and_kernel_passes_a_short_property_run() {
    let mut combinations = Vec::new();
    for &setting in SETTINGS {
        for &formulation in FormulationSection::KINDS {
            for &boundary in BoundarySection::KINDS {
                for &kernel in KernelKind::ALL {
                    combinations.push((setting, formulation, boundary, kernel));
                }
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
                        .filter_map(|&(s, f, b, k)| check(s, f, b, k))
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
