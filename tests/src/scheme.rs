//! The operator and formulation property suites: conservation and consistency on random
//! particle clouds (f64, no walls, no gravity).

use std::cell::RefCell;

use proptest::prelude::*;
use sph_core::operators::{FluidFields, Interactions};
use sph_core::{EquationOfState, Kernel, NeighborList, Particles, SmoothingLength, Vector};
use sph_neighbors::{CellGrid, NeighborSearch};
use sph_schemes::{Formulation, Integrator, SimulationBuilder};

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
    empty: NeighborList,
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
            empty: NeighborList::new(),
        }
    }

    /// The operators' view.
    pub fn interactions<K: Kernel<f64, D>>(&self, kernel: K) -> Interactions<'_, f64, D, K> {
        Interactions {
            kernel,
            domain: &self.domain,
            eos: &self.eos,
            fluid: FluidFields {
                x: self.particles.x(),
                v: self.particles.v(),
                m: self.particles.m(),
                rho: self.particles.rho(),
                p: self.particles.p(),
                volume: &self.volume,
                c: &self.c,
                h: self.particles.smoothing_length(),
            },
            fluid_pairs: &self.list,
            boundary: sph_core::boundary::Contributors::none(),
            boundary_pairs: &self.empty,
            gamma: None,
            cutoff_squared: kernel.support_radius(self.particles.h_max()).powi(2),
            boundary_c: &[],
            clusters: None,
        }
    }
}

/// Tolerances and case counts of [`check_operators`] and [`check_scheme_conservation`].
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeCheckConfig {
    /// Proptest cases per property.
    pub cases: u32,
    /// Points per side of the random clouds (`n_side^D` particles).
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
    /// Whether the formulation's pair forces are central (then angular momentum is
    /// checked too; the Morris viscous term is not central).
    pub central_forces: bool,
}

impl Default for SchemeCheckConfig {
    /// 24 cases, 10 points per side in 2D (use 6 in 3D), momentum 1e-12, Galilean 1e-9,
    /// adjoint 1e-12, linear 1e-9, central forces.
    fn default() -> Self {
        SchemeCheckConfig {
            cases: 24,
            n_side: 10,
            momentum_tolerance: 1e-12,
            galilean_tolerance: 1e-9,
            adjoint_tolerance: 1e-12,
            linear_tolerance: 1e-9,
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

fn eos() -> EquationOfState<f64> {
    EquationOfState::cole(1000.0, 20.0).expect("valid")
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
    /// Largest relative change of linear momentum over a step.
    pub momentum_change: f64,
    /// Largest relative change of angular momentum over a step (central forces only).
    pub angular_momentum_change: Option<f64>,
    /// Largest relative change of the rates under a uniform velocity shift.
    pub galilean_error: f64,
}

impl std::fmt::Display for SchemeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} with {} in {}D: momentum change {:.2e}, angular momentum change {}, Galilean defect {:.2e}",
            self.formulation,
            self.kernel,
            self.dim,
            self.momentum_change,
            self.angular_momentum_change
                .map_or("not central".to_string(), |a| format!("{a:.2e}")),
            self.galilean_error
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

/// Checks a formulation made by `make` with `kernel` on random clouds, stepped by the
/// kick-drift-kick leapfrog: linear momentum (and angular momentum, if
/// `config.central_forces`) is conserved over a step to `config.momentum_tolerance`
/// relative to `sum m |v|` (`sum m |x| |v|`); total mass is exact; adding a uniform
/// velocity leaves the rates unchanged to `config.galilean_tolerance`; a uniform state
/// (constant velocity and density) has a density rate of exactly zero.
pub fn check_scheme_conservation<F, K, const D: usize>(
    make: impl Fn() -> F,
    kernel: K,
    config: &SchemeCheckConfig,
) -> Result<SchemeReport, PropertyFailure>
where
    F: Formulation<f64, D>,
    K: Kernel<f64, D>,
{
    let formulation_name = make().name().to_string();
    let name = format!("{formulation_name} ({}, {D}D)", K::NAME);
    let report = RefCell::new(SchemeReport {
        formulation: formulation_name,
        kernel: K::NAME,
        dim: D,
        momentum_change: 0.0,
        angular_momentum_change: config.central_forces.then_some(0.0),
        galilean_error: 0.0,
    });
    let build = |cloud: Particles<f64, D>| {
        SimulationBuilder::new(cloud, make(), eos())
            .kernel(kernel)
            .integrator(Integrator::KickDriftKick)
            // Free clouds: summation density at a corner sees a quarter of the support.
            .density_bounds(0.05, 20.0)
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
            let mut sim = build(cloud)?;
            let before = sim.stats();
            let p = sim.particles();
            // Particles may be reordered: compare the masses as a sorted multiset, then the
            // totals summed in that order, bit for bit.
            let sorted = |m: &[f64]| {
                let mut b: Vec<u64> = m.iter().map(|x| x.to_bits()).collect();
                b.sort_unstable();
                b
            };
            let masses0 = sorted(p.m());
            let mass0: f64 = masses0.iter().map(|&b| f64::from_bits(b)).sum();
            let scale_p: f64 = p.m().iter().zip(p.v()).map(|(m, v)| m * v.norm()).sum();
            let scale_l: f64 = p
                .m()
                .iter()
                .zip(p.v())
                .zip(p.x())
                .map(|((m, v), x)| m * v.norm() * x.norm())
                .sum();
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
            // Cross-check the stats against a direct sum of the particles.
            let direct: [f64; 3] = sim
                .particles()
                .x()
                .iter()
                .zip(sim.particles().v())
                .zip(sim.particles().m())
                .fold([0.0; 3], |acc, ((x, v), m)| {
                    let l = angular(x, v);
                    [acc[0] + m * l[0], acc[1] + m * l[1], acc[2] + m * l[2]]
                });
            prop_assert!(
                direct == after.angular_momentum,
                "stats disagree with the particles"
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
            let mut a = build(cloud)?;
            let mut b = build(shifted)?;
            let (aa, ad) = a.rates().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let (ba, bd) = b.rates().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let scale_a = aa.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let scale_d = ad.iter().map(|d| d.abs()).fold(0.0, f64::max);
            let err_a = aa
                .iter()
                .zip(ba)
                .map(|(x, y)| (x - y).norm())
                .fold(0.0, f64::max)
                / scale_a;
            let err_d = ad
                .iter()
                .zip(bd)
                .map(|(x, y)| (x - y).abs())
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
            let mut sim = build(cloud)?;
            let (_, drho) = sim
                .rates()
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let worst = drho.iter().map(|d| d.abs()).fold(0.0, f64::max);
            prop_assert!(
                worst == 0.0,
                "max |drho/dt| = {worst:e} for a uniform state"
            );
            Ok(())
        },
    )?;
    Ok(report.into_inner())
}
