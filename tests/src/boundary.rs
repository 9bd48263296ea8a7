//! The reusable boundary checks: the hydrostatic tank of Adami, Hu & Adams (2012, sec. 6) in
//! 2D or 3D, with its pressure profile against the EOS-consistent exact one and the
//! no-penetration check, for any formulation, kernel and boundary model.

use sph_core::{BoundaryModel, EquationOfState, Kernel, Particles, SmoothingLength, Vector};
use sph_schemes::{BodyForce, Formulation, SimulationBuilder, StepKind};

use crate::validation::{reference_table, settled_surface};
use crate::{PropertyFailure, SuiteError};

/// The hydrostatic tank: water depth `H = 0.9` on a lattice of `H / dx` rows, in a tank
/// `widths` wide (2 in 2D, as in the paper) with a lid at height 1 (both rounded to whole
/// lattice spacings, so every wall lies `dx / 2` from the fluid); gravity `g = 1` along the
/// last axis, ramped in over `t_damp = 1` as `g (sin((t / t_damp - 1/2) pi) + 1) / 2`;
/// `rho0 = 1000`, `c0 = 10 sqrt(g H)` (Cole EOS), `h = 1.2 dx`, run to `t = 2`, starting at
/// rest density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticTankConfig {
    /// Rows of fluid particles over the depth, `H / dx`.
    pub rows: usize,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// End time.
    pub end_time: f64,
    /// The tank's horizontal extents (the first `D - 1` are used).
    pub widths: [f64; 2],
}

impl Default for HydrostaticTankConfig {
    fn default() -> Self {
        HydrostaticTankConfig {
            rows: 45,
            h_over_dx: 1.2,
            end_time: 2.0,
            widths: [2.0, 0.5],
        }
    }
}

/// What a boundary model is built from: the tank's corners, the particle spacing and the
/// kernel's support radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TankGeometry<const D: usize> {
    /// The lower corner (the origin).
    pub lower: Vector<f64, D>,
    /// The upper corner (the lid on the last axis).
    pub upper: Vector<f64, D>,
    /// The fluid lattice spacing; fluid particles sit at `lower + (i + 1/2) dx`.
    pub dx: f64,
    /// The kernel's support radius.
    pub support: f64,
}

/// What a hydrostatic-tank run measured. Pressure errors are `|p - p_exact| / (rho0 g H)`
/// over the particles within `dx` of the tank's vertical centre line, against the Tait
/// profile of `hydrostatic_profiles.csv` read at the depth below the settled surface
/// ([`settled_surface`]: the column keeps its mass `rho0 H`), or, for an incompressible
/// ([`StepKind::Projection`]) scheme, against `rho0 g (H - y)`.
#[derive(Clone, Debug, PartialEq)]
pub struct HydrostaticReport {
    /// Formulation, boundary model and kernel.
    pub name: String,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// The end state's L-infinity error in the interior (leaving out the bands within one
    /// kernel support of the free surface and of the bottom wall).
    pub linf: f64,
    /// The end state's root-mean-square error in the interior.
    pub l2: f64,
    /// The end state's L-infinity error in the band within one support of the bottom.
    pub wall_linf: f64,
    /// The interior L-infinity error of the time-averaged pressure. The end state still
    /// carries the ringing of the column's fundamental acoustic mode (period about
    /// `4 H / c0`), which the ramp leaves at about 1.6 % of `rho0 g H` at mid-depth and which
    /// hardly decays. A weakly compressible run is averaged between the first and the last
    /// peak of that ringing after the ramp (in the mean pressure of the fluid), so over
    /// whole periods of the mode as it runs; a window of the nominal period is about 0.6 %
    /// too long at `H / dx = 45` and leaves up to 5e-5 `rho0 g H` of the ringing in the
    /// mean. A projection scheme, or a run that saw fewer than two peaks a period apart
    /// (within 10 %), is averaged over the last nominal period.
    pub mean_linf: f64,
    /// The interior root-mean-square error of the averaged pressure.
    pub mean_l2: f64,
    /// The wall band's L-infinity error of the averaged pressure.
    pub mean_wall_linf: f64,
    /// The averaged pressure's interior error as a line in depth: surface offset and
    /// gradient excess.
    pub mean_fit: ErrorLine,
    /// The interior L-infinity error of the averaged pressure smoothed over the kernel
    /// support, `sum_j p_j W_ij / sum_j W_ij` over the fluid: the part of the pressure
    /// field the particles feel. A checkerboard on the lattice, which an incompressible
    /// scheme's pressure system leaves nearly undetermined (it is close to the null space
    /// of the symmetric SPH gradient), exerts no force and is left out.
    pub smoothed_linf: f64,
    /// The interior root-mean-square error of the smoothed averaged pressure.
    pub smoothed_l2: f64,
    /// `E_k / (M g H)` at the end.
    pub kinetic_floor: f64,
    /// The share of that kinetic energy carried by particles within one kernel support of
    /// a wall (floor or sides).
    pub kinetic_wall_share: f64,
    /// The fastest particle at the end: its position in units of `dx` and its speed in
    /// units of `sqrt(g H)`.
    pub fastest: (Vec<f64>, f64),
    /// The smallest distance of a fluid particle from a wall over every step of the run (a
    /// negative value is a penetration).
    pub min_wall_distance: f64,
    /// The time window the averaged pressure is taken over, `(start, end)`.
    pub averaging_window: (f64, f64),
    /// For a projection scheme, the largest average density error of its pressure solves
    /// over the run and the number of solves that missed their tolerance.
    pub solves: Option<SolveSummary>,
}

/// What the pressure solves of a projection scheme did over a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSummary {
    /// The largest average density error of a solve.
    pub worst_average: f64,
    /// Solves that missed their tolerance.
    pub unconverged: u64,
    /// Mean iterations per solve.
    pub mean_iterations: f64,
}

impl std::fmt::Display for HydrostaticReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: pressure on the centre line against the Tait profile, end state: interior L-inf {:.3} %, L2 {:.3} %, wall band L-inf {:.3} %; time-averaged: interior L-inf {:.3} %, L2 {:.3} % (as a line in depth: {:+.2e} at the surface, gradient excess {:+.2e}), wall band {:.3} %, smoothed over the kernel interior L-inf {:.3} %, L2 {:.3} % (of rho0 g H); E_k/(M g H) = {:.2e}; closest approach to a wall {:.4}; averaged over t in [{:.4}, {:.4}]",
            self.name,
            self.particles,
            self.steps,
            100.0 * self.linf,
            100.0 * self.l2,
            100.0 * self.wall_linf,
            100.0 * self.mean_linf,
            100.0 * self.mean_l2,
            self.mean_fit.offset,
            self.mean_fit.gradient_excess,
            100.0 * self.mean_wall_linf,
            100.0 * self.smoothed_linf,
            100.0 * self.smoothed_l2,
            self.kinetic_floor,
            self.min_wall_distance,
            self.averaging_window.0,
            self.averaging_window.1
        )?;
        write!(
            f,
            "; E_k within a support of a wall {:.0} %, fastest particle {:.2e} sqrt(g H) at {:.1?} dx",
            100.0 * self.kinetic_wall_share,
            self.fastest.1,
            self.fastest.0
        )?;
        if let Some(s) = &self.solves {
            write!(
                f,
                "; solves: worst average density error {:.2e}, {} above the tolerance, {:.1} iterations per step",
                s.worst_average, s.unconverged, s.mean_iterations
            )?;
        }
        Ok(())
    }
}

/// The lattice `(i + 1/2) dx` with `cells[k]` points along axis `k`, axis 0 fastest.
pub fn lattice_points<const D: usize>(cells: [usize; D], dx: f64) -> Vec<Vector<f64, D>> {
    let mut x = Vec::with_capacity(cells.iter().product());
    if cells.contains(&0) {
        return x;
    }
    let mut index = [0usize; D];
    'lattice: loop {
        x.push(Vector::<f64, D>::from_fn(|k, _| {
            (index[k] as f64 + 0.5) * dx
        }));
        for k in 0..D {
            index[k] += 1;
            if index[k] < cells[k] {
                continue 'lattice;
            }
            index[k] = 0;
        }
        return x;
    }
}

/// Fluid particles at rest at `x`, each of mass `rho0 dx^D` at density `rho0`, smoothing
/// length `h`.
pub fn particles_at<const D: usize>(
    x: Vec<Vector<f64, D>>,
    dx: f64,
    rho0: f64,
    h: f64,
) -> Result<Particles<f64, D>, sph_core::Error> {
    let n = x.len();
    Particles::new(
        x,
        vec![Vector::<f64, D>::zeros(); n],
        vec![rho0 * dx.powi(D as i32); n],
        vec![rho0; n],
        SmoothingLength::Uniform(h),
    )
}

/// The errors of one pressure field on the centre line: interior L-inf and L2, wall band
/// L-inf, and the interior's signed error fitted by a line in depth.
struct ProfileErrors {
    linf: f64,
    l2: f64,
    wall_linf: f64,
    fit: ErrorLine,
}

/// The interior's signed pressure error `(p - p_exact) / (rho0 g H)` fitted by least squares
/// as `offset + gradient_excess (H' - y) / H`, with `H'` the settled surface.
///
/// The two parts have different causes. A gradient excess is a relative error of the
/// pressure gradient that balances gravity: on a regular lattice the SPH gradient of a
/// linear field is `M` times the exact one, with `M` the lattice moment of the kernel
/// ([`lattice_gradient_moment`]), so a column in equilibrium carries `1 / M - 1`, whatever
/// `dx` is, at a fixed `h / dx` (Quinlan, Basa & Lastiwka 2006: the discretisation error of
/// SPH depends on `dx / h`). An offset is a surface that settled off `H'`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorLine {
    /// The fitted error at the surface, in units of `rho0 g H`.
    pub offset: f64,
    /// The fitted error's growth per depth `H`: the pressure gradient's relative excess.
    pub gradient_excess: f64,
}

impl ErrorLine {
    /// The least-squares line through `(depth fraction, error)` samples; zero for fewer
    /// than two distinct depths.
    fn fit(samples: &[(f64, f64)]) -> Self {
        let n = samples.len() as f64;
        let (sx, sy) = samples
            .iter()
            .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
        let (mx, my) = (sx / n, sy / n);
        let (sxx, sxy) = samples.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
            (a + (x - mx) * (x - mx), b + (x - mx) * (y - my))
        });
        if samples.len() < 2 || sxx <= 0.0 {
            return ErrorLine::default();
        }
        let gradient_excess = sxy / sxx;
        ErrorLine {
            offset: my - gradient_excess * mx,
            gradient_excess,
        }
    }
}

/// Runs the hydrostatic tank with `formulation`, `kernel` and the boundary model made by
/// `boundary` from the tank's geometry.
pub fn run_hydrostatic_tank<F, K, B, const D: usize>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce(&TankGeometry<D>) -> Result<B, sph_core::Error>,
    config: &HydrostaticTankConfig,
) -> Result<HydrostaticReport, SuiteError>
where
    F: Formulation<f64, D>,
    K: Kernel<f64, D>,
    B: BoundaryModel<f64, D>,
{
    sph_core::assert_supported_dim::<D>();
    assert!(
        D >= 2,
        "the hydrostatic tank needs a vertical and a horizontal axis"
    );
    let depth = 0.9;
    let (rho0, g) = (1000.0, 1.0);
    let dx = depth / config.rows as f64;
    let h = config.h_over_dx * dx;
    let vertical = D - 1;
    let cells: [usize; D] = std::array::from_fn(|k| {
        if k == vertical {
            config.rows
        } else {
            (config.widths[k] / dx).round() as usize
        }
    });
    let x = lattice_points(cells, dx);
    let n = x.len();
    let particles = particles_at(x, dx, rho0, h)?;
    let support = kernel.support_radius(h);
    let upper = Vector::<f64, D>::from_fn(|k, _| {
        if k == vertical {
            (1.0 / dx).round() * dx
        } else {
            cells[k] as f64 * dx
        }
    });
    let geometry = TankGeometry {
        lower: Vector::<f64, D>::zeros(),
        upper,
        dx,
        support,
    };
    let walls = boundary(&geometry)?;
    let c0 = 10.0 * (g * depth).sqrt();
    let eos = EquationOfState::cole(rho0, c0)?;
    let name = format!("{} + {} + {}", formulation.name(), B::NAME, K::NAME);
    // An incompressible scheme's exact state is the linear profile under the surface at H;
    // a weakly compressible one's is the Tait profile under the settled surface.
    let incompressible = formulation.step_kind() == StepKind::Projection;
    let mut gravity = Vector::<f64, D>::zeros();
    gravity[vertical] = -g;
    let t_damp = 1.0;
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .boundary(walls)
        .body_force(BodyForce::Ramped { g: gravity, t_damp })
        .build()?;
    let wall_distance = |x: &Vector<f64, D>| -> f64 {
        (0..D)
            .map(|k| x[k].min(upper[k] - x[k]))
            .fold(f64::MAX, f64::min)
    };
    let period = 4.0 * depth / c0;
    let window_start = config.end_time - period;
    let mut last_period = vec![0.0; n];
    let mut window = 0.0;
    let mut locked = PeakLockedMean::new(n, t_damp, period);
    let mut min_wall_distance = f64::MAX;
    let mut steps = 0;
    let mut solves: Option<SolveSummary> = None;
    while sim.time() < config.end_time {
        let dt = sim.step_towards(config.end_time)?.dt;
        steps += 1;
        if let Some(r) = sim.last_solve() {
            let s = solves.get_or_insert(SolveSummary {
                worst_average: 0.0,
                unconverged: 0,
                mean_iterations: 0.0,
            });
            s.worst_average = s.worst_average.max(r.errors.average);
            s.unconverged += u64::from(!r.converged);
            s.mean_iterations += f64::from(r.iterations);
        }
        let p = sim.particles();
        min_wall_distance = p
            .x()
            .iter()
            .map(wall_distance)
            .fold(min_wall_distance, f64::min);
        if sim.time() > window_start {
            // Rectangle rule in time, by original particle (the driver reorders them).
            for (i, &original) in sim.original_indices().iter().enumerate() {
                last_period[original as usize] += p.p()[i] * dt;
            }
            window += dt;
        }
        if !incompressible {
            locked.record(sim.time(), dt, p.p(), sim.original_indices());
        }
    }
    // The mean over whole periods of the ringing where two of its peaks were seen, else
    // over the last nominal period.
    let (averaged, averaging_window) = match locked.mean() {
        Some((mean, start, end)) => (mean, (start, end)),
        None => (
            last_period
                .iter()
                .map(|integral| integral / window)
                .collect(),
            (config.end_time - window, config.end_time),
        ),
    };
    let table = reference_table("hydrostatic_profiles.csv")?;
    let (surface, column) = if incompressible {
        (depth, "p_incompressible")
    } else {
        (settled_surface(&table)? * depth, "p_tait7")
    };
    let p = sim.particles();
    let errors = |pressure: &dyn Fn(usize) -> f64| -> Result<ProfileErrors, SuiteError> {
        let (mut linf, mut sum2, mut count, mut wall_linf) = (0.0_f64, 0.0, 0usize, 0.0_f64);
        let mut interior = Vec::new();
        for i in 0..n {
            let xi = p.x()[i];
            if (0..vertical).any(|k| (xi[k] - 0.5 * upper[k]).abs() >= dx) {
                continue;
            }
            let y = xi[vertical];
            // Bands: within one kernel support of the free surface the pressure tends to
            // zero over a truncated kernel (left out); within one support of the bottom
            // wall is the wall band; the rest is the interior.
            let near_surface = surface - y < support;
            let near_wall = y < support;
            // The table is a function of depth below the surface: read it at the settled
            // column's depth, 1 - (H' - y) / H.
            let at = (1.0 - (surface - y) / depth).clamp(0.0, 1.0);
            let exact = table.interpolate("y_over_H", column, at)?;
            let signed = pressure(i) / (rho0 * g * depth) - exact;
            let e = signed.abs();
            if near_wall {
                wall_linf = wall_linf.max(e);
            } else if !near_surface {
                linf = linf.max(e);
                sum2 += e * e;
                count += 1;
                interior.push(((surface - y) / depth, signed));
            }
        }
        Ok(ProfileErrors {
            linf,
            l2: (sum2 / count.max(1) as f64).sqrt(),
            wall_linf,
            fit: ErrorLine::fit(&interior),
        })
    };
    let end = errors(&|i| p.p()[i])?;
    let originals = sim.original_indices();
    let mean = errors(&|i| averaged[originals[i] as usize])?;
    let smoothed = errors(&|i| {
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..n {
            let r = (p.x()[i] - p.x()[j]).norm();
            if r < support {
                let w = kernel.w(r, h);
                num += w * averaged[originals[j] as usize];
                den += w;
            }
        }
        num / den
    })?;
    let mass: f64 = p.m().iter().sum();
    let (mut near_wall, mut total, mut fastest) = (0.0, 0.0, (0usize, 0.0_f64));
    for (i, (x, v)) in p.x().iter().zip(p.v()).enumerate() {
        let e = 0.5 * p.m()[i] * v.norm_squared();
        total += e;
        if wall_distance(x) < support {
            near_wall += e;
        }
        if v.norm() > fastest.1 {
            fastest = (i, v.norm());
        }
    }
    Ok(HydrostaticReport {
        name,
        particles: n,
        steps,
        linf: end.linf,
        l2: end.l2,
        wall_linf: end.wall_linf,
        mean_linf: mean.linf,
        mean_l2: mean.l2,
        mean_wall_linf: mean.wall_linf,
        mean_fit: mean.fit,
        smoothed_linf: smoothed.linf,
        smoothed_l2: smoothed.l2,
        kinetic_floor: sim.stats().kinetic_energy / (mass * g * depth),
        kinetic_wall_share: if total > 0.0 { near_wall / total } else { 0.0 },
        fastest: (
            p.x()[fastest.0].iter().map(|c| c / dx).collect(),
            fastest.1 / (g * depth).sqrt(),
        ),
        min_wall_distance,
        averaging_window,
        solves: solves.map(|s| SolveSummary {
            mean_iterations: s.mean_iterations / steps.max(1) as f64,
            ..s
        }),
    })
}

/// The time average of each particle's pressure between the first and the last peak of a
/// global signal (the fluid's mean pressure) after a start time: over whole periods of the
/// dominant oscillation as it runs, so a single mode averages out exactly but for the step
/// size.
///
/// The peaks count only if they are the ringing's: every interval between them within
/// [`PERIOD_TOLERANCE`] of the nominal period. Where the mode is damped out (a coarse 3D
/// tank: the local maxima of a slow drift came 18 % off the period), there is nothing to
/// lock to.
struct PeakLockedMean {
    /// `integral p_i dt` from `start`, by original particle.
    cumulative: Vec<f64>,
    start: f64,
    /// The nominal period; peaks closer than half of it to the previous one are jitter.
    period: f64,
    /// The last two samples of the signal, `(time, value)`.
    previous: [Option<(f64, f64)>; 2],
    /// The times of the peaks seen.
    peaks: Vec<f64>,
    first: Option<Vec<f64>>,
    last: Option<Vec<f64>>,
}

/// How far an interval between two peaks may be from the nominal period `4 H / c0`: the
/// mode's own period differs from it by the discrete dispersion, 0.6 % at H/dx = 45 with
/// `h = 1.2 dx` and 7 % at H/dx = 22 with `h = 2 dx` (measured).
const PERIOD_TOLERANCE: f64 = 0.1;

impl PeakLockedMean {
    fn new(n: usize, start: f64, period: f64) -> Self {
        PeakLockedMean {
            cumulative: vec![0.0; n],
            start,
            period,
            previous: [None, None],
            peaks: Vec::new(),
            first: None,
            last: None,
        }
    }

    /// Takes the state at the end of a step of length `dt` ending at `time`.
    fn record(&mut self, time: f64, dt: f64, pressure: &[f64], originals: &[u32]) {
        if time <= self.start {
            return;
        }
        let signal = pressure.iter().sum::<f64>() / pressure.len() as f64;
        // The middle sample is a peak (a new one, not jitter half a period from the last):
        // snapshot the integral at its time, before this step's share is added.
        if let [Some((t1, s1)), Some((_, s0))] = self.previous
            && s1 > s0
            && s1 >= signal
            && self
                .peaks
                .last()
                .is_none_or(|t| t1 - t >= 0.5 * self.period)
        {
            let snapshot = Some(self.cumulative.clone());
            if self.first.is_none() {
                self.first = snapshot;
            } else {
                self.last = snapshot;
            }
            self.peaks.push(t1);
        }
        self.previous = [Some((time, signal)), self.previous[0]];
        for (i, &original) in originals.iter().enumerate() {
            self.cumulative[original as usize] += pressure[i] * dt;
        }
    }

    /// Each particle's mean pressure between the first and the last peak, with the
    /// window's start and end, once two peaks of the ringing were seen.
    fn mean(&self) -> Option<(Vec<f64>, f64, f64)> {
        let (c0, c1) = (self.first.as_ref()?, self.last.as_ref()?);
        let regular = self
            .peaks
            .windows(2)
            .all(|w| ((w[1] - w[0]) / self.period - 1.0).abs() <= PERIOD_TOLERANCE);
        if !regular {
            return None;
        }
        let (t0, t1) = (self.peaks[0], *self.peaks.last()?);
        let mean = c0
            .iter()
            .zip(c1)
            .map(|(a, b)| (b - a) / (t1 - t0))
            .collect();
        Some((mean, t0, t1))
    }
}

/// The bounds a boundary model is held to in [`check_boundary_hydrostatic`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticBounds {
    /// Interior L-infinity error of the time-averaged pressure, in units of `rho0 g H`.
    pub linf: f64,
    /// Interior root-mean-square error of the time-averaged pressure.
    pub l2: f64,
    /// Wall-band L-infinity error of the time-averaged pressure.
    pub wall_linf: f64,
    /// The end state's `E_k / (M g H)`.
    pub kinetic_floor: f64,
}

impl Default for HydrostaticBounds {
    /// The goals of the boundary issue: interior 0.5 %, wall 1 %, `E_k / (M g H)` 1e-6.
    fn default() -> Self {
        HydrostaticBounds {
            linf: 0.005,
            l2: 0.005,
            wall_linf: 0.01,
            kinetic_floor: 1e-6,
        }
    }
}

/// Runs the hydrostatic tank and checks `bounds` and that no fluid particle ever crosses a
/// wall (every particle stays at least `dx / 4` inside the tank); a broken bound is a
/// [`SuiteError::Property`] naming it, with the whole report.
pub fn check_boundary_hydrostatic<F, K, B, const D: usize>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce(&TankGeometry<D>) -> Result<B, sph_core::Error>,
    config: &HydrostaticTankConfig,
    bounds: &HydrostaticBounds,
) -> Result<HydrostaticReport, SuiteError>
where
    F: Formulation<f64, D>,
    K: Kernel<f64, D>,
    B: BoundaryModel<f64, D>,
{
    let report = run_hydrostatic_tank(formulation, kernel, boundary, config)?;
    let dx = 0.9 / config.rows as f64;
    let checks = [
        ("interior L-inf", report.mean_linf, bounds.linf),
        ("interior L2", report.mean_l2, bounds.l2),
        ("wall band L-inf", report.mean_wall_linf, bounds.wall_linf),
        ("E_k/(M g H)", report.kinetic_floor, bounds.kinetic_floor),
    ];
    let failure = |property: &'static str, detail: String| {
        SuiteError::Property(PropertyFailure {
            component: report.name.clone(),
            property,
            detail,
        })
    };
    for (what, value, bound) in checks {
        if value.is_nan() || value > bound {
            return Err(failure(
                what,
                format!("{value:.3e} above {bound:.3e}: {report}"),
            ));
        }
    }
    if report.min_wall_distance.is_nan() || report.min_wall_distance <= 0.25 * dx {
        return Err(failure(
            "no fluid particle within dx/4 of a wall",
            format!(
                "closest approach {:.3e}: {report}",
                report.min_wall_distance
            ),
        ));
    }
    Ok(report)
}

/// Start-up plane Poiseuille flow after Morris, Fox & Zhu (1997, sec. 5.1): fluid between
/// plates at `y = 0` and `y = L = 1e-3` m, periodic in `x`, at rest until the body force
/// `F = 2e-4` m/s^2 along `x` starts it; `nu = 1e-6` m^2/s, `rho0 = 1000`, so the steady
/// profile `u = F y (L - y) / (2 nu)` peaks at `u_max = F L^2 / (8 nu) = 2.5e-5` m/s. The
/// sound speed is `c0 = 10 u_max` (Cole EOS), `h = 1.2 dx`; the time step is the viscous
/// limit `0.125 h^2 / nu`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoiseuilleConfig {
    /// Particles across the channel, `L / dx` (Morris et al. used 40).
    pub across: usize,
    /// Particles along the periodic length.
    pub along: usize,
    /// `h / dx`.
    pub h_over_dx: f64,
}

impl Default for PoiseuilleConfig {
    /// 40 particles across, `h = dx` (the quintic spline's support `3 dx`; PySPH's
    /// Poiseuille example for the walls of Adami et al. uses the same). The wall models'
    /// errors grow with `h / dx`: the first fluid row of fixed ghosts, whose no-slip
    /// velocity `-v~_w` is a Shepard average of the fluid beyond it, runs 0.126 %, 0.207 %
    /// and 0.364 % of `u_max` fast at `h / dx = 1.0, 1.2, 1.5` (measured with
    /// the `poiseuille_profiles` example; a steady linear solve of the same lattice
    /// operator, done outside the repository, gave the same figures to 0.001 %).
    fn default() -> Self {
        PoiseuilleConfig {
            across: 40,
            along: 12,
            h_over_dx: 1.0,
        }
    }
}

/// The channel a Poiseuille boundary model is built for: plates at `y = 0` and `y = width`,
/// periodic over `[0, length)` in `x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelGeometry {
    /// The periodic length.
    pub length: f64,
    /// The plate separation `L`.
    pub width: f64,
    /// The fluid lattice spacing; fluid particles sit at `(i + 1/2) dx`.
    pub dx: f64,
    /// The kernel's support radius.
    pub support: f64,
}

/// What a Poiseuille run measured: at each time of the reference table, the largest error
/// of the row-averaged velocity against the series solution, as a fraction of `u_max`.
#[derive(Clone, Debug, PartialEq)]
pub struct PoiseuilleReport {
    /// Formulation, boundary model and kernel.
    pub name: String,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// `(t, max |u - u_series| / u_max)` at the table's start-up times.
    pub start_up: Vec<(f64, f64)>,
    /// The same against the steady profile, at the last start-up time (`t = 1` s, where the
    /// series is within 5e-4 u_max of steady).
    pub steady: f64,
    /// `(y / L, (u - u_steady) / u_max)` per row at the last time: the signed profile
    /// error, from which a slip (uniform offset near the walls) and a wrong viscous
    /// response (an error shaped like the profile) can be told apart.
    pub steady_rows: Vec<(f64, f64)>,
}

impl PoiseuilleReport {
    /// The largest start-up error.
    pub fn worst_start_up(&self) -> f64 {
        self.start_up.iter().map(|&(_, e)| e).fold(0.0, f64::max)
    }

    /// The signed steady error at the row nearest the centreline, where an error in the
    /// viscous operator's response (which scales the whole profile) shows in full.
    pub fn centre(&self) -> f64 {
        self.steady_rows
            .iter()
            .min_by(|a, b| (a.0 - 0.5).abs().total_cmp(&(b.0 - 0.5).abs()))
            .map_or(f64::NAN, |&(_, e)| e)
    }
}

impl std::fmt::Display for PoiseuilleReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: max |u - u_series| / u_max",
            self.name, self.particles, self.steps
        )?;
        for (t, e) in &self.start_up {
            write!(f, " {:.3} % at t = {t} s,", 100.0 * e)?;
        }
        write!(f, " {:.3} % against steady", 100.0 * self.steady)
    }
}

/// Runs start-up Poiseuille flow with `formulation` (give it the viscosity
/// `mu = rho0 nu = 1e-3`), `kernel` and the boundary model made by `boundary`.
pub fn run_poiseuille<F, K, B>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce(&ChannelGeometry) -> Result<B, sph_core::Error>,
    config: &PoiseuilleConfig,
) -> Result<PoiseuilleReport, SuiteError>
where
    F: Formulation<f64, 2>,
    K: Kernel<f64, 2>,
    B: BoundaryModel<f64, 2>,
{
    let (width, nu, force, rho0) = (1e-3, 1e-6, 2e-4, 1000.0);
    let u_max = force * width * width / (8.0 * nu);
    let dx = width / config.across as f64;
    let h = config.h_over_dx * dx;
    let length = config.along as f64 * dx;
    let x = lattice_points([config.along, config.across], dx);
    let n = x.len();
    let particles = particles_at(x, dx, rho0, h)?;
    let geometry = ChannelGeometry {
        length,
        width,
        dx,
        support: kernel.support_radius(h),
    };
    let walls = boundary(&geometry)?;
    let eos = EquationOfState::cole(rho0, 10.0 * u_max)?;
    let domain = sph_core::Domain::new([
        sph_core::Axis::Periodic {
            lower: 0.0,
            upper: length,
        },
        sph_core::Axis::Unbounded,
    ])?;
    let name = format!("{} + {} + {}", formulation.name(), B::NAME, K::NAME);
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .finder(sph_neighbors::CellGrid::new(domain))
        .boundary(walls)
        .body_force(BodyForce::Constant(Vector::<f64, 2>::new(force, 0.0)))
        .build()?;
    let table = reference_table("poiseuille_morris1997_series.csv")?;
    let profile_error =
        |p: &Particles<f64, 2>, column: &str| -> Result<Vec<(f64, f64)>, SuiteError> {
            let mut sum = vec![(0.0, 0.0, 0usize); config.across];
            for (x, v) in p.x().iter().zip(p.v()) {
                let row = ((x[1] / dx).floor().max(0.0) as usize).min(config.across - 1);
                sum[row].0 += x[1];
                sum[row].1 += v[0];
                sum[row].2 += 1;
            }
            let mut rows = Vec::with_capacity(config.across);
            for (y, u, count) in sum {
                if count == 0 {
                    continue;
                }
                let (y, u) = (y / count as f64, u / count as f64);
                let exact = table.interpolate_quadratic("y_m", column, y.clamp(0.0, width))?;
                rows.push((y / width, (u - exact) / u_max));
            }
            Ok(rows)
        };
    let worst = |rows: &[(f64, f64)]| rows.iter().map(|&(_, e)| e.abs()).fold(0.0, f64::max);
    let mut start_up = Vec::new();
    let mut steady_rows = Vec::new();
    let mut steps = 0;
    let times: Vec<(f64, String)> = table
        .columns
        .iter()
        .filter_map(|c| {
            let t = c.strip_prefix("u_t")?.strip_suffix('s')?;
            Some((t.parse::<f64>().ok()?, c.clone()))
        })
        .collect();
    for (t, column) in &times {
        steps += sim.run_until(*t, |_| {})?;
        start_up.push((*t, worst(&profile_error(sim.particles(), column)?)));
        steady_rows = profile_error(sim.particles(), "u_t_inf")?;
    }
    Ok(PoiseuilleReport {
        name,
        particles: n,
        steps,
        start_up,
        steady: if steady_rows.is_empty() {
            f64::NAN
        } else {
            worst(&steady_rows)
        },
        steady_rows,
    })
}

/// The Morris viscous operator's response on a regular lattice, relative to the exact
/// Laplacian: `sum_j V_j 2 (r_ij . grad W_ij) / (r_ij^2 + eta^2) (u_i - u_j)` for
/// `u = y^2 / 2` (Laplacian 1) at a lattice site, with `eta^2 = regularisation h^2`
/// (Morris et al. 1997: 0.01). Below 1 mostly by the regularisation (for the quintic spline
/// at `h = 1.2 dx`: 0.8 % with the paper's value, 0.07 % with 1e-4), so a steady viscous
/// flow driven by a body force runs `1 / response - 1` faster than the exact solution
/// whatever the walls do.
pub fn morris_lattice_response<K: Kernel<f64, 2>>(
    kernel: K,
    h_over_dx: f64,
    regularisation: f64,
) -> f64 {
    let h = h_over_dx;
    let reach = kernel.support_radius(h).ceil() as i64 + 1;
    let eta2 = regularisation * h * h;
    let mut sum = 0.0;
    for a in -reach..=reach {
        for b in -reach..=reach {
            let r_ij = Vector::<f64, 2>::new(-(a as f64), -(b as f64));
            let r = r_ij.norm();
            if r == 0.0 {
                continue;
            }
            let grad = kernel.grad(&r_ij, r, h);
            let u_j = 0.5 * (b as f64).powi(2);
            sum += 2.0 * r_ij.dot(&grad) / (r * r + eta2) * (0.0 - u_j);
        }
    }
    sum
}

/// The kernel's gradient moment on a regular lattice of unit spacing in 2D, `M =
/// -sum_j V_j (x_i - x_j)_y (grad W_ij)_y`: the SPH gradient of a linear field is `M` times
/// the exact one there (1 in the continuum). It depends on `h / dx` alone, so the relative
/// error `1 - M` of a lattice does not shrink as `dx` does at a fixed `h / dx` (for the
/// quintic spline `M = 0.99938` at `h = 1.2 dx`, `0.999993` at `2 dx`).
pub fn lattice_gradient_moment<K: Kernel<f64, 2>>(kernel: K, h_over_dx: f64) -> f64 {
    let h = h_over_dx;
    let reach = kernel.support_radius(h).ceil() as i64 + 1;
    let mut sum = 0.0;
    for a in -reach..=reach {
        for b in -reach..=reach {
            let r_ij = Vector::<f64, 2>::new(-(a as f64), -(b as f64));
            let r = r_ij.norm();
            if r > 0.0 {
                sum -= r_ij[1] * kernel.grad(&r_ij, r, h)[1];
            }
        }
    }
    sum
}

/// A still-water tank with a sloped wall: the closed wall polyline (0, 1) -> (0, 0) ->
/// (1.2, 0) -> (2, 0.8 tan 30 deg) -> (2, 1) (a 30-degree slope in the right half), water to
/// `H = 0.6` on a lattice of `H / dx` rows, the particles within `dx / 2` of the slope left
/// out; gravity, EOS, `h` and ramp as in [`HydrostaticTankConfig`]. What it checks: the water
/// settles (kinetic-energy floor), no particle crosses or touches a wall, none sticks to the
/// slope above the water.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlopedTankConfig {
    /// Rows of fluid particles over the depth, `H / dx`.
    pub rows: usize,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// End time.
    pub end_time: f64,
}

impl Default for SlopedTankConfig {
    fn default() -> Self {
        SlopedTankConfig {
            rows: 20,
            h_over_dx: 1.2,
            end_time: 2.0,
        }
    }
}

/// The sloped tank's walls as the boundary models are built from them.
#[derive(Clone, Debug, PartialEq)]
pub struct SlopedTankGeometry {
    /// The wall polyline's vertices, fluid on the left walking from one to the next.
    pub vertices: Vec<Vector<f64, 2>>,
    /// The fluid lattice spacing.
    pub dx: f64,
    /// The kernel's support radius.
    pub support: f64,
}

/// What a sloped-tank run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SlopedTankReport {
    /// Formulation, boundary model and kernel.
    pub name: String,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// `E_k / (M g H)` at the end.
    pub kinetic_floor: f64,
    /// The smallest distance of a fluid particle from the wall polyline over every step, in
    /// units of `dx` (negative: behind a wall).
    pub min_wall_distance: f64,
    /// The smallest distance from the slope itself, in units of `dx`, at the end.
    pub min_slope_distance: f64,
    /// The highest particle at the end, above the settled mean surface, in units of `dx`
    /// (a particle stuck to the slope above the water shows here).
    pub max_height_above_surface: f64,
}

impl std::fmt::Display for SlopedTankReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: E_k/(M g H) = {:.2e}; closest approach to a wall {:.3} dx (to the slope at the end {:.3} dx); highest particle {:.2} dx above the mean surface",
            self.name,
            self.particles,
            self.steps,
            self.kinetic_floor,
            self.min_wall_distance,
            self.min_slope_distance,
            self.max_height_above_surface
        )
    }
}

/// The signed distance of `x` from the segment `a -> b` with the fluid on its left:
/// positive on the fluid side, `None` where the foot of the perpendicular is off the
/// segment.
fn segment_depth(x: &Vector<f64, 2>, a: &Vector<f64, 2>, b: &Vector<f64, 2>) -> Option<f64> {
    let t = b - a;
    let length = t.norm();
    let along = (x - a).dot(&t) / length;
    if !(0.0..=length).contains(&along) {
        return None;
    }
    let normal_in = Vector::<f64, 2>::new(-t[1], t[0]) / length;
    Some((x - a).dot(&normal_in))
}

/// The smallest signed distance of `x` from the walls of `vertices`.
fn polyline_depth(x: &Vector<f64, 2>, vertices: &[Vector<f64, 2>]) -> f64 {
    let faces = vertices
        .windows(2)
        .filter_map(|s| segment_depth(x, &s[0], &s[1]));
    let corners = vertices.iter().map(|v| (x - v).norm());
    faces.chain(corners).fold(f64::MAX, f64::min)
}

/// Runs the sloped tank with `formulation`, `kernel` and the boundary model `boundary`
/// builds from the walls.
pub fn run_sloped_tank<F, K, B>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce(&SlopedTankGeometry) -> Result<B, sph_core::Error>,
    config: &SlopedTankConfig,
) -> Result<SlopedTankReport, SuiteError>
where
    F: Formulation<f64, 2>,
    K: Kernel<f64, 2>,
    B: BoundaryModel<f64, 2>,
{
    let depth = 0.6;
    let (rho0, g) = (1000.0, 1.0);
    let dx = depth / config.rows as f64;
    let h = config.h_over_dx * dx;
    let rise = 0.8 * (30.0_f64).to_radians().tan();
    let vertices = vec![
        Vector::<f64, 2>::new(0.0, 1.0),
        Vector::<f64, 2>::new(0.0, 0.0),
        Vector::<f64, 2>::new(1.2, 0.0),
        Vector::<f64, 2>::new(2.0, rise),
        Vector::<f64, 2>::new(2.0, 1.0),
    ];
    let slope = [vertices[2], vertices[3]];
    let nx = (2.0 / dx).round() as usize;
    let x: Vec<_> = lattice_points([nx, config.rows], dx)
        .into_iter()
        .filter(|x| polyline_depth(x, &vertices) >= 0.5 * dx - 1e-9)
        .collect();
    let n = x.len();
    let particles = particles_at(x, dx, rho0, h)?;
    let geometry = SlopedTankGeometry {
        vertices: vertices.clone(),
        dx,
        support: kernel.support_radius(h),
    };
    let walls = boundary(&geometry)?;
    let eos = EquationOfState::cole(rho0, 10.0 * (g * depth).sqrt())?;
    let name = format!("{} + {} + {}", formulation.name(), B::NAME, K::NAME);
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .boundary(walls)
        .body_force(BodyForce::Ramped {
            g: Vector::<f64, 2>::new(0.0, -g),
            t_damp: 1.0,
        })
        .build()?;
    let mut min_wall_distance = f64::MAX;
    let mut steps = 0;
    while sim.time() < config.end_time {
        sim.step_towards(config.end_time)?;
        steps += 1;
        min_wall_distance = sim
            .particles()
            .x()
            .iter()
            .map(|x| polyline_depth(x, &vertices))
            .fold(min_wall_distance, f64::min);
    }
    let p = sim.particles();
    // The settled mean surface: the column's area over the tank's wet width, from the
    // particle count (each stands for dx^2 at rest density).
    let wet_area = n as f64 * dx * dx;
    let below_slope = 0.5 * 0.8 * rise;
    let surface = (wet_area + below_slope) / 2.0;
    let max_height = p.x().iter().map(|x| x[1]).fold(f64::MIN, f64::max);
    let min_slope_distance = p
        .x()
        .iter()
        .filter_map(|x| segment_depth(x, &slope[0], &slope[1]))
        .fold(f64::MAX, f64::min);
    let mass: f64 = p.m().iter().sum();
    Ok(SlopedTankReport {
        name,
        particles: n,
        steps,
        kinetic_floor: sim.stats().kinetic_energy / (mass * g * depth),
        min_wall_distance: min_wall_distance / dx,
        min_slope_distance: min_slope_distance / dx,
        max_height_above_surface: (max_height - surface) / dx,
    })
}

/// The collapsing column of Martin & Moyce (1952, `n^2 = 2`) as a wall check: a column
/// `a = 0.05715` wide and `2a` high at the back wall `x = 0` of a closed tank `4a` long and
/// `3a` high, released at `t = 0` from hydrostatic pressure (`rho` from the EOS at
/// `rho0 g (2a - y)`); `g = 9.81`, `rho0 = 1000`, `c0 = 10 sqrt(2 g 2a) = 15 m/s` (Cole EOS).
/// The surge reaches the far wall at `T = t sqrt(2 g / a) = 2.4`. Where the free surface
/// meets the back wall the column stretches and its corner particles go into tension: the
/// place a wall that pulls lets fluid through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollapsingColumnConfig {
    /// Particles across the column, `a / dx`.
    pub columns: usize,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// End time in units of `sqrt(a / (2 g))`.
    pub end_time: f64,
}

impl Default for CollapsingColumnConfig {
    fn default() -> Self {
        CollapsingColumnConfig {
            columns: 25,
            h_over_dx: 1.2,
            end_time: 3.0,
        }
    }
}

/// What a collapsing-column run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct CollapsingColumnReport {
    /// Formulation, boundary model and kernel.
    pub name: String,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// The smallest distance of a fluid particle from the tank's walls over every step, in
    /// units of `dx` (negative: behind a wall).
    pub min_wall_distance: f64,
    /// Fluid particles that were behind a wall at the end of some step.
    pub crossed: usize,
    /// The lowest pressure of a fluid particle within `dx` of a wall over every step, in
    /// units of `rho0 g a`.
    pub min_wall_pressure: f64,
    /// The surge front `Z = x_max / a` at the end.
    pub front: f64,
    /// Where and when the first particle got behind a wall.
    pub first_crossing: Option<WallCrossing>,
    /// How often the boundary model replaced a particle carried through a wall by its
    /// image ([`sph_core::BoundaryModel::confine`]; mirrored ghosts only).
    pub wall_images: u64,
}

/// A fluid particle found behind a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallCrossing {
    /// `T = t sqrt(2 g / a)`.
    pub time: f64,
    /// Its position in units of `a`.
    pub x: [f64; 2],
    /// Its pressure in units of `rho0 g a`.
    pub pressure: f64,
}

impl std::fmt::Display for CollapsingColumnReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: closest approach to a wall {:.3} dx, {} particles crossed, {} replaced by their image; lowest pressure next to a wall {:.3} rho0 g a; front Z = {:.3}",
            self.name,
            self.particles,
            self.steps,
            self.min_wall_distance,
            self.crossed,
            self.wall_images,
            self.min_wall_pressure,
            self.front
        )?;
        if let Some(c) = &self.first_crossing {
            write!(
                f,
                "; first behind a wall at T = {:.3}, (x, y) = ({:.3}, {:.3}) a, p = {:.3} rho0 g a",
                c.time, c.x[0], c.x[1], c.pressure
            )?;
        }
        Ok(())
    }
}

/// Runs the collapsing column with `formulation`, `kernel` and the boundary model
/// `boundary` builds from the tank (the same builders as [`run_hydrostatic_tank`]'s).
pub fn run_collapsing_column<F, K, B>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce(&TankGeometry<2>) -> Result<B, sph_core::Error>,
    config: &CollapsingColumnConfig,
) -> Result<CollapsingColumnReport, SuiteError>
where
    F: Formulation<f64, 2>,
    K: Kernel<f64, 2>,
    B: BoundaryModel<f64, 2>,
{
    let (a, rho0, g) = (0.05715, 1000.0, 9.81);
    let dx = a / config.columns as f64;
    let h = config.h_over_dx * dx;
    let x = lattice_points([config.columns, 2 * config.columns], dx);
    let n = x.len();
    let c0 = 10.0 * (2.0 * g * 2.0 * a).sqrt();
    let eos = EquationOfState::cole(rho0, c0)?;
    let p: Vec<f64> = x.iter().map(|x| rho0 * g * (2.0 * a - x[1])).collect();
    let rho: Vec<f64> = p.iter().map(|&p| eos.density(p)).collect();
    let p: Vec<f64> = rho.iter().map(|&r| eos.pressure(r)).collect();
    let particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![rho0 * dx * dx; n],
        rho,
        SmoothingLength::Uniform(h),
    )
    .and_then(|particles| particles.with_pressure(p))?;
    let upper = Vector::<f64, 2>::new(4.0 * a, 3.0 * a);
    let geometry = TankGeometry {
        lower: Vector::<f64, 2>::zeros(),
        upper,
        dx,
        support: kernel.support_radius(h),
    };
    let walls = boundary(&geometry)?;
    let name = format!("{} + {} + {}", formulation.name(), B::NAME, K::NAME);
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .boundary(walls)
        .body_force(BodyForce::Constant(Vector::<f64, 2>::new(0.0, -g)))
        .build()?;
    let wall_distance = |x: &Vector<f64, 2>| {
        (0..2)
            .map(|k| x[k].min(upper[k] - x[k]))
            .fold(f64::MAX, f64::min)
    };
    let end_time = config.end_time * (a / (2.0 * g)).sqrt();
    let mut crossed = vec![false; n];
    let mut first_crossing = None;
    let time_unit = (a / (2.0 * g)).sqrt();
    let (mut min_wall_distance, mut min_wall_pressure) = (f64::MAX, f64::MAX);
    let mut steps = 0;
    while sim.time() < end_time {
        sim.step_towards(end_time)?;
        steps += 1;
        let p = sim.particles();
        for ((x, &pressure), &original) in p.x().iter().zip(p.p()).zip(sim.original_indices()) {
            let d = wall_distance(x);
            min_wall_distance = min_wall_distance.min(d);
            crossed[original as usize] |= d < 0.0;
            if d < 0.0 && first_crossing.is_none() {
                first_crossing = Some(WallCrossing {
                    time: sim.time() / time_unit,
                    x: [x[0] / a, x[1] / a],
                    pressure: pressure / (rho0 * g * a),
                });
            }
            if d < dx {
                min_wall_pressure = min_wall_pressure.min(pressure);
            }
        }
    }
    let front = sim
        .particles()
        .x()
        .iter()
        .map(|x| x[0])
        .fold(f64::MIN, f64::max)
        / a;
    Ok(CollapsingColumnReport {
        name,
        particles: n,
        steps,
        min_wall_distance: min_wall_distance / dx,
        crossed: crossed.iter().filter(|&&c| c).count(),
        min_wall_pressure: min_wall_pressure / (rho0 * g * a),
        front,
        first_crossing,
        wall_images: sim.wall_images(),
    })
}
