//! Validation cases with published reference data, as library functions any formulation
//! can be run through.

use std::path::PathBuf;

use sph_core::{EquationOfState, Kernel, Particles, SmoothingLength, Vector};
use sph_schemes::{Formulation, Integrator, SimulationBuilder};

use crate::SuiteError;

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

pub use sph_io::ReferenceTable;

/// Reads reference table `name` from [`reference_dir`].
pub fn reference_table(name: &str) -> Result<ReferenceTable, SuiteError> {
    let path = reference_dir().join(name);
    ReferenceTable::read(&path).map_err(|source| SuiteError::Reference {
        name: name.to_string(),
        source,
    })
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
) -> Result<EllipticalDropReport, SuiteError> {
    let table = reference_table("elliptical_drop_monaghan1994.csv")?;
    let minor_reference = table.interpolate("t", "semi_axis_x_a", config.end_time)?;
    let major_reference = table.interpolate("t", "semi_axis_y_1_over_a", config.end_time)?;
    let eos = EquationOfState::cole(1.0, config.c0)?;
    let particles = elliptical_drop_particles(config.dx, config.h_over_dx, &eos)?;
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
        .build()?;
    let mut max_density_error = 0.0_f64;
    let steps = sim.run_until(config.end_time, |s| {
        max_density_error = max_density_error.max(s.max_density_error)
    })?;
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

/// The settled surface height `H' / H` of a column that starts at rest density with depth
/// `H`, from the `rho_tait7` column of `hydrostatic_profiles.csv`: see
/// [`ReferenceTable::settled_surface`].
pub fn settled_surface(table: &ReferenceTable) -> Result<f64, SuiteError> {
    Ok(table.settled_surface("y_over_H", "rho_tait7")?)
}

/// Two bodies at different temperatures brought into contact (Cleary & Monaghan 1999):
/// a periodic strip `[0, 1) x [0, rows dx)` at rest, body 1 (`x < 1/2`) and body 2 with
/// their own conductivity `k`, heat capacity `c` and initial temperature, `rho = 1`,
/// conducting heat through [`sph_schemes::HeatConduction`] on registered fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactConductionConfig {
    /// Particles along `x` (spacing `1 / along`).
    pub along: usize,
    /// Rows along `y` (the periodic width; at least twice the kernel's support).
    pub rows: usize,
    /// `h / dx`. At 1.3 the lattice sums' error (a diffusivity off by a fixed fraction at
    /// any resolution) stops the convergence at an rms error of about 1.3e-3 beyond 256
    /// particles across; at 2 it is below the resolution error up to 512.
    pub h_over_dx: f64,
    /// Conductivities of body 1 and body 2.
    pub conductivity: [f64; 2],
    /// Heat capacities.
    pub heat_capacity: [f64; 2],
    /// Initial temperatures.
    pub temperature: [f64; 2],
    /// End time: short enough that the diffusion length `2 sqrt(alpha t)` stays well
    /// below the quarter period, where the two interfaces of the strip would feel each
    /// other, so the semi-infinite solution holds.
    pub end_time: f64,
    /// The diffusion number `k dt / (rho c h^2)` of the stiffer body.
    pub diffusion_number: f64,
    /// `eta^2 / h^2` of [`sph_schemes::HeatConduction`].
    pub regularisation: f64,
}

impl Default for ContactConductionConfig {
    fn default() -> Self {
        ContactConductionConfig {
            along: 128,
            rows: 12,
            h_over_dx: 2.0,
            conductivity: [1.0, 0.5],
            heat_capacity: [1.0, 1.5],
            temperature: [1.0, 0.0],
            end_time: 1e-3,
            diffusion_number: 0.1,
            regularisation: 0.0,
        }
    }
}

/// What the contact-conduction run measured, errors relative to `|T_1 - T_2|`.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactConductionReport {
    /// Particle spacing.
    pub dx: f64,
    /// Steps taken.
    pub steps: u64,
    /// The largest `|T - T_exact|`.
    pub max_error: f64,
    /// The root mean square of `T - T_exact`.
    pub rms_error: f64,
    /// The analytic contact temperature `(e_1 T_1 + e_2 T_2) / (e_1 + e_2)`, `e = sqrt(k rho c)`.
    pub contact_temperature: f64,
    /// `|sum m c T / sum m c T (0) - 1|`: heat content, conserved to round-off.
    pub heat_drift: f64,
}

impl std::fmt::Display for ContactConductionReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dx = 1/{:.0}, {} steps: max error {:.3e}, rms error {:.3e} (of |T1 - T2|), contact temperature {:.4}, heat drift {:.1e}",
            1.0 / self.dx,
            self.steps,
            self.max_error,
            self.rms_error,
            self.contact_temperature,
            self.heat_drift
        )
    }
}

/// The temperature of two semi-infinite bodies in contact at `t > 0` (Carslaw & Jaeger
/// 1959, the composite infinite solid): body `b` at distance `d` from the interface holds
/// `T_c + (T_b - T_c) erf(d / (2 sqrt(alpha_b t)))`, `alpha = k / (rho c)`.
pub fn contact_temperature_exact(
    config: &ContactConductionConfig,
    body: usize,
    d: f64,
    t: f64,
) -> f64 {
    let e = |b: usize| (config.conductivity[b] * config.heat_capacity[b]).sqrt();
    let t_c = (e(0) * config.temperature[0] + e(1) * config.temperature[1]) / (e(0) + e(1));
    let alpha = config.conductivity[body] / config.heat_capacity[body];
    t_c + (config.temperature[body] - t_c) * libm::erf(d / (2.0 * (alpha * t).sqrt()))
}

/// Runs the two bodies in contact with WCSPH (which leaves the lattice at rest: zero
/// pressure, zero velocity) plus heat conduction, and compares the temperatures with
/// [`contact_temperature_exact`].
pub fn run_contact_conduction(
    config: &ContactConductionConfig,
) -> Result<ContactConductionReport, SuiteError> {
    use sph_core::{Axis, Domain, RegisteredFields};
    use sph_schemes::{HeatConduction, TimeStep, Viscosity, Wcsph, WithFieldEquation};

    let dx = 1.0 / config.along as f64;
    let width = config.rows as f64 * dx;
    let mut x = Vec::new();
    for j in 0..config.rows {
        for i in 0..config.along {
            x.push(Vector::<f64, 2>::new(
                (i as f64 + 0.5) * dx,
                (j as f64 + 0.5) * dx,
            ));
        }
    }
    let n = x.len();
    let body = |p: &Vector<f64, 2>| usize::from(p[0] >= 0.5);
    let per_body = |values: [f64; 2]| x.iter().map(|p| values[body(p)]).collect::<Vec<f64>>();
    let mut fields = RegisteredFields::new(n);
    fields.register_scalar("temperature", per_body(config.temperature))?;
    fields.register_scalar("conductivity", per_body(config.conductivity))?;
    fields.register_scalar("heat_capacity", per_body(config.heat_capacity))?;
    let h = config.h_over_dx * dx;
    let particles = Particles::new(
        x,
        vec![Vector::<f64, 2>::zeros(); n],
        vec![dx * dx; n],
        vec![1.0; n],
        SmoothingLength::Uniform(h),
    )?;
    let domain = Domain::new([
        Axis::Periodic {
            lower: 0.0,
            upper: 1.0,
        },
        Axis::Periodic {
            lower: 0.0,
            upper: width,
        },
    ])?;
    let stiffest = (0..2)
        .map(|b| config.conductivity[b] / config.heat_capacity[b])
        .fold(0.0, f64::max);
    let steps = (config.end_time * stiffest / (config.diffusion_number * h * h)).ceil();
    let dt = config.end_time / steps;
    let heat = HeatConduction {
        regularisation: config.regularisation,
        ..HeatConduction::new()
    };
    let formulation = WithFieldEquation::new(Wcsph::new(Viscosity::None), heat);
    let eos = EquationOfState::cole(1.0, 10.0)?;
    let mut sim = SimulationBuilder::new(particles, formulation, eos)
        .finder(sph_neighbors::CellGrid::new(domain))
        .fields(fields)
        .time_step(TimeStep::Fixed(dt))
        .build()?;
    let heat = |sim: &sph_schemes::Simulation<f64, 2, _, _, _, _>| -> f64 {
        let f = sim.fields();
        let (t, c) = (f.scalar("temperature"), f.scalar("heat_capacity"));
        let (t, c) = (t.expect("registered"), c.expect("registered"));
        let m = sim.particles().m();
        (0..t.len()).map(|i| m[i] * c[i] * t[i]).sum()
    };
    let heat0 = heat(&sim);
    for _ in 0..steps as u64 {
        sim.step()?;
    }
    let time = sim.time();
    let temperature = sim.fields().scalar("temperature")?;
    let (mut max_error, mut squares) = (0.0_f64, 0.0);
    let scale = (config.temperature[0] - config.temperature[1]).abs();
    for (p, t) in sim.particles().x().iter().zip(temperature) {
        // The interfaces are at x = 1/2 and at x = 0 (= 1).
        let d = (p[0] - 0.5).abs().min(p[0]).min(1.0 - p[0]);
        let e = (t - contact_temperature_exact(config, body(p), d, time)) / scale;
        max_error = max_error.max(e.abs());
        squares += e * e;
    }
    let e = |b: usize| (config.conductivity[b] * config.heat_capacity[b]).sqrt();
    Ok(ContactConductionReport {
        dx,
        steps: sim.steps(),
        max_error,
        rms_error: (squares / n as f64).sqrt(),
        contact_temperature: (e(0) * config.temperature[0] + e(1) * config.temperature[1])
            / (e(0) + e(1)),
        heat_drift: (heat(&sim) / heat0 - 1.0).abs(),
    })
}
