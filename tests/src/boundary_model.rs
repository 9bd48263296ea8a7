//! `check_boundary_model`: the properties every boundary model must have, on a still
//! lattice of fluid in a periodic channel.

use sph_core::{
    BoundaryModel, Domain, EquationOfState, Error, Particles, Permutation, Permute,
    SmoothingLength, Vector,
};
use sph_kernels::WendlandC2;
use sph_neighbors::CellGrid;
use sph_schemes::{BodyForce, Simulation, SimulationBuilder, Viscosity, Wcsph};

use crate::{ChannelGeometry, PropertyFailure, SplitMix64, lattice_points};

/// The still channel of [`check_boundary_model`]: `along x across` particles at spacing
/// `dx` between plates at `y = 0` and `y = across dx`, periodic along `x`, under gravity
/// `-g y` with the hydrostatic pressure `rho0 g (across dx - y)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryCheckConfig {
    /// Particles along the periodic axis.
    pub along: usize,
    /// Particles across the channel.
    pub across: usize,
    /// Lattice spacing, m.
    pub dx: f64,
    /// `h / dx` (Wendland C2, support `2h`).
    pub h_over_dx: f64,
    /// Gravity, m/s^2.
    pub gravity: f64,
    /// Bound on `|sum_i m_i a_i,x| / (M g)`: the tangential force a flat wall exerts on a
    /// still lattice, which vanishes by the lattice's symmetry up to round-off.
    pub tangential_tolerance: f64,
    /// Bound on the relative difference of any contributor state (and `gamma_i`) after
    /// the fluid is permuted: the same sums in another order.
    pub permutation_tolerance: f64,
}

impl Default for BoundaryCheckConfig {
    /// 12 x 10 particles at 1 cm, `h = 1.3 dx`, `g = 9.81`; round-off bounds 1e-10.
    fn default() -> Self {
        BoundaryCheckConfig {
            along: 12,
            across: 10,
            dx: 0.01,
            h_over_dx: 1.3,
            gravity: 9.81,
            tangential_tolerance: 1e-10,
            permutation_tolerance: 1e-10,
        }
    }
}

/// What [`check_boundary_model`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryModelReport {
    /// The model's name.
    pub name: &'static str,
    /// Contributors after `prepare`.
    pub contributors: usize,
    /// `|sum_i m_i a_i,x| / (M g)` on the still lattice.
    pub tangential_force: f64,
    /// `sum_i m_i a_i,y / (M g)`: 0 where the wall carries the column's weight exactly.
    pub weight_imbalance: f64,
    /// The largest relative difference of a contributor state or `gamma_i` after the
    /// fluid was permuted.
    pub permutation_difference: f64,
}

impl std::fmt::Display for BoundaryModelReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} contributors, tangential force {:.1e} M g, net vertical force {:+.2e} M g, \
             permuted fluid {:.1e}",
            self.name,
            self.contributors,
            self.tangential_force,
            self.weight_imbalance,
            self.permutation_difference
        )
    }
}

type Channel<B> = Simulation<f64, 2, Wcsph<f64>, WendlandC2, CellGrid<f64, 2>, B>;

/// The properties of a boundary model `make` builds for a channel geometry, on a still
/// lattice (2D, f64, WCSPH with Wendland C2, whose rates read every contributor field):
///
/// - after `prepare`, every contributor's position, velocity, density, pressure and
///   measure is finite, with positive density and measure, and so is `gamma_i`;
/// - the contributors' states and `gamma_i` do not depend on the fluid's order (to
///   [`BoundaryCheckConfig::permutation_tolerance`]), compared as sets by position;
/// - the same bits for 1, 2 and 4 threads;
/// - a still lattice against the flat walls feels no net tangential force
///   (`|sum m a_x| <= tangential_tolerance M g`).
///
/// The report also gives the net vertical force, which a model that carries the weight
/// of the column exactly makes zero (not asserted: the walls' kernel deficit differs by
/// model).
pub fn check_boundary_model<B, F>(
    make: F,
    config: &BoundaryCheckConfig,
) -> Result<BoundaryModelReport, PropertyFailure>
where
    B: BoundaryModel<f64, 2>,
    F: Fn(&ChannelGeometry) -> Result<B, Error> + Sync,
{
    let fail = |property: &'static str, detail: String| PropertyFailure {
        component: B::NAME.to_owned(),
        property,
        detail,
    };
    let build = |order: Option<&Permutation>| -> Result<Channel<B>, PropertyFailure> {
        channel(&make, config, order).map_err(|e| fail("builds", e))
    };
    let reference = build(None)?;
    let states = contributor_states(&reference);
    if let Some((k, what)) = first_non_finite(&states) {
        return Err(fail(
            "finite contributors",
            format!("contributor {k} of {}: {what}", states.len()),
        ));
    }
    let gamma = reference.boundary().renormalisation().map(<[f64]>::to_vec);
    if let Some(g) = &gamma
        && let Some((i, v)) = g
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || **v <= 0.0)
    {
        return Err(fail(
            "finite contributors",
            format!("gamma of fluid particle {i} is {v}"),
        ));
    }

    // Permutation: a fixed shuffle of the fluid.
    let n = reference.particles().len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut rng = SplitMix64(0x5eed);
    for k in (1..n).rev() {
        let j = (rng.next_u64() % (k as u64 + 1)) as usize;
        order.swap(k, j);
    }
    let permutation = Permutation::new(order).map_err(|e| fail("builds", e.to_string()))?;
    let permuted = build(Some(&permutation))?;
    let mut difference = set_difference(&states, &contributor_states(&permuted))
        .map_err(|detail| fail("independent of the fluid's order", detail))?;
    if let (Some(g), Some(h)) = (&gamma, permuted.boundary().renormalisation()) {
        for (k, &old) in permutation.order().iter().enumerate() {
            difference = difference.max(relative(g[old as usize], h[k]));
        }
    }
    if difference > config.permutation_tolerance {
        return Err(fail(
            "independent of the fluid's order",
            format!(
                "a contributor state or gamma differs by {difference:.2e} (relative) after \
                 the fluid was permuted (bound {:.1e})",
                config.permutation_tolerance
            ),
        ));
    }

    // Threads.
    let bits = state_bits(&states, gamma.as_deref());
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| fail("same bits for 1, 2 and 4 threads", e.to_string()))?;
        let sim = pool.install(|| build(None))?;
        let other = state_bits(&contributor_states(&sim), sim.boundary().renormalisation());
        if other != bits {
            let differing = other.iter().zip(&bits).filter(|(a, b)| a != b).count();
            return Err(fail(
                "same bits for 1, 2 and 4 threads",
                format!(
                    "{threads} threads: {differing} of {} contributor values differ",
                    bits.len()
                ),
            ));
        }
    }

    // Forces on the still lattice.
    let mut sim = reference;
    let masses: Vec<f64> = sim.particles().m().to_vec();
    let total_mass: f64 = masses.iter().sum();
    let weight = total_mass * config.gravity;
    let (acceleration, _) = sim.rates().map_err(|e| fail("builds", e.to_string()))?;
    let force = acceleration
        .iter()
        .zip(&masses)
        .fold(Vector::<f64, 2>::zeros(), |f, (a, &m)| f + a * m);
    let tangential = force[0].abs() / weight;
    if tangential.is_nan() || tangential > config.tangential_tolerance {
        return Err(fail(
            "no tangential force on a still lattice",
            format!(
                "|sum m a_x| = {tangential:.3e} M g (bound {:.1e})",
                config.tangential_tolerance
            ),
        ));
    }
    Ok(BoundaryModelReport {
        name: B::NAME,
        contributors: states.len(),
        tangential_force: tangential,
        weight_imbalance: force[1] / weight,
        permutation_difference: difference,
    })
}

/// The still channel, its fluid optionally permuted.
fn channel<B, F>(
    make: &F,
    config: &BoundaryCheckConfig,
    order: Option<&Permutation>,
) -> Result<Channel<B>, String>
where
    B: BoundaryModel<f64, 2>,
    F: Fn(&ChannelGeometry) -> Result<B, Error>,
{
    let dx = config.dx;
    let h = config.h_over_dx * dx;
    let rho0 = 1000.0;
    let geometry = ChannelGeometry {
        length: config.along as f64 * dx,
        width: config.across as f64 * dx,
        dx,
        support: 2.0 * h,
    };
    let depth = geometry.width;
    let c0 = 10.0 * (2.0 * config.gravity * depth).sqrt();
    let err = |e: Error| e.to_string();
    let eos = EquationOfState::linear(rho0, c0).map_err(err)?;
    let x = lattice_points([config.along, config.across], dx);
    let pressure: Vec<f64> = x
        .iter()
        .map(|p| rho0 * config.gravity * (depth - p[1]))
        .collect();
    let rho = pressure.iter().map(|&p| eos.density(p)).collect();
    let n = x.len();
    let mut particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![rho0 * dx * dx; n],
        rho,
        SmoothingLength::Uniform(h),
    )
    .and_then(|p| p.with_pressure(pressure))
    .map_err(err)?;
    if let Some(order) = order {
        particles.permute(order).map_err(err)?;
    }
    let domain = Domain::new([
        sph_core::Axis::Periodic {
            lower: 0.0,
            upper: geometry.length,
        },
        sph_core::Axis::Unbounded,
    ])
    .map_err(err)?;
    let model = make(&geometry).map_err(err)?;
    // The viscous term reads every contributor velocity; at rest it adds nothing.
    SimulationBuilder::new(particles, Wcsph::new(Viscosity::morris(1e-3)), eos)
        .kernel(WendlandC2)
        .finder(CellGrid::new(domain))
        .boundary(model)
        .body_force(BodyForce::Constant(Vector::<f64, 2>::new(
            0.0,
            -config.gravity,
        )))
        .reorder_interval(None)
        .build()
        .map_err(|e| format!("the channel does not build: {e}"))
}

/// One contributor: position, velocity, viscous velocity, density, pressure, measure.
type State = [f64; 9];

fn contributor_states<B: BoundaryModel<f64, 2>>(sim: &Channel<B>) -> Vec<State> {
    let c = sim.boundary().contributors();
    (0..c.len())
        .map(|b| {
            let vv = c.v_viscous.get(b).unwrap_or(&c.v[b]);
            [
                c.x[b][0],
                c.x[b][1],
                c.v[b][0],
                c.v[b][1],
                vv[0],
                vv[1],
                c.rho[b],
                c.p[b],
                c.measure[b],
            ]
        })
        .collect()
}

const FIELDS: [&str; 9] = [
    "x",
    "y",
    "v_x",
    "v_y",
    "viscous v_x",
    "viscous v_y",
    "density",
    "pressure",
    "measure",
];

fn first_non_finite(states: &[State]) -> Option<(usize, String)> {
    states.iter().enumerate().find_map(|(k, s)| {
        if let Some(f) = s.iter().position(|v| !v.is_finite()) {
            return Some((k, format!("{} is {}", FIELDS[f], s[f])));
        }
        for f in [6, 8] {
            if s[f] <= 0.0 {
                return Some((k, format!("{} is {} (must be positive)", FIELDS[f], s[f])));
            }
        }
        None
    })
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// The largest relative difference between two sets of contributors matched by position
/// (sorted by `x`, then `y`), or what does not match.
fn set_difference(a: &[State], b: &[State]) -> Result<f64, String> {
    if a.len() != b.len() {
        return Err(format!(
            "{} contributors, {} after the permutation",
            a.len(),
            b.len()
        ));
    }
    let sorted = |s: &[State]| {
        let mut s = s.to_vec();
        s.sort_by(|p, q| p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])));
        s
    };
    let (a, b) = (sorted(a), sorted(b));
    let mut worst: f64 = 0.0;
    for (p, q) in a.iter().zip(&b) {
        for f in 0..9 {
            // Velocities of a still lattice are round-off around zero: compare them
            // against the sound-speed scale through their absolute difference.
            let d = if (2..6).contains(&f) {
                (p[f] - q[f]).abs()
            } else {
                relative(p[f], q[f])
            };
            worst = worst.max(d);
        }
    }
    Ok(worst)
}

fn state_bits(states: &[State], gamma: Option<&[f64]>) -> Vec<u64> {
    states
        .iter()
        .flatten()
        .chain(gamma.unwrap_or(&[]))
        .map(|v| v.to_bits())
        .collect()
}
