//! Implicit incompressible SPH (Ihmsen, Cornelis, Solenthaler, Horvath & Teschner 2014,
//! "Implicit incompressible SPH", IEEE TVCG 20(3), 426-435).
//!
//! The pressure Poisson equation is the discretised continuity equation over one step:
//! with `rho_i` the summation density at `x^n`, `v_adv = v + dt a_np` and the pressure
//! acceleration `a_p` of [`crate::projection`],
//!
//! ```text
//! rho_adv,i = rho_i + dt sum_j Psi_j (v_adv,i - v_adv,j) . grad W_ij
//! rho_adv,i + dt^2 sum_j Psi_j (a_p,i - a_p,j) . grad W_ij = rho0     (A p = rho0 - rho_adv)
//! d_ii = -dt / gamma_i sum_j Psi_j / rho_i^2 grad W_ij,   d_ji = dt / gamma_j m_i / rho_i^2 grad W_ij
//! a_ii = dt [ sum_j m_j (d_ii - d_ji) . grad W_ij + sum_b Psi_b d_ii . grad W_ib ]
//! ```
//!
//! (`Psi_j = m_j` for fluid partners, `rho0 V_b` for boundary contributors; the paper's
//! `d_ii` carries `dt^2`, split here as `dt` in `d` and `dt` outside). Solved three ways:
//!
//! - [`IisphSolver::RelaxedJacobi`], the paper's loop, matrix-free: from `p^0 = p^{n-1}/2`,
//!   `p_i <- max(0, p_i + omega (rho0 - rho_pred,i) / a_ii)` (the paper's `omega = 0.5`;
//!   the default here is 0.25, see [`IisphSolver::default`]), each sweep
//!   two pair passes (`a_p`, then `rho_pred`), which is the paper's
//!   `sum_j d_ij p_j` form evaluated without storing `d_ij`; stopped when the average density
//!   error is below `eta`.
//! - [`IisphSolver::ChebyshevJacobi`], the same sweeps accelerated by Chebyshev
//!   semi-iteration (Golub & Varga 1961, in the form Wang 2015 gives it for projected
//!   Jacobi: "A Chebyshev semi-iterative approach for accelerating projective and
//!   position-based dynamics", ACM TOG 34(6), 246). With `y_i` the relaxed Jacobi update of
//!   `p^k` and `rho` an estimate of the spectral radius of the relaxed Jacobi iteration,
//!
//!   ```text
//!   w_1 = 1,   w_2 = 2 / (2 - rho^2),   w_{k+1} = 4 / (4 - rho^2 w_k)
//!   p^{k+1} = max(0, p^{k-1} + w_{k+1} (y^{k+1} - p^{k-1}))
//!   ```
//!
//!   so the first sweep is the plain one and the later ones extrapolate along the last
//!   two iterates. For a symmetric system without the clamp, `k` sweeps multiply the
//!   error's component along an eigenvalue `lambda` of the relaxed iteration by
//!   `T_k(lambda / rho) / T_k(1 / rho)` (Chebyshev polynomials): the optimal damping inside
//!   `[-rho, rho]`, slower but still below 1 for `rho < |lambda| < 1`. The wall term
//!   makes this system non-symmetric and the clamp makes the method a projected one, as
//!   in Wang's position-based constraints, for which no convergence proof is given; it
//!   is tested instead (it reaches the plain loop's pressures). Where relaxed Jacobi
//!   itself diverges (`omega` too large for the kernel support, see
//!   [`IisphSolver::default`]) so does this.
//! - [`IisphSolver::Bicgstab`], the same system assembled with `faer`. With
//!   `sigma_i = m_i / rho_i^2`, `M = -sigma A = dt^2 G^T diag(m/gamma) (G + E)`,
//!   where `G` (`D N x N`, row block `i`: `m_j / rho_j^2 grad W_ij` in column `j`,
//!   `sum_j Psi_j / rho_i^2 grad W_ij` in column `i`) is the pressure gradient with the
//!   single-term wall, whose transpose is the weighted divergence (the skew-adjointness of
//!   the symmetric gradient and the divergence), and `E = B C` the extrapolated wall
//!   pressure's term (`B`, row block `i`, column `b`: `Psi_b / rho0^2 grad W_ib`; `C`, the
//!   extrapolation weights `W_bf / sum_f W_bf`; the hydrostatic part of `p_b` moves into
//!   the source term). `G`, `B` and `C` are assembled as `faer` sparse row matrices, `M` applied as `G^T (w . ((G + E) p))` without
//!   forming it (it would couple neighbours of neighbours, about 8x the entries of `G` in
//!   3D), and solved by faer's BiCGSTAB with a Jacobi preconditioner `diag M`: BiCGSTAB
//!   because `E` makes `M` non-symmetric (without it `M` is symmetric positive
//!   semi-definite and CG would do), and a Krylov method because it needs no fill-in and
//!   starts from the previous step's pressures. The clamp `p >= 0` makes the solve a
//!   complementarity problem; it is solved by a primal-dual active set: solve on the free
//!   set, drop the particles whose pressure came out negative, readmit the clamped ones the
//!   solution compresses beyond the residual (`rho_pred > rho0`), until the set repeats;
//!   after 16 rounds particles are only dropped, so it terminates.
//!
//!   `M` is nearly singular. The symmetric SPH gradient of a pressure that alternates
//!   between neighbours (a checkerboard, or rows alternating in one direction) vanishes
//!   on a lattice, so `G^T G` is the wide-stencil Laplacian with its odd-even null
//!   space: the eigenvalues of `M` span several orders of magnitude, and the unclamped
//!   solution of a hydrostatic tank's step has pressures two orders of magnitude above the
//!   hydrostatic ones. The Jacobi loop never builds those modes: it stops at `eta` long
//!   before they converge. Solved to the tolerance, BiCGSTAB puts the density residual's
//!   checkerboard component into such pressures: beside fixed ghosts that spoils the
//!   pressure field and takes many iterations a step, and beside the boundary integral
//!   the clamp then zeroes the pressure of much of the fluid and the run blows up. So the
//!   solve is wrapped in proximal-point steps (Rockafellar 1976) with weight `eps`
//!   ([`IisphSolver::Bicgstab`]'s `proximal`, default 1): step `k` solves the clamped
//!   system `(M + eps diag M) p_k = r + eps diag(M) p_{k-1}`, and the steps stop when the
//!   average density error on `M` itself is at most `eta`, the Jacobi loop's stopping
//!   rule. A step damps the error in an eigendirection of eigenvalue `lambda` (in units of
//!   `diag M`) by `eps / (eps + lambda)`: an implicit relaxation, whose near-null modes
//!   hardly move in the few steps the rule takes. Rockafellar's convergence proof needs a
//!   monotone `M`; this one's symmetric part is slightly indefinite (the wall term), so
//!   convergence to the complementarity solution is checked numerically instead (tested:
//!   run to a 1e-11 tolerance the steps reach the Jacobi loop's pressures).
//!   `proximal = 0` solves it in one pass.
//!
//! All three solve the same complementarity problem; a step solved any of the three ways
//! gives the same pressures to the solver tolerance (tested).
//!
//! The densities are summations driven to `rho0`, so the masses set the rest state: with
//! `m = rho0 dx^D` a lattice sums to `rho0 S`, `S = sum_k W(k dx) dx^D` (1.034 for
//! Wendland C2 at `h = dx` in 3D), and the first solves expand a fluid at rest by
//! `S - 1`. Give masses `rho0 dx^D / S` (`sph_kernels::lattice_sums(..).shepard`), as
//! `sph run` does by default for the projection schemes (`[fluid] volume`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::operators::Interactions;
use sph_core::parallel::{ELEMENTS_PER_TASK, PARTICLES_PER_TASK};
use sph_core::{Kernel, Real, Vector};

use super::buffers::IisphBuffers;
use super::jacobi::{diagonal, relaxed_jacobi};
use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates, Viscosity};
use crate::projection::{
    DensityErrorMeasure, PressureProblem, PressureTolerance, ProjectionOutput, SolveReport,
    StepKind, advected_density, fill_rest_wall_density, non_pressure_rates,
};

/// How the IISPH pressure system is solved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum IisphSolver {
    /// The paper's relaxed Jacobi loop with relaxation `omega` (0.5 in the paper).
    RelaxedJacobi {
        /// The relaxation factor, in `(0, 1]`.
        omega: f64,
    },
    /// The relaxed Jacobi loop accelerated by Chebyshev semi-iteration (Wang 2015; see the
    /// module docs) with the spectral-radius estimate `spectral_radius`.
    ChebyshevJacobi {
        /// The relaxation factor of the Jacobi update, in `(0, 1]`.
        omega: f64,
        /// `rho` of the weights `w_k`, in `(0, 1)`; see
        /// [`IisphSolver::default_spectral_radius`].
        #[serde(default = "IisphSolver::default_spectral_radius")]
        spectral_radius: f64,
    },
    /// The system assembled as a faer sparse matrix and solved by preconditioned BiCGSTAB
    /// (Jacobi preconditioner) inside a primal-dual active set for the clamp, inside
    /// proximal-point steps of weight `proximal` (see the module docs; needs the crate's
    /// `faer` feature, on by default).
    Bicgstab {
        /// `eps >= 0` of the proximal steps `(M + eps diag M) p_k = r + eps diag(M)
        /// p_{k-1}`; 0 solves the system in one pass, to BiCGSTAB's tolerance.
        #[serde(default = "IisphSolver::default_proximal")]
        proximal: f64,
    },
}

impl IisphSolver {
    /// BiCGSTAB with the default proximal weight, [`IisphSolver::default_proximal`].
    pub fn bicgstab() -> Self {
        IisphSolver::Bicgstab {
            proximal: Self::default_proximal(),
        }
    }

    /// 0.95: on SPlisHSPlasH's 3D scene it takes the fewest sweeps a step of the estimates
    /// tried, well under half of plain Jacobi's, and a larger estimate overshoots (figures
    /// in docs/2026-12-23-benchmarks-history.md).
    pub fn default_spectral_radius() -> f64 {
        0.95
    }

    /// 1: in the 2D hydrostatic tank it takes the fewest BiCGSTAB iterations per step,
    /// with the smallest pressure error beside the boundary integral and close to the
    /// smallest beside fixed ghosts. Small weights let the checkerboard back in; large
    /// ones take more steps.
    pub fn default_proximal() -> f64 {
        1.0
    }
}

impl Default for IisphSolver {
    /// Relaxed Jacobi with `omega = 0.25`, half the paper's 0.5: the wall pressure term
    /// makes the system non-symmetric, and 0.5 can diverge near the floor of a 2D dam
    /// break (the density prediction goes negative) where 0.25 holds.
    fn default() -> Self {
        IisphSolver::RelaxedJacobi { omega: 0.25 }
    }
}

/// Ihmsen et al. (2014) IISPH.
///
/// ```
/// use sph_core::{EquationOfState, Particles, SmoothingLength, Vector};
/// use sph_schemes::{BodyForce, Iisph, SimulationBuilder, Viscosity};
///
/// // A 10 x 10 block falling freely: the solves keep its density within 0.1 %.
/// let dx = 0.1_f64;
/// let x: Vec<Vector<f64, 2>> =
///     (0..100).map(|k| Vector::<f64, 2>::new((k % 10) as f64 * dx, (k / 10) as f64 * dx)).collect();
/// let particles = Particles::new(
///     x, vec![Vector::<f64, 2>::zeros(); 100], vec![1000.0 * dx * dx; 100], vec![1000.0; 100],
///     SmoothingLength::Uniform(1.3 * dx),
/// )?;
/// let eos = EquationOfState::cole(1000.0, 10.0)?; // sets only the viscosity's sound speed
/// let iisph = Iisph::<f64, 2>::new(Viscosity::None); // relaxed Jacobi
/// let mut sim = SimulationBuilder::new(particles, iisph, eos)
///     .body_force(BodyForce::Constant(Vector::<f64, 2>::new(0.0, -9.81)))
///     .build()?;
/// sim.step()?;
/// let solve = sim.last_solve().unwrap();
/// assert!(solve.converged && solve.errors.average <= 1e-3, "{solve:?}");
/// # Ok::<(), sph_schemes::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Iisph<R: Real, const D: usize> {
    viscosity: Viscosity<R>,
    solver: IisphSolver,
    tolerance: PressureTolerance<R>,
    buffers: IisphBuffers<R, D>,
}

impl<R: Real, const D: usize> Iisph<R, D> {
    /// IISPH with the paper's stopping rule (average density error `eta = 0.1 %`, at least
    /// 2 and at most 100 iterations) and relaxed Jacobi with `omega = 0.25` (see
    /// [`IisphSolver::default`] for why not the paper's 0.5).
    pub fn new(viscosity: Viscosity<R>) -> Self {
        Iisph {
            viscosity,
            solver: IisphSolver::default(),
            tolerance: PressureTolerance {
                average: R::of(1e-3),
                maximum: None,
                min_iterations: 2,
                max_iterations: 100,
                measure: DensityErrorMeasure::Complementarity,
            },
            buffers: IisphBuffers::default(),
        }
    }

    /// Chooses the solver.
    pub fn with_solver(mut self, solver: IisphSolver) -> Result<Self, Error> {
        if let IisphSolver::RelaxedJacobi { omega } | IisphSolver::ChebyshevJacobi { omega, .. } =
            solver
            && !(omega > 0.0 && omega <= 1.0)
        {
            return Err(Error::Parameter {
                name: "omega",
                value: omega,
                expected: "in (0, 1]",
            });
        }
        if let IisphSolver::ChebyshevJacobi {
            spectral_radius, ..
        } = solver
            && !(spectral_radius > 0.0 && spectral_radius < 1.0)
        {
            return Err(Error::Parameter {
                name: "spectral radius",
                value: spectral_radius,
                expected: "in (0, 1)",
            });
        }
        if let IisphSolver::Bicgstab { proximal } = solver
            && !(proximal.is_finite() && proximal >= 0.0)
        {
            return Err(Error::Parameter {
                name: "proximal",
                value: proximal,
                expected: "finite and at least 0",
            });
        }
        #[cfg(not(feature = "faer"))]
        if matches!(solver, IisphSolver::Bicgstab { .. }) {
            return Err(without_faer());
        }
        self.solver = solver;
        Ok(self)
    }

    /// Sets the stopping rule.
    pub fn with_tolerance(mut self, tolerance: PressureTolerance<R>) -> Result<Self, Error> {
        tolerance.validate()?;
        self.tolerance = tolerance;
        Ok(self)
    }

    /// The stopping rule.
    pub fn tolerance(&self) -> PressureTolerance<R> {
        self.tolerance
    }

    /// The solver.
    pub fn solver(&self) -> IisphSolver {
        self.solver
    }

    /// The diagonal `a_ii` of the last solve.
    pub fn diagonal(&self) -> &[R] {
        &self.buffers.a_ii
    }

    /// The densities `rho_i` (summation at `x^n`) of the last solve.
    pub fn step_densities(&self) -> &[R] {
        &self.buffers.rho
    }
}

impl<R: Real, const D: usize> Formulation<R, D> for Iisph<R, D> {
    fn name(&self) -> &'static str {
        match self.solver {
            IisphSolver::RelaxedJacobi { .. } => "IISPH (relaxed Jacobi)",
            IisphSolver::ChebyshevJacobi { .. } => "IISPH (Chebyshev-accelerated Jacobi)",
            IisphSolver::Bicgstab { .. } => "IISPH (faer BiCGSTAB)",
        }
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
        let b = &mut self.buffers;
        for v in [
            &mut b.rho,
            &mut b.rho_adv,
            &mut b.a_ii,
            &mut b.p,
            &mut b.rho_pred,
        ] {
            v.resize(n, R::zero());
        }
        b.v_adv.resize(n, Vector::<R, D>::zeros());
        b.a_p.resize(n, Vector::<R, D>::zeros());

        fill_rest_wall_density(it, &mut b.rho);
        b.wall.prepare(it, &problem.body_force);
        b.gradients.prepare(it);
        let (v, a_np) = (it.fluid.v, problem.non_pressure_acceleration);
        b.v_adv
            .par_iter_mut()
            .enumerate()
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(i, va)| *va = v[i] + a_np[i] * dt);
        {
            let (rho, v_adv, wall, gradients) = (&b.rho, &b.v_adv, &b.wall, &b.gradients);
            b.rho_adv
                .par_iter_mut()
                .enumerate()
                .with_min_len(PARTICLES_PER_TASK)
                .for_each(|(i, r)| {
                    *r = advected_density(it, gradients, i, rho[i], v_adv, rho0, dt);
                });
            b.a_ii
                .par_iter_mut()
                .enumerate()
                .with_min_len(PARTICLES_PER_TASK)
                .for_each(|(i, a)| *a = diagonal(it, gradients, i, rho, wall, rho0, dt));
        }
        // The paper's warm start.
        let half = R::of(0.5);
        b.p.iter_mut()
            .zip(it.fluid.p)
            .for_each(|(p, &last)| *p = (last * half).max(R::zero()));

        let report = match self.solver {
            IisphSolver::RelaxedJacobi { omega } => {
                relaxed_jacobi(it, b, R::of(omega), None, dt, &self.tolerance)
            }
            IisphSolver::ChebyshevJacobi {
                omega,
                spectral_radius,
            } => relaxed_jacobi(
                it,
                b,
                R::of(omega),
                Some(R::of(spectral_radius)),
                dt,
                &self.tolerance,
            ),
            #[cfg(feature = "faer")]
            IisphSolver::Bicgstab { proximal } => {
                super::faer::krylov_solve(it, b, dt, &self.tolerance, proximal)
            }
            #[cfg(not(feature = "faer"))]
            IisphSolver::Bicgstab { .. } => return Err(without_faer()),
        };
        out.pressure.copy_from_slice(&b.p);
        out.density.copy_from_slice(&b.rho_pred);
        out.acceleration
            .par_iter_mut()
            .enumerate()
            .with_min_len(ELEMENTS_PER_TASK)
            .for_each(|(i, a)| *a = a_np[i] + b.a_p[i]);
        Ok(report)
    }
}

/// The error for the faer solver in a build without sph-schemes' `faer` feature.
#[cfg(not(feature = "faer"))]
fn without_faer() -> Error {
    Error::Parameter {
        name: "IISPH solver",
        value: 0.0,
        expected: "relaxed Jacobi: BiCGSTAB needs sph-schemes' `faer` feature",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solver_parameters_out_of_range_are_errors() {
        let iisph = || Iisph::<f64, 2>::new(Viscosity::None);
        for bad in [
            IisphSolver::RelaxedJacobi { omega: 0.0 },
            IisphSolver::RelaxedJacobi { omega: 1.5 },
            IisphSolver::Bicgstab { proximal: -1.0 },
            IisphSolver::Bicgstab { proximal: f64::NAN },
        ] {
            assert!(
                matches!(iisph().with_solver(bad), Err(Error::Parameter { .. })),
                "{bad:?} accepted"
            );
        }
        let chosen = iisph().with_solver(IisphSolver::bicgstab());
        #[cfg(feature = "faer")]
        assert_eq!(
            chosen.unwrap().solver(),
            IisphSolver::Bicgstab { proximal: 1.0 }
        );
        #[cfg(not(feature = "faer"))]
        assert!(chosen.is_err());
    }
}
