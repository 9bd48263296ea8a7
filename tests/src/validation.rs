//! Validation cases with published reference data, as library functions any formulation
//! can be run through.

use std::path::PathBuf;

use sph_core::{EquationOfState, Kernel, Particles, SmoothingLength, Vector};
use sph_schemes::{Formulation, Integrator, SimulationBuilder};

/// Where the published reference tables live: `$SPH_REFERENCE_DIR` if set; else the first
/// `shared/reference` folder found beside the workspace or beside any folder above it (the
/// workspace's sibling `../shared/reference` in the usual layout); else
/// `/work/shared/reference`, the project machine's copy.
pub fn reference_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("SPH_REFERENCE_DIR") {
        return PathBuf::from(dir);
    }
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest
        .ancestors()
        .map(|a| a.join("shared/reference"))
        .find(|candidate| candidate.is_dir())
        .unwrap_or_else(|| PathBuf::from("/work/shared/reference"))
}

/// A reference table: the `#` header lines, the column names and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceTable {
    /// The `#` lines (source and conventions).
    pub header: Vec<String>,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of numbers.
    pub rows: Vec<Vec<f64>>,
}

impl ReferenceTable {
    /// Reads `name` from [`reference_dir`].
    pub fn read(name: &str) -> Result<Self, String> {
        let path = reference_dir().join(name);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "cannot read reference table {} ({e}); set SPH_REFERENCE_DIR to the folder holding it",
                path.display()
            )
        })?;
        let mut header = Vec::new();
        let mut columns = Vec::new();
        let mut rows = Vec::new();
        for (line_no, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if let Some(h) = line.strip_prefix('#') {
                header.push(h.trim().to_string());
            } else if columns.is_empty() {
                columns = line.split(',').map(|c| c.trim().to_string()).collect();
            } else {
                let row = line
                    .split(',')
                    .map(|c| c.trim().parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| format!("{}:{}: {e}", path.display(), line_no + 1))?;
                rows.push(row);
            }
        }
        Ok(ReferenceTable {
            header,
            columns,
            rows,
        })
    }

    /// The index of a column.
    pub fn column(&self, name: &str) -> Result<usize, String> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| format!("no column {name} in {:?}", self.columns))
    }

    /// Linear interpolation of column `y` against column `x` at `at`.
    pub fn interpolate(&self, x: &str, y: &str, at: f64) -> Result<f64, String> {
        let (cx, cy) = (self.column(x)?, self.column(y)?);
        for w in self.rows.windows(2) {
            let (x0, x1) = (w[0][cx], w[1][cx]);
            if (x0..=x1).contains(&at) {
                let s = if x1 > x0 { (at - x0) / (x1 - x0) } else { 0.0 };
                return Ok(w[0][cy] + s * (w[1][cy] - w[0][cy]));
            }
        }
        Err(format!("{at} outside the table's {x} range"))
    }
}

/// The evolving elliptical drop of Monaghan (1994): a unit-radius circular patch of
/// inviscid fluid, `rho = 1`, initial velocity `(-100 x, 100 y)`, free surface, no gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EllipticalDropConfig {
    /// Particle spacing (square lattice, particles with `|x| <= 1`).
    pub dx: f64,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// Reference sound speed (Monaghan used 1400: `10 v_max` with `v_max` about 140).
    pub c0: f64,
    /// End time (the reference table runs to 0.0076).
    pub end_time: f64,
    /// The integrator.
    pub integrator: Integrator,
}

impl Default for EllipticalDropConfig {
    fn default() -> Self {
        EllipticalDropConfig {
            dx: 0.025,
            h_over_dx: 1.3,
            c0: 1400.0,
            end_time: 0.0076,
            integrator: Integrator::KickDriftKick,
        }
    }
}

/// What the elliptical-drop run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct EllipticalDropReport {
    /// The formulation's name.
    pub formulation: String,
    /// The number of particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// The major semi-axis `max |y|` at the end.
    pub major: f64,
    /// The minor semi-axis `max |x|` at the end.
    pub minor: f64,
    /// The reference major semi-axis `1/a` from the ODE.
    pub major_reference: f64,
    /// The reference minor semi-axis `a`.
    pub minor_reference: f64,
    /// `|major / major_reference - 1|`.
    pub major_error: f64,
    /// `|minor / minor_reference - 1|`.
    pub minor_error: f64,
    /// The semi-axes from second moments, `a = sqrt(<x^2>(t) / <x^2>(0))` and
    /// `1/a = sqrt(<y^2>(t) / <y^2>(0))`: exact for an affine motion of all particles,
    /// so insensitive to one stray surface particle. Their errors against the reference.
    pub moment_errors: (f64, f64),
    /// The largest `|rho / rho0 - 1|` seen over the run.
    pub max_density_error: f64,
}

impl std::fmt::Display for EllipticalDropReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: major {:.5} (ref {:.5}, error {:.3} %), minor {:.5} (ref {:.5}, error {:.3} %), max density error {:.3} %",
            self.formulation,
            self.particles,
            self.steps,
            self.major,
            self.major_reference,
            100.0 * self.major_error,
            self.minor,
            self.minor_reference,
            100.0 * self.minor_error,
            100.0 * self.max_density_error
        )?;
        write!(
            f,
            "; from second moments: major error {:.3} %, minor error {:.3} %",
            100.0 * self.moment_errors.0,
            100.0 * self.moment_errors.1
        )
    }
}

/// The drop's particles: a square lattice of spacing `1 / round(1 / dx)` clipped to the unit disc, at
/// rest density 1 with the exact initial pressure `p = A0^2 / 2 (1 - r^2)` (`A0 = 100`)
/// turned into density through `eos`, and masses `rho dx^2`.
pub fn elliptical_drop_particles(
    dx: f64,
    h_over_dx: f64,
    eos: &EquationOfState<f64>,
) -> Result<Particles<f64, 2>, sph_core::Error> {
    // The spacing is rounded to 1/n so that particles sit on the axes' ends (0, +-1) and
    // (+-1, 0): the tips whose positions are measured as the semi-axes.
    let n = (1.0 / dx).round().max(1.0) as i64;
    let dx = 1.0 / n as f64;
    let mut x = Vec::new();
    for iy in -n..=n {
        for ix in -n..=n {
            let p = Vector::<f64, 2>::new(ix as f64 * dx, iy as f64 * dx);
            if p.norm_squared() <= 1.0 + 1e-12 {
                x.push(p);
            }
        }
    }
    let v: Vec<_> = x
        .iter()
        .map(|p| Vector::<f64, 2>::new(-100.0 * p[0], 100.0 * p[1]))
        .collect();
    let p0: Vec<f64> = x
        .iter()
        .map(|p| 5000.0 * (1.0 - p.norm_squared()))
        .collect();
    let rho: Vec<f64> = p0.iter().map(|&p| eos.density(p)).collect();
    let m: Vec<f64> = rho.iter().map(|r| r * dx * dx).collect();
    Particles::new(x, v, m, rho, SmoothingLength::Uniform(h_over_dx * dx))?.with_pressure(p0)
}

/// Runs the elliptical drop with `formulation` and `kernel` (Cole EOS, `rho0 = 1`) and
/// compares the semi-axes with the ODE solution in `elliptical_drop_monaghan1994.csv`.
pub fn run_elliptical_drop<F: Formulation<f64, 2>, K: Kernel<f64, 2>>(
    formulation: F,
    kernel: K,
    config: &EllipticalDropConfig,
) -> Result<EllipticalDropReport, String> {
    let table = ReferenceTable::read("elliptical_drop_monaghan1994.csv")?;
    let minor_reference = table.interpolate("t", "semi_axis_x_a", config.end_time)?;
    let major_reference = table.interpolate("t", "semi_axis_y_1_over_a", config.end_time)?;
    let eos = EquationOfState::cole(1.0, config.c0).map_err(|e| e.to_string())?;
    let particles =
        elliptical_drop_particles(config.dx, config.h_over_dx, &eos).map_err(|e| e.to_string())?;
    let n = particles.len();
    let name = formulation.name().to_string();
    let second_moments = |x: &[Vector<f64, 2>]| {
        let k = x.len() as f64;
        (
            x.iter().map(|p| p[0] * p[0]).sum::<f64>() / k,
            x.iter().map(|p| p[1] * p[1]).sum::<f64>() / k,
        )
    };
    let moments0 = second_moments(particles.x());
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .integrator(config.integrator)
        .build()
        .map_err(|e| e.to_string())?;
    let mut max_density_error = 0.0_f64;
    let steps = sim
        .run_until(config.end_time, |s| {
            max_density_error = max_density_error.max(s.max_density_error)
        })
        .map_err(|e| e.to_string())?;
    let x = sim.particles().x();
    let minor = x.iter().map(|p| p[0].abs()).fold(0.0, f64::max);
    let major = x.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
    let moments = second_moments(x);
    let moment_minor = (moments.0 / moments0.0).sqrt();
    let moment_major = (moments.1 / moments0.1).sqrt();
    Ok(EllipticalDropReport {
        formulation: name,
        particles: n,
        steps,
        major,
        minor,
        major_reference,
        minor_reference,
        major_error: (major / major_reference - 1.0).abs(),
        minor_error: (minor / minor_reference - 1.0).abs(),
        moment_errors: (
            (moment_major / major_reference - 1.0).abs(),
            (moment_minor / minor_reference - 1.0).abs(),
        ),
        max_density_error,
    })
}

/// The hydrostatic tank of Adami, Hu & Adams (2012, sec. 6): a tank 2 wide (walls at x = 0,
/// 2, y = 0 and a lid at y = 1), water depth `H = 0.9` on a lattice of `H / dx` rows, `g = 1`
/// ramped in over `t_damp = 1`, `rho0 = 1000`, `c0 = 10 sqrt(g H)` (Cole EOS), `h = 1.2 dx`,
/// run to `t = 2`, starting at rest density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticTankConfig {
    /// Rows of fluid particles over the depth, `H / dx`.
    pub rows: usize,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// End time.
    pub end_time: f64,
}

impl Default for HydrostaticTankConfig {
    fn default() -> Self {
        HydrostaticTankConfig {
            rows: 45,
            h_over_dx: 1.2,
            end_time: 2.0,
        }
    }
}

/// The settled surface height `H' / H` of a column that starts at rest density with depth
/// `H`: its mass `rho0 H` per width equals `int_0^H' rho(d) dd` with `rho(d)` the Tait density
/// at depth `d` (`rho_tait7` of `hydrostatic_profiles.csv`, a function of depth: the table's
/// `y/H` is `1 - d/H`), integrated by the trapezoidal rule on the table's rows.
pub fn settled_surface(table: &ReferenceTable) -> Result<f64, String> {
    let (cy, cr) = (table.column("y_over_H")?, table.column("rho_tait7")?);
    // (depth / H, rho / rho0), depth ascending.
    let mut rows: Vec<(f64, f64)> = table.rows.iter().map(|r| (1.0 - r[cy], r[cr])).collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mass = |depth: f64| -> f64 {
        let mut m = 0.0;
        for w in rows.windows(2) {
            let (d0, r0) = w[0];
            let (d1, r1) = w[1];
            if d0 >= depth {
                break;
            }
            let top = d1.min(depth);
            let r_top = r0 + (r1 - r0) * (top - d0) / (d1 - d0);
            m += 0.5 * (r0 + r_top) * (top - d0);
        }
        m
    };
    // mass(H') = 1 (in rho0 H); bisection on [0.9, 1].
    let (mut lo, mut hi) = (0.9, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mass(mid) < 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// What a hydrostatic-tank run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HydrostaticReport {
    /// Formulation and boundary model.
    pub name: String,
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// `max |p - p_exact| / (rho0 g H)` over the particles within `dx` of `x = 1`, against
    /// the EOS-consistent Tait profile of `hydrostatic_profiles.csv` read at the depth below
    /// the settled surface ([`settled_surface`]: the column keeps its mass `rho0 H` per width).
    pub linf: f64,
    /// The root mean square of the same. Both leave out the bands within one kernel
    /// support of the free surface and of the bottom wall.
    pub l2: f64,
    /// `max |p - p_exact| / (rho0 g H)` in the band within one kernel support of the bottom.
    pub wall_linf: f64,
    /// `E_k / (M g H)` at the end.
    pub kinetic_floor: f64,
    /// The smallest distance of a fluid particle from a wall over the run's end state (a
    /// negative value is a penetration).
    pub min_wall_distance: f64,
}

impl std::fmt::Display for HydrostaticReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} particles, {} steps: pressure at x = 1 against the Tait profile: interior L-inf {:.3} %, L2 {:.3} %, wall band L-inf {:.3} % of rho0 g H; E_k/(M g H) = {:.2e}; closest fluid particle {:.4} from a wall",
            self.name,
            self.particles,
            self.steps,
            100.0 * self.linf,
            100.0 * self.l2,
            100.0 * self.wall_linf,
            self.kinetic_floor,
            self.min_wall_distance
        )
    }
}

/// Runs the hydrostatic tank with `formulation`, `kernel` and the boundary model made by
/// `boundary(walls, dx)` from the tank's corners and the particle spacing.
pub fn run_hydrostatic_tank<F, K, B>(
    formulation: F,
    kernel: K,
    boundary: impl FnOnce([Vector<f64, 2>; 2], f64, f64) -> Result<B, sph_core::Error>,
    config: &HydrostaticTankConfig,
) -> Result<HydrostaticReport, String>
where
    F: Formulation<f64, 2>,
    K: Kernel<f64, 2>,
    B: sph_core::BoundaryModel<f64, 2>,
{
    let depth = 0.9;
    let (rho0, g) = (1000.0, 1.0);
    let dx = depth / config.rows as f64;
    let h = config.h_over_dx * dx;
    let nx = (2.0 / dx).round() as usize;
    let x: Vec<_> = (0..config.rows)
        .flat_map(|j| {
            (0..nx)
                .map(move |i| Vector::<f64, 2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx))
        })
        .collect();
    let n = x.len();
    let particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![rho0 * dx * dx; n],
        vec![rho0; n],
        SmoothingLength::Uniform(h),
    )
    .map_err(|e| e.to_string())?;
    let lid = (1.0 / dx).round() * dx;
    let walls = boundary(
        [Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(2.0, lid)],
        dx,
        kernel.support_radius(h),
    )
    .map_err(|e| e.to_string())?;
    let eos = EquationOfState::cole(rho0, 10.0 * (g * depth).sqrt()).map_err(|e| e.to_string())?;
    let name = format!("{} + {}", formulation.name(), B::NAME);
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .kernel(kernel)
        .boundary(walls)
        .body_force(sph_schemes::BodyForce::Ramped {
            g: Vector::<f64, 2>::new(0.0, -g),
            t_damp: 1.0,
        })
        .build()
        .map_err(|e| e.to_string())?;
    let steps = sim
        .run_until(config.end_time, |_| {})
        .map_err(|e| e.to_string())?;
    let table = ReferenceTable::read("hydrostatic_profiles.csv")?;
    let surface = settled_surface(&table)? * depth;
    let p = sim.particles();
    let support = kernel.support_radius(h);
    let (mut linf, mut sum2, mut count, mut wall_linf) = (0.0_f64, 0.0, 0usize, 0.0_f64);
    for i in 0..n {
        let xi = p.x()[i];
        if (xi[0] - 1.0).abs() >= dx {
            continue;
        }
        // Bands: within one kernel support of the free surface the pressure tends to zero
        // over a truncated kernel (left out); within one support of the bottom wall is the
        // wall band; the rest is the interior.
        let near_surface = surface - xi[1] < support;
        let near_wall = xi[1] < support;
        // The table is a function of depth below the surface: read it at the settled
        // column's depth, 1 - (H' - y) / H.
        let at = (1.0 - (surface - xi[1]) / depth).clamp(0.0, 1.0);
        let exact = table.interpolate("y_over_H", "p_tait7", at)?;
        let e = (p.p()[i] / (rho0 * g * depth) - exact).abs();
        if near_wall {
            wall_linf = wall_linf.max(e);
        } else if !near_surface {
            linf = linf.max(e);
            sum2 += e * e;
            count += 1;
        }
    }
    let mass: f64 = p.m().iter().sum();
    let min_wall_distance = p
        .x()
        .iter()
        .map(|x| x[0].min(2.0 - x[0]).min(x[1]).min(lid - x[1]))
        .fold(f64::MAX, f64::min);
    Ok(HydrostaticReport {
        name,
        particles: n,
        steps,
        linf,
        l2: (sum2 / count.max(1) as f64).sqrt(),
        wall_linf,
        kinetic_floor: sim.stats().kinetic_energy / (mass * g * depth),
        min_wall_distance,
    })
}
