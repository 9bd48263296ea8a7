//! The operator and formulation property suites: conservation and consistency on random
//! particle clouds, in f32 or f64, and the balance of a still column against walls under
//! gravity.

use std::cell::RefCell;

use proptest::prelude::*;
use sph_boundaries::{BoundaryIntegral, DummyParticles, WallBox};
use sph_core::operators::{FluidFields, Interactions};
use sph_core::{
    BoundaryModel, EquationOfState, Kernel, NeighborList, Particles, Real, SmoothingLength,
    SurfaceClosure, Vector,
};
use sph_neighbors::{CellGrid, NeighborSearch};
use sph_schemes::{BodyForce, Formulation, Integrator, SimulationBuilder, StepKind};

use crate::{PropertyFailure, SplitMix64, run_property};

/// A random cloud: a lattice of `n_side^D` points of spacing `dx`, each moved by up to
/// `jitter dx` per axis, with densities `rho0 (1 + density_noise u)`, velocities of
/// magnitude up to `speed`, pressures from `eos`, masses `rho dx^D`, `h = h_over_dx dx`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudSpec {
    /// Points per side.
    pub n_side: usize,
    /// Lattice spacing.
    pub dx: f64,
    /// Largest displacement per axis in units of `dx`.
    pub jitter: f64,
    /// `h / dx`.
    pub h_over_dx: f64,
    /// Largest velocity component.
    pub speed: f64,
    /// Relative density perturbation.
    pub density_noise: f64,
}

impl CloudSpec {
    /// Generates the cloud for `seed`.
    pub fn generate<const D: usize>(
        &self,
        seed: u64,
        eos: &EquationOfState<f64>,
    ) -> Particles<f64, D> {
        let mut rng = SplitMix64(seed);
        let n = self.n_side.pow(D as u32);
        let mut x = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        let mut rho = Vec::with_capacity(n);
        for k in 0..n {
            let mut rest = k;
            let p = Vector::<f64, D>::from_fn(|_, _| {
                let c = rest % self.n_side;
                rest /= self.n_side;
                (c as f64 + self.jitter * (2.0 * rng.unit() - 1.0)) * self.dx
            });
            x.push(p);
            v.push(Vector::<f64, D>::from_fn(|_, _| {
                self.speed * (2.0 * rng.unit() - 1.0)
            }));
            rho.push(eos.rho0() * (1.0 + self.density_noise * (2.0 * rng.unit() - 1.0)));
        }
        let vol = self.dx.powi(D as i32);
        let m = rho.iter().map(|r| r * vol).collect();
        let p = rho.iter().map(|&r| eos.pressure(r)).collect();
        Particles::new(
            x,
            v,
            m,
            rho,
            SmoothingLength::Uniform(self.h_over_dx * self.dx),
        )
        .and_then(|s| s.with_pressure(p))
        .expect("a generated cloud is valid")
    }
}

/// The operator inputs of a cloud, owned (for operator-level properties).
pub struct OperatorFixture<const D: usize> {
    /// The particles.
    pub particles: Particles<f64, D>,
    /// The fluid neighbour list at the kernel support.
    pub list: NeighborList,
    /// Volumes `m / rho`.
    pub volume: Vec<f64>,
    /// Sound speeds.
    pub c: Vec<f64>,
    /// The equation of state.
    pub eos: EquationOfState<f64>,
    /// The (unbounded) domain.
    pub domain: sph_core::Domain<f64, D>,
}

impl<const D: usize> OperatorFixture<D> {
    /// Builds the neighbour list of `particles` for `kernel`.
    pub fn new<K: Kernel<f64, D>>(
        particles: Particles<f64, D>,
        kernel: K,
        eos: EquationOfState<f64>,
    ) -> Self {
        let domain = sph_core::Domain::unbounded();
        let mut grid = CellGrid::new(domain);
        grid.build(particles.x(), kernel.support_radius(particles.h_max()))
            .expect("finite cloud");
        let mut list = NeighborList::new();
        grid.fill(particles.x(), &mut list).expect("built");
        let volume = particles.volumes().collect();
        let c = particles
            .rho()
            .iter()
            .map(|&r| eos.sound_speed(r))
            .collect();
        OperatorFixture {
            particles,
            list,
            volume,
            c,
            eos,
            domain,
        }
    }

    /// The operators' view ([`Interactions::fluid_only`]).
    pub fn interactions<K: Kernel<f64, D>>(&self, kernel: K) -> Interactions<'_, f64, D, K> {
        let fluid = FluidFields::new(&self.particles, &self.volume, &self.c)
            .expect("the fixture keeps one volume and sound speed per particle");
        Interactions::fluid_only(kernel, &self.domain, &self.eos, fluid, &self.list)
            .expect("the fixture's list has a row per particle")
    }
}

/// Tolerances and case counts of [`check_operators`] and [`check_scheme_conservation`].
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeCheckConfig {
    /// Proptest cases per property.
    pub cases: u32,
    /// Points per side of the random clouds (`n_side^D` particles) and of the walled
    /// column.
    pub n_side: usize,
    /// Bound on the relative change of linear (and angular) momentum over a step.
    pub momentum_tolerance: f64,
    /// Bound on the change of the rates under a uniform velocity shift, relative to the
    /// largest rate.
    pub galilean_tolerance: f64,
    /// Bound on the relative defect of the skew-adjoint identity.
    pub adjoint_tolerance: f64,
    /// Bound on the renormalised gradient's error for linear fields, relative to `|c|`.
    pub linear_tolerance: f64,
    /// Bound on `max_i |a_i| / g` in a sealed box of still water under gravity, started
    /// hydrostatic, beside the boundary integral and beside dummy particles.
    pub balance_tolerance: f64,
    /// Steps of the still column before its mean acceleration `|v_i| / t` is measured.
    pub balance_steps: usize,
    /// Whether the formulation's pair forces are central (then angular momentum is
    /// checked too; the Morris viscous term is not central).
    pub central_forces: bool,
}

impl Default for SchemeCheckConfig {
    /// The f64 bounds of [`SchemeCheckConfig::for_precision`].
    fn default() -> Self {
        Self::for_precision::<f64>()
    }
}

impl SchemeCheckConfig {
    /// 24 cases, 10 points per side in 2D (use 6 in 3D), central forces, and bounds for
    /// precision `R`: momentum 1e-12 (f64) or 1e-6 (f32), Galilean 1e-9 or 1e-5, adjoint
    /// 1e-12 and linear 1e-9 ([`check_operators`] runs in f64), balance `0.3 g` after 5
    /// steps.
    ///
    /// The momentum and Galilean bounds are round-off bounds with a wide margin; the
    /// suite's tests print the measured values. The balance bound is a discretisation
    /// bound: the lattice moment, the walls' closure and a projection scheme's first solves
    /// (which start from zero pressure) leave a fraction of `g`, while a formulation that
    /// does not divide its sums by the boundary integral's `gamma_i` leaves
    /// `(1 - gamma_i) g`, half of `g` at a wall.
    pub fn for_precision<R: Real>() -> Self {
        let eps = R::EPSILON.to_f64();
        let single = eps > 1e-10;
        SchemeCheckConfig {
            cases: 24,
            n_side: 10,
            momentum_tolerance: if single { 1e-6 } else { 1e-12 },
            galilean_tolerance: if single { 1e-5 } else { 1e-9 },
            adjoint_tolerance: 1e-12,
            linear_tolerance: 1e-9,
            balance_tolerance: 0.3,
            balance_steps: 5,
            central_forces: true,
        }
    }
}

fn cloud_strategy() -> impl Strategy<Value = (u64, f64, f64)> {
    (any::<u64>(), 0.0..0.4_f64, 1.1..1.6_f64)
}

fn spec(config: &SchemeCheckConfig, jitter: f64, h_over_dx: f64) -> CloudSpec {
    CloudSpec {
        n_side: config.n_side,
        dx: 0.1,
        jitter,
        h_over_dx,
        speed: 1.0,
        density_noise: 0.01,
    }
}

fn eos<R: Real>() -> EquationOfState<R> {
    EquationOfState::cole(R::of(1000.0), R::of(20.0)).expect("valid")
}

/// `particles` rounded to precision `R`.
fn in_precision<R: Real, const D: usize>(particles: &Particles<f64, D>) -> Particles<R, D> {
    let vector = |v: &Vector<f64, D>| Vector::<R, D>::from_fn(|k, _| R::of(v[k]));
    let scalar = |s: &[f64]| s.iter().map(|&a| R::of(a)).collect::<Vec<R>>();
    let h = match particles.smoothing_length() {
        SmoothingLength::Uniform(h) => SmoothingLength::Uniform(R::of(*h)),
        SmoothingLength::PerParticle(h) => SmoothingLength::PerParticle(scalar(h)),
    };
    Particles::new(
        particles.x().iter().map(vector).collect(),
        particles.v().iter().map(vector).collect(),
        scalar(particles.m()),
        scalar(particles.rho()),
        h,
    )
    .and_then(|s| s.with_pressure(scalar(particles.p())))
    .expect("a cloud rounded from a valid one is valid")
}

/// What [`check_operators`] measured (largest values over all cases).
#[derive(Clone, Debug, PartialEq)]
pub struct OperatorReport {
    /// The kernel.
    pub kernel: &'static str,
    /// The dimension.
    pub dim: usize,
    /// Largest `|D_i{v}|` for a constant `v` (must be exactly 0).
    pub constant_divergence: f64,
    /// Largest relative defect of `sum V v.G{p} + sum V p D{v}`.
    pub adjoint_defect: f64,
    /// Largest error of the renormalised gradient of a linear field, relative to `|c|`.
    pub linear_gradient_error: f64,
}

impl std::fmt::Display for OperatorReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "operators with {} in {}D: constant-field divergence {:.1e}, skew-adjoint defect {:.2e}, renormalised gradient of linear fields {:.2e}",
            self.kernel,
            self.dim,
            self.constant_divergence,
            self.adjoint_defect,
            self.linear_gradient_error
        )
    }
}

/// Checks the discrete operators with `kernel` on random clouds: the divergence and the
/// difference gradient of a constant field are exactly zero; `sum_i V_i v_i . G_i{p} = -sum_i V_i p_i D_i{v}` to
/// round-off for random `v`, `p`; the renormalised gradient is exact for linear fields.
pub fn check_operators<K: Kernel<f64, D>, const D: usize>(
    kernel: K,
    config: &SchemeCheckConfig,
) -> Result<OperatorReport, PropertyFailure> {
    let report = RefCell::new(OperatorReport {
        kernel: K::NAME,
        dim: D,
        constant_divergence: 0.0,
        adjoint_defect: 0.0,
        linear_gradient_error: 0.0,
    });
    let name = format!("operators ({}, {D}D)", K::NAME);
    run_property(
        &name,
        "divergence and difference gradient of a constant field are zero",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let mut cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let u = cloud.v()[0];
            cloud.v_mut().iter_mut().for_each(|v| *v = u);
            let fixture = OperatorFixture::new(cloud, kernel, eos());
            let it = fixture.interactions(kernel);
            let worst = (0..it.len())
                .map(|i| it.divergence(i).abs())
                .fold(0.0, f64::max);
            let mut r = report.borrow_mut();
            r.constant_divergence = r.constant_divergence.max(worst);
            prop_assert!(worst == 0.0, "max |D_i{{U}}| = {worst:e}");
            let p0 = fixture.particles.p()[0];
            let worst_gradient = (0..it.len())
                .map(|i| it.difference_gradient(i, p0, |_| p0).norm())
                .fold(0.0, f64::max);
            prop_assert!(
                worst_gradient == 0.0,
                "max |G-_i{{const}}| = {worst_gradient:e}"
            );
            Ok(())
        },
    )?;
    run_property(
        &name,
        "G and D are skew-adjoint",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let mut cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let mut rng = SplitMix64(seed ^ 0x5eed);
            cloud
                .p_mut()
                .iter_mut()
                .for_each(|p| *p = 2.0 * rng.unit() - 1.0);
            let fixture = OperatorFixture::new(cloud, kernel, eos());
            let it = fixture.interactions(kernel);
            let (mut lhs, mut rhs, mut scale) = (0.0, 0.0, 0.0);
            for i in 0..it.len() {
                let vol = fixture.volume[i];
                let (v, p) = (fixture.particles.v()[i], fixture.particles.p()[i]);
                let g = it.symmetric_gradient(i, p, |pair| pair.p);
                let d = it.divergence(i);
                lhs += vol * v.dot(&g);
                rhs -= vol * p * d;
                scale += vol * (v.norm() * g.norm() + (p * d).abs());
            }
            let defect = (lhs - rhs).abs() / scale;
            let mut r = report.borrow_mut();
            r.adjoint_defect = r.adjoint_defect.max(defect);
            prop_assert!(
                defect < config.adjoint_tolerance,
                "sum V v.G = {lhs}, -sum V p D = {rhs}, relative defect {defect:e}"
            );
            Ok(())
        },
    )?;
    run_property(
        &name,
        "renormalised gradient is exact for linear fields",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let mut cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let mut rng = SplitMix64(seed ^ 0x11ea);
            let c = Vector::<f64, D>::from_fn(|_, _| 2.0 * rng.unit() - 1.0);
            let x = cloud.x().to_vec();
            cloud
                .p_mut()
                .iter_mut()
                .zip(&x)
                .for_each(|(p, x)| *p = 3.0 + c.dot(x));
            let fixture = OperatorFixture::new(cloud, kernel, eos());
            let it = fixture.interactions(kernel);
            let mut worst = 0.0_f64;
            for i in 0..it.len() {
                let l = it.correction_matrix(i);
                let g = it.renormalised_gradient(i, &l, fixture.particles.p()[i], |pair| pair.p);
                worst = worst.max((g - c).norm() / c.norm());
            }
            let mut r = report.borrow_mut();
            r.linear_gradient_error = r.linear_gradient_error.max(worst);
            prop_assert!(
                worst < config.linear_tolerance,
                "max |GL{{c.x}} - c| / |c| = {worst:e}"
            );
            Ok(())
        },
    )?;
    Ok(report.into_inner())
}

/// What [`check_scheme_conservation`] measured (largest values over all cases).
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeReport {
    /// The formulation.
    pub formulation: String,
    /// The kernel.
    pub kernel: &'static str,
    /// The dimension.
    pub dim: usize,
    /// The precision, `"f32"` or `"f64"`.
    pub precision: &'static str,
    /// Largest relative change of linear momentum over a step.
    pub momentum_change: f64,
    /// Largest relative change of angular momentum over a step (central forces only).
    pub angular_momentum_change: Option<f64>,
    /// Largest relative change of the rates under a uniform velocity shift.
    pub galilean_error: f64,
    /// Largest `|a_i| / g` of the still walled column beside the boundary integral.
    pub balance_boundary_integral: f64,
    /// Largest `|a_i| / g` of the still walled column beside dummy particles.
    pub balance_dummy_particles: f64,
}

impl std::fmt::Display for SchemeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} with {} in {}D ({}): momentum change {:.2e}, angular momentum change {}, Galilean defect {:.2e}, still column |a|/g {:.3} (boundary integral), {:.3} (dummy particles)",
            self.formulation,
            self.kernel,
            self.dim,
            self.precision,
            self.momentum_change,
            self.angular_momentum_change
                .map_or("not central".to_string(), |a| format!("{a:.2e}")),
            self.galilean_error,
            self.balance_boundary_integral,
            self.balance_dummy_particles
        )
    }
}

fn angular<const D: usize>(x: &Vector<f64, D>, v: &Vector<f64, D>) -> [f64; 3] {
    let c = |u: &Vector<f64, D>, k: usize| u.get(k).copied().unwrap_or(0.0);
    [
        c(x, 1) * c(v, 2) - c(x, 2) * c(v, 1),
        c(x, 2) * c(v, 0) - c(x, 0) * c(v, 2),
        c(x, 0) * c(v, 1) - c(x, 1) * c(v, 0),
    ]
}

fn widen<R: Real, const D: usize>(v: &Vector<R, D>) -> Vector<f64, D> {
    Vector::<f64, D>::from_fn(|k, _| v[k].to_f64())
}

/// The wall models of the still-column property.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ColumnWalls {
    /// [`BoundaryIntegral`] (Ferrand et al. 2013), whose `gamma_i` the formulation must
    /// divide its sums by.
    BoundaryIntegral,
    /// [`DummyParticles`] (Adami, Hu & Adams 2012), ordinary partners.
    DummyParticles,
}

/// The sealed box of the still-column property: `n^D` particles on the lattice
/// `(i + 1/2) dx`, `dx = 0.1`, walls `dx / 2` beyond the outer particles on every side,
/// gravity `g = 1` along the last axis, the pressure `rho0 g (H - y)` (`H = n dx`, the lid)
/// and the densities from the equation of state, masses `rho dx^D`; for a projection
/// scheme, whose still state has the rest density everywhere (its density is the
/// summation's), masses `rho0 dx^D`.
struct StillColumn<R: Real, const D: usize> {
    particles: Particles<R, D>,
    walls: WallBox<R, D>,
    dx: f64,
}

impl<R: Real, const D: usize> StillColumn<R, D> {
    const G: f64 = 1.0;

    fn new(n: usize, h_over_dx: f64, step: StepKind) -> Self {
        let dx = 0.1;
        let height = n as f64 * dx;
        let eos = eos::<f64>();
        let x = crate::lattice_points([n; D], dx);
        let p: Vec<f64> = x
            .iter()
            .map(|x| eos.rho0() * Self::G * (height - x[D - 1]))
            .collect();
        let rho: Vec<f64> = p.iter().map(|&p| eos.density(p)).collect();
        let vol = dx.powi(D as i32);
        let m = match step {
            StepKind::Projection => vec![eos.rho0() * vol; x.len()],
            StepKind::Explicit => rho.iter().map(|r| r * vol).collect(),
        };
        let v = vec![Vector::<f64, D>::zeros(); x.len()];
        let particles = Particles::new(x, v, m, rho, SmoothingLength::Uniform(h_over_dx * dx))
            .and_then(|s| s.with_pressure(p))
            .expect("a hydrostatic lattice is valid");
        let walls = WallBox::new(
            Vector::<R, D>::zeros(),
            Vector::<R, D>::from_element(R::of(height)),
        )
        .expect("a box of positive size");
        StillColumn {
            particles: in_precision(&particles),
            walls,
            dx,
        }
    }

    fn gravity() -> BodyForce<R, D> {
        let mut g = Vector::<R, D>::zeros();
        g[D - 1] = R::of(-Self::G);
        BodyForce::Constant(g)
    }

    /// The largest `|a_i| / g` at the start, with a description naming the particle, its
    /// position and its distance to the nearest wall.
    fn imbalance<F, K, B>(
        &self,
        formulation: F,
        kernel: K,
        walls: B,
        steps: usize,
    ) -> Result<Imbalance, String>
    where
        F: Formulation<R, D>,
        K: Kernel<R, D>,
        B: BoundaryModel<R, D>,
    {
        let mut sim = SimulationBuilder::new(self.particles.clone(), formulation, eos())
            .kernel(kernel)
            .boundary(walls)
            .body_force(Self::gravity())
            .build()
            .map_err(|e| format!("build failed: {e}"))?;
        // `v_i / t` after a few steps from rest is the mean acceleration the steps applied,
        // pressure solves included (a projection scheme's rates hold no pressure force,
        // and its first solve starts from zero pressure).
        for _ in 0..steps {
            sim.step().map_err(|e| format!("step failed: {e}"))?;
        }
        let t = sim.time().to_f64();
        let (worst, value) = sim
            .particles()
            .v()
            .iter()
            .map(|v| widen(v).norm() / (t * Self::G))
            .enumerate()
            .fold((0, 0.0_f64), |best, (i, v)| {
                // NaN wins, so a non-finite velocity is reported.
                if v > best.1 || v.is_nan() {
                    (i, v)
                } else {
                    best
                }
            });
        let x = widen(&sim.particles().x()[worst]);
        let upper = widen(&self.walls.upper());
        let wall = (0..D)
            .map(|k| x[k].min(upper[k] - x[k]))
            .fold(f64::MAX, f64::min);
        Ok(Imbalance {
            value,
            at: format!(
                "|a|/g = {value:.3e} at particle {worst} (x = {:?}, {:.2} dx from the nearest wall)",
                x.as_slice(),
                wall / self.dx
            ),
        })
    }

    /// [`StillColumn::imbalance`] beside `walls`.
    fn imbalance_beside<F, K>(
        &self,
        formulation: F,
        kernel: K,
        walls: ColumnWalls,
        steps: usize,
    ) -> Result<Imbalance, String>
    where
        F: Formulation<R, D>,
        K: Kernel<R, D>,
    {
        let dx = R::of(self.dx);
        let wall_error = |e: sph_core::Error| format!("walls: {e}");
        match walls {
            ColumnWalls::BoundaryIntegral => {
                let model = self
                    .walls
                    .surface_quadrature(dx, 3)
                    .and_then(BoundaryIntegral::new)
                    .map_err(wall_error)?
                    .with_closure(SurfaceClosure::LatticeCorrected);
                self.imbalance(formulation, kernel, model, steps)
            }
            ColumnWalls::DummyParticles => {
                let support = kernel.support_radius(self.particles.h_max());
                let model = self
                    .walls
                    .layers(dx, support)
                    .and_then(|x| DummyParticles::fixed(x, dx.powi(D as i32)))
                    .map_err(wall_error)?;
                self.imbalance(formulation, kernel, model, steps)
            }
        }
    }
}

/// The largest acceleration of a still column, in units of `g`, and where it is.
struct Imbalance {
    value: f64,
    at: String,
}

/// Checks a formulation made by `make` with `kernel` in precision `R`:
///
/// - on random clouds stepped by the kick-drift-kick leapfrog, linear momentum (and
///   angular momentum, if `config.central_forces`) is conserved over a step to
///   `config.momentum_tolerance` relative to `sum m |v|` (`sum m |x| |v|`); total mass is
///   exact; adding a uniform velocity leaves the rates unchanged to
///   `config.galilean_tolerance`; a uniform state (constant velocity and density) has a
///   density rate of exactly zero;
/// - in a sealed box of still water under gravity, started hydrostatic
///   (`p = rho0 g (H - y)`), every particle's acceleration is below
///   `config.balance_tolerance g`, with the walls as the boundary integral of Ferrand et
///   al. (2013), where the formulation must divide its sums by `gamma_i`
///   ([`Interactions::renormalise`], [`Interactions::gamma`]), and as the dummy particles
///   of Adami, Hu & Adams (2012).
pub fn check_scheme_conservation<R, F, K, const D: usize>(
    make: impl Fn() -> F,
    kernel: K,
    config: &SchemeCheckConfig,
) -> Result<SchemeReport, PropertyFailure>
where
    R: Real,
    F: Formulation<R, D>,
    K: Kernel<R, D>,
{
    let formulation_name = make().name().to_string();
    let precision = if R::EPSILON.to_f64() > 1e-10 {
        "f32"
    } else {
        "f64"
    };
    let name = format!("{formulation_name} ({}, {D}D, {precision})", K::NAME);
    let report = RefCell::new(SchemeReport {
        formulation: formulation_name,
        kernel: K::NAME,
        dim: D,
        precision,
        momentum_change: 0.0,
        angular_momentum_change: config.central_forces.then_some(0.0),
        galilean_error: 0.0,
        balance_boundary_integral: 0.0,
        balance_dummy_particles: 0.0,
    });
    let build = |cloud: &Particles<f64, D>| {
        SimulationBuilder::new(in_precision::<R, D>(cloud), make(), eos())
            .kernel(kernel)
            .integrator(Integrator::KickDriftKick)
            // Free clouds: summation density at a corner sees a quarter of the support.
            .density_bounds(R::of(0.05), R::of(20.0))
            .build()
            .map_err(|e| TestCaseError::fail(format!("build failed: {e}")))
    };
    run_property(
        &name,
        "momentum and mass are conserved over a step",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let mut sim = build(&cloud)?;
            let before = sim.stats();
            let p = sim.particles();
            // Particles may be reordered: compare the masses as a sorted multiset, then the
            // totals summed in that order, bit for bit.
            let sorted = |m: &[R]| {
                let mut b: Vec<u64> = m.iter().map(|x| x.to_f64().to_bits()).collect();
                b.sort_unstable();
                b
            };
            let masses0 = sorted(p.m());
            let mass0: f64 = masses0.iter().map(|&b| f64::from_bits(b)).sum();
            let (scale_p, scale_l) =
                p.m()
                    .iter()
                    .zip(p.v())
                    .zip(p.x())
                    .fold((0.0, 0.0), |(sp, sl), ((m, v), x)| {
                        let mv = m.to_f64() * widen(v).norm();
                        (sp + mv, sl + mv * widen(x).norm())
                    });
            let after = sim.step().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let masses1 = sorted(sim.particles().m());
            let mass1: f64 = masses1.iter().map(|&b| f64::from_bits(b)).sum();
            prop_assert!(
                masses0 == masses1 && mass0.to_bits() == mass1.to_bits(),
                "total mass changed from {mass0} to {mass1}"
            );
            let dp = (after.linear_momentum - before.linear_momentum).norm() / scale_p;
            let mut r = report.borrow_mut();
            r.momentum_change = r.momentum_change.max(dp);
            prop_assert!(
                dp < config.momentum_tolerance,
                "relative change of linear momentum {dp:e}"
            );
            if config.central_forces {
                let dl = (0..3)
                    .map(|k| (after.angular_momentum[k] - before.angular_momentum[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
                    / scale_l;
                r.angular_momentum_change = r.angular_momentum_change.map(|a| a.max(dl));
                prop_assert!(
                    dl < config.momentum_tolerance,
                    "relative change of angular momentum {dl:e}"
                );
            }
            // Cross-check the stats against a direct sum of the particles, in f64.
            let q = sim.particles();
            let direct = q
                .x()
                .iter()
                .zip(q.v())
                .zip(q.m())
                .fold([0.0; 3], |acc, ((x, v), m)| {
                    let l = angular(&widen(x), &widen(v));
                    let m = m.to_f64();
                    [acc[0] + m * l[0], acc[1] + m * l[1], acc[2] + m * l[2]]
                });
            let tolerance = 1e-12 * scale_l.max(f64::MIN_POSITIVE);
            prop_assert!(
                (0..3).all(|k| (direct[k] - after.angular_momentum[k]).abs() <= tolerance),
                "stats {:?} disagree with the particles {direct:?}",
                after.angular_momentum
            );
            Ok(())
        },
    )?;
    run_property(
        &name,
        "rates are Galilean invariant",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let mut rng = SplitMix64(seed ^ 0x6a1);
            let shift = Vector::<f64, D>::from_fn(|_, _| 2.0 * rng.unit() - 1.0);
            let mut shifted = cloud.clone();
            shifted.v_mut().iter_mut().for_each(|v| *v += shift);
            let mut a = build(&cloud)?;
            let mut b = build(&shifted)?;
            let (aa, ad) = a.rates().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let (ba, bd) = b.rates().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let scale_a = aa.iter().map(|v| widen(v).norm()).fold(0.0, f64::max);
            let scale_d = ad.iter().map(|d| d.to_f64().abs()).fold(0.0, f64::max);
            let err_a = aa
                .iter()
                .zip(ba)
                .map(|(x, y)| (widen(x) - widen(y)).norm())
                .fold(0.0, f64::max)
                / scale_a;
            let err_d = ad
                .iter()
                .zip(bd)
                .map(|(x, y)| (x.to_f64() - y.to_f64()).abs())
                .fold(0.0, f64::max)
                / scale_d.max(f64::MIN_POSITIVE);
            let err = err_a.max(err_d);
            let mut r = report.borrow_mut();
            r.galilean_error = r.galilean_error.max(err);
            prop_assert!(
                err < config.galilean_tolerance,
                "rates changed by {err_a:e} (acceleration), {err_d:e} (density rate) relative, for a shift {shift:?}"
            );
            Ok(())
        },
    )?;
    run_property(
        &name,
        "a uniform state has zero density rate",
        config.cases,
        cloud_strategy(),
        |(seed, jitter, hdx)| {
            let mut cloud = spec(config, jitter, hdx).generate::<D>(seed, &eos());
            let u = cloud.v()[0];
            let rho = cloud.rho()[0];
            cloud.v_mut().iter_mut().for_each(|v| *v = u);
            cloud.rho_mut().iter_mut().for_each(|r| *r = rho);
            let mut sim = build(&cloud)?;
            let (_, drho) = sim
                .rates()
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let worst = drho.iter().map(|d| d.to_f64().abs()).fold(0.0, f64::max);
            prop_assert!(
                worst == 0.0,
                "max |drho/dt| = {worst:e} for a uniform state"
            );
            Ok(())
        },
    )?;
    // Few cases: the column is a lattice, so only h / dx and the wall model vary.
    run_property(
        &name,
        "a still column beside walls is in balance",
        config.cases.div_ceil(4),
        (
            1.2..1.6_f64,
            prop_oneof![
                Just(ColumnWalls::BoundaryIntegral),
                Just(ColumnWalls::DummyParticles)
            ],
        ),
        |(hdx, walls)| {
            let column = StillColumn::<R, D>::new(config.n_side, hdx, make().step_kind());
            let Imbalance { value, at } = column
                .imbalance_beside(make(), kernel, walls, config.balance_steps)
                .map_err(TestCaseError::fail)?;
            let mut r = report.borrow_mut();
            let slot = match walls {
                ColumnWalls::BoundaryIntegral => &mut r.balance_boundary_integral,
                ColumnWalls::DummyParticles => &mut r.balance_dummy_particles,
            };
            *slot = slot.max(value);
            prop_assert!(
                value <= config.balance_tolerance,
                "{walls:?}, h = {hdx:.3} dx: {at}, above {}",
                config.balance_tolerance
            );
            Ok(())
        },
    )?;
    Ok(report.into_inner())
}
