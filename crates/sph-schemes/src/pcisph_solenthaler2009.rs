//! Predictive-corrective incompressible SPH (Solenthaler & Pajarola 2009, "Predictive-
//! corrective incompressible SPH", ACM TOG 28(3), 40).
//!
//! From the non-pressure acceleration `a_np` and `p = 0`, iterate
//!
//! ```text
//! a_p,i  = -1/gamma_i [ sum_j m_j (p_i + p_j) / rho0^2 grad W_ij + sum_b Psi_b (p_i + p_b) / rho0^2 grad W_ib ]
//! v*_i   = v_i + dt (a_np,i + a_p,i),   x*_i = x_i + dt v*_i
//! rho*_i = m_i W_ii + sum_j m_j W(x*_i - x*_j) + sum_b Psi_b W(x*_i - x_b - dt v_b) + rho0 (1 - gamma(x*_i))
//! p_i   <- max(0, p_i + omega delta (rho*_i - rho0))          (omega = 1 in the paper, 0.5 here)
//! delta  = 1 / (beta (|sum_j grad W_ij|^2 + sum_j |grad W_ij|^2)),   beta = 2 dt^2 m^2 / rho0^2
//! ```
//!
//! until the density errors of the prediction meet the tolerance (at least 3 iterations, as
//! in the paper), then advance with the pressure force of the last prediction (the loop of
//! the paper's Algorithm 1, rotated so that the convergence test measures the force that
//! is applied). `delta` is precomputed on a filled prototype neighbourhood: a particle of
//! the regular lattice of spacing `dx = (m / rho0)^(1/D)` with the simulation's kernel and
//! `h`. The pressure force uses `rho0` in the denominators, the value `delta` is derived
//! with; the neighbour lists are those of time `t` (not rebuilt inside the loop, as in the
//! paper). Boundary contributors enter as in [`crate::projection`] (`p_b` extrapolated
//! from the fluid, `gamma_i` the boundary integral's fluid fraction, 1 for particle
//! walls); `gamma(x*_i)` is `gamma_i` continued to first order in the displacement with
//! its gradient, the surface sum.

use rayon::prelude::*;
use sph_core::boundary::ContributorKind;
use sph_core::operators::Interactions;
use sph_core::parallel::{ELEMENTS_PER_TASK, PARTICLES_PER_TASK};
use sph_core::{Kernel, Real, SmoothingLength, Vector};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates, Viscosity};
use crate::projection::{
    DensityErrorMeasure, DensityErrors, FluidGradients, PressureProblem, PressureTolerance,
    ProjectionOutput, SolveReport, StepKind, WallPressure, fill_pressure_acceleration,
    non_pressure_rates, wall_volume_fraction,
};

/// Solenthaler & Pajarola's (2009) PCISPH.
///
/// ```
/// use sph_core::{EquationOfState, Particles, SmoothingLength, Vector};
/// use sph_schemes::{Pcisph, SimulationBuilder, Viscosity};
///
/// // Two blocks colliding at 1 m/s: the predictive-corrective loop keeps the density
/// // error within its tolerance.
/// let dx = 0.1_f64;
/// let x: Vec<Vector<f64, 2>> =
///     (0..200).map(|k| Vector::<f64, 2>::new((k % 20) as f64 * dx, (k / 20) as f64 * dx)).collect();
/// let v: Vec<Vector<f64, 2>> =
///     x.iter().map(|x| Vector::<f64, 2>::new(if x[0] < 0.95 { 1.0 } else { -1.0 }, 0.0)).collect();
/// let particles = Particles::new(
///     x, v, vec![1000.0 * dx * dx; 200], vec![1000.0; 200], SmoothingLength::Uniform(1.3 * dx),
/// )?;
/// let eos = EquationOfState::cole(1000.0, 10.0)?;
/// let mut sim = SimulationBuilder::new(particles, Pcisph::<f64, 2>::new(Viscosity::None), eos)
///     .build()?;
/// sim.step()?;
/// let solve = sim.last_solve().unwrap();
/// assert!(solve.converged && solve.iterations >= 3, "{solve:?}");
/// # Ok::<(), sph_schemes::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Pcisph<R: Real, const D: usize> {
    viscosity: Viscosity<R>,
    tolerance: PressureTolerance<R>,
    relaxation: R,
    delta: R,
    x_star: Vec<Vector<R, D>>,
    rho_star: Vec<R>,
    p: Vec<R>,
    a_p: Vec<Vector<R, D>>,
    rest: Vec<R>,
    wall: WallPressure<R>,
    gradients: FluidGradients<R, D>,
    /// `grad (1 - gamma_i) = sum_s S_s W_is n_s` at `x^n` (boundary integral only).
    wall_gradient: Vec<Vector<R, D>>,
}

impl<R: Real, const D: usize> Pcisph<R, D> {
    /// PCISPH with the paper's stopping rule (average density error below `eta = 0.1 %`,
    /// the largest below 1 %, at least 3 and at most 100 iterations) and `delta` relaxed by
    /// 0.5 ([`Pcisph::with_relaxation`]).
    pub fn new(viscosity: Viscosity<R>) -> Self {
        Pcisph {
            viscosity,
            tolerance: PressureTolerance {
                average: R::of(1e-3),
                maximum: Some(R::of(1e-2)),
                min_iterations: 3,
                max_iterations: 100,
                measure: DensityErrorMeasure::Complementarity,
            },
            relaxation: R::of(0.5),
            delta: R::zero(),
            x_star: Vec::new(),
            rho_star: Vec::new(),
            p: Vec::new(),
            a_p: Vec::new(),
            rest: Vec::new(),
            wall: WallPressure::default(),
            gradients: FluidGradients::default(),
            wall_gradient: Vec::new(),
        }
    }

    /// Sets the stopping rule.
    pub fn with_tolerance(mut self, tolerance: PressureTolerance<R>) -> Result<Self, Error> {
        tolerance.validate()?;
        self.tolerance = tolerance;
        Ok(self)
    }

    /// Scales the prototype's `delta` by `relaxation` in `(0, 1]` (default 0.5; 1 is the
    /// paper). The pressure update is a Jacobi sweep with the prototype's diagonal, and the
    /// pressure system couples neighbours of neighbours strongly enough that the unscaled
    /// update diverges in a 3D dam break, which 0.5 holds; a 2D dam break runs with 1.
    pub fn with_relaxation(mut self, relaxation: R) -> Result<Self, Error> {
        if !(relaxation > R::zero() && relaxation <= R::one()) {
            return Err(Error::Parameter {
                name: "PCISPH relaxation",
                value: relaxation.to_f64(),
                expected: "in (0, 1]",
            });
        }
        self.relaxation = relaxation;
        Ok(self)
    }

    /// The stopping rule.
    pub fn tolerance(&self) -> PressureTolerance<R> {
        self.tolerance
    }

    /// The scaling factor `delta` of the last step (relaxation included).
    pub fn delta(&self) -> R {
        self.delta
    }
}

/// `delta` for a particle of mass `m` in the filled lattice prototype: `rho0^2 /
/// (2 dt^2 m^2 (|sum grad W|^2 + sum |grad W|^2))`.
pub fn pcisph_delta<R: Real, const D: usize, K: Kernel<R, D>>(
    kernel: K,
    h: R,
    mass: R,
    rho0: R,
    dt: R,
) -> R {
    let dx = (mass / rho0).powf(R::one() / R::of(D as f64));
    let reach = (K::SUPPORT * (h / dx).to_f64()).ceil() as i64 + 1;
    let side = (2 * reach + 1) as usize;
    let mut sum = Vector::<R, D>::zeros();
    let mut sum_sq = R::zero();
    for flat in 0..side.pow(D as u32) {
        let mut rest = flat;
        let r_ij = Vector::<R, D>::from_fn(|_, _| {
            let c = (rest % side) as i64 - reach;
            rest /= side;
            R::of(c as f64) * dx
        });
        let r = r_ij.norm();
        let g = kernel.grad(&r_ij, r, h);
        sum += g;
        sum_sq += g.norm_squared();
    }
    let beta = R::of(2.0) * dt * dt * mass * mass / (rho0 * rho0);
    R::one() / (beta * (sum.norm_squared() + sum_sq))
}

impl<R: Real, const D: usize> Formulation<R, D> for Pcisph<R, D> {
    fn name(&self) -> &'static str {
        "PCISPH"
    }

    fn density_evolution(&self) -> DensityEvolution {
        DensityEvolution::Summation
    }

    fn step_kind(&self) -> StepKind {
        StepKind::Projection
    }

    fn kinematic_viscosity(&self, rho0: R, h: R, c0: R) -> Option<R> {
        self.viscosity.kinematic::<D>(rho0, h, c0)
    }

    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, out: &mut [Rates<R, D>]) {
        non_pressure_rates(&self.viscosity, it, out);
    }

    fn project<K: Kernel<R, D>>(
        &mut self,
        problem: &PressureProblem<'_, R, D, K>,
        out: ProjectionOutput<'_, R, D>,
    ) -> Result<SolveReport, Error> {
        let it = &problem.interactions;
        let (n, dt) = (it.len(), problem.dt);
        let rho0 = it.eos.rho0();
        let mean_mass = it.fluid.m.iter().fold(R::zero(), |s, &m| s + m) / R::of(n.max(1) as f64);
        let h = match it.fluid.h {
            SmoothingLength::Uniform(h) => *h,
            SmoothingLength::PerParticle(hs) => {
                hs.iter().fold(R::zero(), |s, &h| s + h) / R::of(n.max(1) as f64)
            }
        };
        self.delta = pcisph_delta(it.kernel, h, mean_mass, rho0, dt) * self.relaxation;
        self.x_star.resize(n, Vector::<R, D>::zeros());
        self.rho_star.resize(n, R::zero());
        self.a_p.resize(n, Vector::<R, D>::zeros());
        self.p.clear();
        self.p.resize(n, R::zero());
        self.rest.clear();
        self.rest.resize(n, rho0);
        self.wall.prepare(it, &problem.body_force);
        self.gradients.prepare(it);
        self.wall_gradient.clear();
        if it.boundary.kind == ContributorKind::Surface && !it.boundary.is_empty() {
            self.wall_gradient.resize(n, Vector::<R, D>::zeros());
            self.wall_gradient
                .par_iter_mut()
                .enumerate()
                .with_min_len(PARTICLES_PER_TASK)
                .for_each(|(i, g)| {
                    it.for_each_boundary_pair(i, |pair| *g += pair.grad_w * pair.weight);
                });
        }
        let a_np = problem.non_pressure_acceleration;
        let (x, v) = (it.fluid.x, it.fluid.v);
        let wrap = it.domain.has_periodic_axis();
        let mut report = SolveReport {
            rounds: 1,
            ..SolveReport::default()
        };
        loop {
            if report.iterations > 0 {
                fill_pressure_acceleration(
                    it,
                    &self.gradients,
                    &self.p,
                    &self.rest,
                    &mut self.wall,
                    &mut self.a_p,
                );
            }
            let a_p = &self.a_p;
            self.x_star
                .par_iter_mut()
                .enumerate()
                .with_min_len(ELEMENTS_PER_TASK)
                .for_each(|(i, xs)| {
                    let v_star = v[i] + (a_np[i] + a_p[i]) * dt;
                    let moved = x[i] + v_star * dt;
                    *xs = if wrap { it.domain.wrap(&moved) } else { moved };
                });
            let (x_star, wall_gradient) = (&self.x_star, &self.wall_gradient);
            self.rho_star
                .par_iter_mut()
                .enumerate()
                .with_min_len(PARTICLES_PER_TASK)
                .for_each(|(i, r)| {
                    *r = predicted_density(it, i, x_star, wall_gradient, rho0, dt);
                });
            report.iterations += 1;
            report.errors =
                DensityErrors::measure_with(self.tolerance.measure, &self.rho_star, &self.p, rho0);
            report.converged = self.tolerance.met(&report.errors);
            if (report.converged && report.iterations >= self.tolerance.min_iterations)
                || report.iterations >= self.tolerance.max_iterations
            {
                break;
            }
            let (delta, rho_star) = (self.delta, &self.rho_star);
            self.p
                .par_iter_mut()
                .enumerate()
                .with_min_len(ELEMENTS_PER_TASK)
                .for_each(|(i, p)| *p = (*p + delta * (rho_star[i] - rho0)).max(R::zero()));
        }
        out.pressure.copy_from_slice(&self.p);
        out.density.copy_from_slice(&self.rho_star);
        let a_p = &self.a_p;
        out.acceleration
            .par_iter_mut()
            .enumerate()
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(i, a)| *a = a_np[i] + a_p[i]);
        Ok(report)
    }
}

/// `rho*_i` at the predicted positions, over the neighbour lists of time `t`
/// (`wall_gradient` is `grad (1 - gamma)` at `x^n` for a boundary integral).
fn predicted_density<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    i: usize,
    x_star: &[Vector<R, D>],
    wall_gradient: &[Vector<R, D>],
    rho0: R,
    dt: R,
) -> R {
    let hi = it.h(i);
    let xi = x_star[i];
    let mut rho = it.fluid.m[i] * it.kernel.w(R::zero(), hi);
    for &j in it.fluid_pairs.neighbors(i) {
        let j = j as usize;
        if j == i {
            continue;
        }
        let h = match it.fluid.h {
            SmoothingLength::Uniform(h) => *h,
            SmoothingLength::PerParticle(hs) => (hi + hs[j]) * R::of(0.5),
        };
        let r = it.domain.separation(&xi, &x_star[j]).norm();
        rho += it.fluid.m[j] * it.kernel.w(r, h);
    }
    let b = &it.boundary;
    if b.is_empty() {
        return rho;
    }
    match b.kind {
        ContributorKind::Volume => {
            for &k in it.boundary_pairs.neighbors(i) {
                let k = k as usize;
                let xb = b.x[k] + b.v[k] * dt;
                let r = it.domain.separation(&xi, &xb).norm();
                rho += rho0 * b.measure[k] * it.kernel.w(r, hi);
            }
            rho
        }
        // The wall's share rho0 (1 - gamma) at x*, to first order in the displacement:
        // grad (1 - gamma_i) = sum_s S_s W_is n_s.
        ContributorKind::Surface => {
            let moved = it.domain.separation(&xi, &it.fluid.x[i]);
            rho + rho0 * (wall_volume_fraction(it, i) + wall_gradient[i].dot(&moved))
        }
    }
}
