//! What the incompressible family (PCISPH, IISPH) shares: the pressure problem a
//! [`crate::Simulation`] hands to a projection formulation, the pair sums both schemes
//! write their solves in, and the density-error measure their convergence tests read.
//!
//! A projection step is the symplectic Euler step of both papers (Solenthaler & Pajarola
//! 2009; Ihmsen et al. 2014):
//!
//! ```text
//! v_adv = v^n + dt a_np                  (viscosity and body force, at x^n)
//! p     = solve(rho_pred(p) = rho0, p >= 0)
//! v^{n+1} = v_adv + dt a_p(p),   x^{n+1} = x^n + dt v^{n+1}
//! ```
//!
//! Boundary contributors (of any [`sph_core::BoundaryModel`]) enter as rigid boundary
//! particles in the manner of Akinci et al. (2012), the treatment of the IISPH paper:
//! rest-density mass `Psi_b = rho0 V_b` (`rho0 S_b` for wall elements) in the density sums
//! and the wall's own velocity in the continuity sum. The wall's pressure `p_b` is
//! extrapolated from the fluid inside the solve (`WallPressure`: Adami, Hu & Adams 2012,
//! eq. 27, at the rest density). A model with a renormalisation `gamma_i` (the boundary
//! integral) is read as a wall volume: the kernel fraction `1 - gamma_i` outside the fluid
//! is wall at rest density (the "density map" reading of Koschier & Bender 2017, with
//! `gamma_i` from Ferrand et al.'s integral), whose gradient is the surface sum,
//! `grad (1 - gamma_i) = sum_s S_s W_is n_s`:
//!
//! ```text
//! rho_i    = m_i W_ii + sum_j m_j W_ij + sum_b Psi_b W_ib + rho0 (1 - gamma_i)
//! p_b      = (sum_f p_f W_bf + max(0, rho0 g . sum_f (x_b - x_f) W_bf)) / sum_f W_bf
//! a_p,i    = -1/gamma_i [ sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij
//!                       + sum_b Psi_b (p_i/rho_i^2 + p_b/rho0^2) grad W_ib ]
//! rho_pred = rho_adv,i + dt^2 [ sum_j m_j (a_p,i - a_p,j) . grad W_ij
//!                             + sum_b Psi_b a_p,i . grad W_ib ]
//! ```
//!
//! (`grad W_ib = W_ib n_b` for a wall element), so the boundary adds to `a_ii` and,
//! through its velocity and its hydrostatic pressure, to the source term, and a particle
//! that approaches a wall of either kind is compressed by it. The single-term form
//! `Psi_b p_i / rho_i^2` (Akinci et al. 2012) leaves the neighbours' pressure unopposed at
//! a wall that fills the kernel support, so a hydrostatic tank loses particles through its
//! floor; the mirrored form `p_b = p_i` supports no particle whose own pressure is clamped
//! at zero, so the tank's floor row turns into a checkerboard of zero and doubled
//! pressures, with particles crossing the floor. The extrapolated pressure carries the
//! weight of the column, and with it the tank settles. It is affine in the fluid pressures,
//! so the system stays linear, and not symmetric. Dividing the sums by `gamma_i`, as the
//! weakly compressible operators do, leaves the density blind to a wall: a particle inside
//! it keeps `rho0`, and the boundary integral's tank loses particles through the floor.
//! The pressure acceleration, though, is divided by `gamma_i`, as in Ferrand et al.'s
//! gradient: the sums over the fluid and the wall elements approximate
//! `gamma_i grad p / rho`, so without it a particle by a wall carries only the fraction
//! `gamma_i` of its share of the column's weight (0.38 at the corner particle of a 3D
//! lattice), and the rest has to come from its own pressure times the discrete closure
//! error, which leaves every solver with a larger pressure error and a restless tank.
//!
//! The density reads any error of the wall terms as compression: with the boundary
//! integral's exact closure a particle lattice at rest is 1.2 % dense by a wall and 2 % in
//! a 3D corner (the midpoint rule's Euler-Maclaurin error, [`sph_core::SurfaceClosure`]),
//! the first solve turns that into velocities, and a fluid that cannot pull keeps them: a
//! 3D tank's column expands, and a corner particle loses its pressure and falls through
//! the floor, in every solver. With `SurfaceClosure::LatticeCorrected` the rest lattice is
//! within 0.2 % and the tank holds.
//!
//! Negative pressures are clamped: the pressure is the multiplier of the constraint
//! "not compressed", so a free-surface particle that is too light keeps `p = 0`. The solve
//! is the linear complementarity problem `p >= 0`, `rho_pred(p) <= rho0`,
//! `p_i (rho0 - rho_pred,i) = 0`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::boundary::ContributorKind;
use sph_core::operators::{Interactions, Pair, Partner};
use sph_core::parallel::PARTICLES_PER_TASK;
use sph_core::{Kernel, Real, Vector};

use crate::Error;
use crate::formulation::{PairViscosity, Rates, Viscosity, WithPairViscosity};
use sph_core::equation::{LanePair, PairEquation, ParticleLanes, evaluate};
use sph_core::lane::Lane;

/// How a formulation advances a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// Rates `dv/dt`, `drho/dt` from pair sums, advanced by the shared integrators.
    Explicit,
    /// Non-pressure rates, then a pressure solve that enforces the rest density
    /// ([`crate::Formulation::project`]), advanced by symplectic Euler.
    Projection,
}

/// When a pressure iteration stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureTolerance<R> {
    /// `eta`: the largest average density error `mean_i e_i` accepted (default 1e-3, the
    /// 0.1 % of both papers).
    pub average: R,
    /// The largest single-particle error `max_i e_i` accepted, if any.
    pub maximum: Option<R>,
    /// At least this many iterations (predictions of the density).
    pub min_iterations: u32,
    /// At most this many; a solve that reaches it is reported as not converged and the
    /// step goes on with its last pressures, as both papers do.
    pub max_iterations: u32,
    /// Which errors `e_i` the averages are taken of (default
    /// [`DensityErrorMeasure::Complementarity`]).
    #[serde(default)]
    pub measure: DensityErrorMeasure,
}

/// The per-particle density error `e_i` a pressure iteration is stopped on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityErrorMeasure {
    /// `e_i = |rho_i/rho0 - 1|` where `p_i > 0`, `max(rho_i/rho0 - 1, 0)` where the clamp
    /// holds `p_i = 0`: the residual of the complementarity problem `p >= 0`,
    /// `rho <= rho0`, `p (rho - rho0) = 0`, so an overshoot that leaves a pressurised
    /// particle light counts.
    #[default]
    Complementarity,
    /// The deviation of the average density, Ihmsen et al.'s (2014, algorithm 2)
    /// `rho_avg - rho0`, summed over the pressurised particles as SPlisHSPlasH does:
    /// `average = sum_{p_i > 0} (rho_i/rho0 - 1) / N`, signed, so compressed and
    /// expanded particles cancel (`maximum` is the largest compression). Weaker than
    /// the complementarity residual; for comparisons at a peer's tolerance.
    AverageDensity,
}

impl<R: Real> PressureTolerance<R> {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |name: &'static str, value: R| {
            if value.finite() && value > R::zero() {
                Ok(())
            } else {
                Err(Error::Parameter {
                    name,
                    value: value.to_f64(),
                    expected: "positive and finite",
                })
            }
        };
        positive("pressure tolerance", self.average)?;
        if let Some(m) = self.maximum {
            positive("maximum pressure tolerance", m)?;
        }
        if self.max_iterations == 0 || self.min_iterations > self.max_iterations {
            return Err(Error::Parameter {
                name: "max iterations",
                value: f64::from(self.max_iterations),
                expected: "at least 1 and at least min iterations",
            });
        }
        Ok(())
    }

    /// Whether measured errors meet the tolerance (measure them with
    /// `DensityErrors::measure_with(self.measure, ..)`).
    pub fn met(&self, errors: &DensityErrors) -> bool {
        errors.average <= self.average.to_f64()
            && self.maximum.is_none_or(|m| errors.maximum <= m.to_f64())
    }
}

/// The density errors of a prediction, as fractions of `rho0`, under one
/// [`DensityErrorMeasure`] (by default the complementarity residual: `|rho_i/rho0 - 1|`
/// where `p_i > 0`, only compression where the pressure is clamped at zero, since a
/// free-surface particle may be light).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DensityErrors {
    /// `mean_i e_i`.
    pub average: f64,
    /// `max_i e_i`.
    pub maximum: f64,
    /// What `e_i` is.
    pub measure: DensityErrorMeasure,
}

impl DensityErrors {
    /// Measures the errors of `density` under `pressure` (sums in particle order) with
    /// [`DensityErrorMeasure::Complementarity`].
    pub fn measure<R: Real>(density: &[R], pressure: &[R], rho0: R) -> Self {
        Self::measure_with(
            DensityErrorMeasure::Complementarity,
            density,
            pressure,
            rho0,
        )
    }

    /// The same with the given measure.
    pub fn measure_with<R: Real>(
        measure: DensityErrorMeasure,
        density: &[R],
        pressure: &[R],
        rho0: R,
    ) -> Self {
        let mut sum = 0.0;
        let mut maximum = 0.0_f64;
        for (rho, p) in density.iter().zip(pressure) {
            let e = rho.to_f64() / rho0.to_f64() - 1.0;
            let pressurised = *p > R::zero();
            sum += match measure {
                DensityErrorMeasure::Complementarity if pressurised => e.abs(),
                DensityErrorMeasure::Complementarity => e.max(0.0),
                DensityErrorMeasure::AverageDensity if pressurised => e,
                DensityErrorMeasure::AverageDensity => 0.0,
            };
            maximum = match measure {
                DensityErrorMeasure::Complementarity if pressurised => maximum.max(e.abs()),
                _ => maximum.max(e),
            };
        }
        let n = density.len().max(1) as f64;
        DensityErrors {
            average: sum / n,
            maximum,
            measure,
        }
    }
}

/// What one pressure solve did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SolveReport {
    /// Iterations: density predictions (PCISPH), Jacobi sweeps (IISPH), or conjugate
    /// gradient iterations over all active-set rounds (IISPH with faer).
    pub iterations: u32,
    /// Active-set rounds of the complementarity solve (1 for the iterative schemes).
    pub rounds: u32,
    /// The density errors of the prediction whose pressure forces the step applies.
    pub errors: DensityErrors,
    /// Whether the tolerance was met.
    pub converged: bool,
}

/// The pressure problem of one step, at the state `x^n, v^n`.
#[derive(Clone, Copy, Debug)]
pub struct PressureProblem<'a, R: Real, const D: usize, K> {
    /// The pair sums at `x^n` (fluid `p` holds the last step's pressures, the warm start;
    /// fluid `rho` the last step's predicted densities).
    pub interactions: Interactions<'a, R, D, K>,
    /// `a_np`: the non-pressure acceleration of each particle, body force included.
    pub non_pressure_acceleration: &'a [Vector<R, D>],
    /// The body force per unit mass at `t` (the hydrostatic part of the wall pressures).
    pub body_force: Vector<R, D>,
    /// The step size.
    pub dt: R,
}

/// Where a projection writes its result.
#[derive(Debug)]
pub struct ProjectionOutput<'a, R: Real, const D: usize> {
    /// The pressures solved for.
    pub pressure: &'a mut [R],
    /// The densities predicted for `t + dt` under those pressures.
    pub density: &'a mut [R],
    /// The total acceleration `a_np + a_p` the step applies.
    pub acceleration: &'a mut [Vector<R, D>],
}

/// `m_j` for a fluid partner, `Psi_b = rho0 V_b` (or `rho0 S_b`) for a boundary one.
#[inline(always)]
pub(crate) fn partner_mass<R: Real, const D: usize>(pair: &Pair<R, D>, rho0: R) -> R {
    match pair.partner {
        Partner::Fluid(_) => pair.mass,
        Partner::Boundary(_) => rho0 * pair.weight,
    }
}

/// [`partner_mass`] per lane.
#[inline(always)]
fn partner_mass_lanes<R: Real, L: Lane<R>, const D: usize>(pair: &LanePair<L, D>, rho0: R) -> L {
    L::select(pair.contributor, L::splat(rho0) * pair.weight, pair.mass)
}

/// The summation density with the walls at rest density,
/// `rho_i = m_i W_ii + sum_j m_j W_ij + sum_b Psi_b W_ib + rho0 (1 - gamma_i)`: boundary
/// masses `Psi_b = rho0 V_b` (Akinci et al. 2012), the kernel fraction outside the fluid
/// as wall (Koschier & Bender 2017; see the module docs). The self term goes first
/// ([`PairEquation::start`]).
#[derive(Clone, Copy, Debug)]
pub struct RestWallDensity<K, R> {
    /// The kernel (for `W_ii`).
    pub kernel: K,
    /// `rho0`.
    pub rho0: R,
}

impl<R: Real, const D: usize, K: Kernel<R, D>> PairEquation<R, D> for RestWallDensity<K, R> {
    type Own<L: Lane<R>> = L;
    type Sum<L: Lane<R>> = L;
    type Output = R;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> L {
        let norm = i.h.map(|h| self.kernel.normalisation(h));
        i.m * self.kernel.w_lanes(L::empty(), i.h, norm)
    }

    #[inline(always)]
    fn start<L: Lane<R>>(&self, self_term: &L) -> L {
        *self_term
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(&self, _: &L, pair: &LanePair<L, D>) -> L {
        partner_mass_lanes(pair, self.rho0) * pair.w
    }

    #[inline(always)]
    fn finish<K2: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K2>, i: usize, rho: R) -> R {
        rho + self.rho0 * wall_volume_fraction(it, i)
    }
}

/// `1 - gamma_i`: the fraction of particle `i`'s kernel support inside the walls of a
/// boundary model with a renormalisation (the boundary integral), 0 for the others.
pub(crate) fn wall_volume_fraction<R: Real, const D: usize, K>(
    it: &Interactions<'_, R, D, K>,
    i: usize,
) -> R {
    it.gamma.map_or(R::zero(), |g| R::one() - g[i])
}

/// `W_ib` of a boundary pair (a surface pair's `w` is 0: its kernel value is carried in
/// `grad_w`, with the lattice term of a corrected closure, so it is evaluated here).
pub(crate) fn boundary_kernel<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    pair: &Pair<R, D>,
) -> R {
    match pair.kind {
        ContributorKind::Volume => pair.w,
        ContributorKind::Surface => it.kernel.w(pair.r, pair.h),
    }
}

/// `rho_i + dt sum_j Psi_j (v_i - v_j) . grad W_ij` with the fluid's velocities
/// `v` (the advected ones) and the walls' own, the fluid pairs' gradients read from
/// `gradients`.
pub(crate) fn advected_density<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    i: usize,
    rho_i: R,
    v: &[Vector<R, D>],
    rho0: R,
    dt: R,
) -> R {
    let vi = v[i];
    let mut s = R::zero();
    let m = it.fluid.m;
    for (&j, g) in it.fluid_pairs.neighbors(i).iter().zip(gradients.row(it, i)) {
        let j = j as usize;
        s += m[j] * (vi - v[j]).dot(g);
    }
    it.for_each_boundary_pair(i, |pair| {
        s += partner_mass(pair, rho0) * (vi - pair.v).dot(&pair.grad_w);
    });
    rho_i + dt * s
}

/// The pressures of the boundary contributors during a solve, extrapolated from the fluid
/// as Adami, Hu & Adams (2012, eq. 27) extrapolate them for a weakly
/// compressible fluid, with the fluid at its rest density:
///
/// ```text
/// p_b = (sum_f p_f W_bf + max(0, rho0 g . sum_f (x_b - x_f) W_bf)) / sum_f W_bf
/// ```
///
/// Affine in the fluid pressures, so the pressure system stays linear. The hydrostatic
/// term is what supports a fluid particle resting on a wall: with the pressure mirrored
/// instead (`p_b = p_i`), a particle whose own pressure is clamped at zero feels no wall
/// at all, its pressurised neighbours push it into the wall, and a hydrostatic tank
/// develops a checkerboard of zero and doubled pressures along the floor, particles
/// crossing it and a kinetic energy that grows without bound. The term is clamped at zero
/// so that a wall above the fluid (a lid) never pulls.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallPressure<R: Real> {
    /// Whether there are contributors.
    active: bool,
    /// Row `i` of the fluid-contributor pairs starts at `offsets[i]` in `entries`.
    offsets: Vec<usize>,
    /// `(b, W_ib)` of every fluid-contributor pair, in the order the pair sums visit them.
    entries: Vec<(u32, R)>,
    /// `sum_f W_bf` per contributor.
    weight: Vec<R>,
    /// The clamped hydrostatic term per contributor.
    hydrostatic: Vec<R>,
    /// The current `p_b`.
    pub(crate) p: Vec<R>,
}

impl<R: Real> WallPressure<R> {
    /// Records the pairs and the hydrostatic terms of the step, with the body force `g`.
    pub(crate) fn prepare<const D: usize, K: Kernel<R, D>>(
        &mut self,
        it: &Interactions<'_, R, D, K>,
        g: &Vector<R, D>,
    ) {
        let b = &it.boundary;
        self.active = !b.is_empty();
        self.offsets.clear();
        self.entries.clear();
        let m = b.len();
        self.weight.clear();
        self.weight.resize(m, R::zero());
        self.hydrostatic.clear();
        self.hydrostatic.resize(m, R::zero());
        self.p.clear();
        self.p.resize(m, R::zero());
        if !self.active {
            return;
        }
        let rho0 = it.eos.rho0();
        // Serial, in particle order: the sums are scattered onto the contributors, and a
        // fixed order keeps them bit-identical for any number of threads.
        for i in 0..it.len() {
            self.offsets.push(self.entries.len());
            it.for_each_boundary_pair(i, |pair| {
                if let Partner::Boundary(k) = pair.partner {
                    let k = k as usize;
                    let w = boundary_kernel(it, pair);
                    self.entries.push((k as u32, w));
                    self.weight[k] += w;
                    // r_ij = x_i - x_b, so x_b - x_f = -r_ij.
                    self.hydrostatic[k] -= rho0 * g.dot(&pair.r_ij) * w;
                }
            });
        }
        self.offsets.push(self.entries.len());
        for h in &mut self.hydrostatic {
            *h = h.max(R::zero());
        }
    }

    /// Sets `p_b` from the fluid pressures `p`.
    pub(crate) fn extrapolate(&mut self, p: &[R]) {
        if !self.active {
            return;
        }
        self.p.copy_from_slice(&self.hydrostatic);
        for (i, &pi) in p.iter().enumerate() {
            for &(k, w) in &self.entries[self.offsets[i]..self.offsets[i + 1]] {
                self.p[k as usize] += pi * w;
            }
        }
        for (pb, &w) in self.p.iter_mut().zip(&self.weight) {
            *pb = if w > R::zero() { *pb / w } else { R::zero() };
        }
    }

    /// The extrapolated pressures, one per contributor.
    pub(crate) fn pressures(&self) -> &[R] {
        &self.p
    }

    /// `W_ib / sum_f W_bf`: the share of `p_i` in `p_b`.
    pub(crate) fn share(&self, k: usize, w_ib: R) -> R {
        if self.active && self.weight[k] > R::zero() {
            w_ib / self.weight[k]
        } else {
            R::zero()
        }
    }

    /// The pairs `(b, W_ib)` of fluid particle `i`.
    #[cfg(feature = "faer")]
    pub(crate) fn pairs(&self, i: usize) -> &[(u32, R)] {
        if self.active {
            &self.entries[self.offsets[i]..self.offsets[i + 1]]
        } else {
            &[]
        }
    }
}

/// The kernel gradients of every fluid pair of a step, one per entry of the fluid rows
/// ([`Interactions::fluid_row_gradients`]). The positions do not move during a solve, so
/// the pair passes of its iterations read them instead of evaluating the kernel again
/// (the same bits), which makes a relaxed Jacobi solve of many sweeps markedly cheaper
/// (timings in docs/2026-12-23-benchmarks-history.md). The price is `D` reals per row
/// entry, which grows as `(h / dx)^D`.
#[derive(Clone, Debug, Default)]
pub(crate) struct FluidGradients<R: Real, const D: usize> {
    grad: Vec<Vector<R, D>>,
}

impl<R: Real, const D: usize> FluidGradients<R, D> {
    /// Evaluates the gradients of the step's rows.
    pub(crate) fn prepare<K: Kernel<R, D>>(&mut self, it: &Interactions<'_, R, D, K>) {
        let offsets = it.fluid_pairs.offsets();
        self.grad.clear();
        self.grad
            .resize(offsets[it.len()] as usize, Vector::<R, D>::zeros());
        fill_rows(it, 0, it.len(), &mut self.grad);
    }

    /// The gradients of row `i`.
    #[inline(always)]
    pub(crate) fn row<K>(&self, it: &Interactions<'_, R, D, K>, i: usize) -> &[Vector<R, D>] {
        let offsets = it.fluid_pairs.offsets();
        &self.grad[offsets[i] as usize..offsets[i + 1] as usize]
    }
}

/// Fills the gradients of rows `lo..hi` into `grad` (their entries), halving the range
/// in parallel down to tasks of [`PARTICLES_PER_TASK`] rows.
fn fill_rows<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    lo: usize,
    hi: usize,
    grad: &mut [Vector<R, D>],
) {
    let offsets = it.fluid_pairs.offsets();
    let base = offsets[lo] as usize;
    if hi - lo <= PARTICLES_PER_TASK {
        for i in lo..hi {
            let row = offsets[i] as usize - base..offsets[i + 1] as usize - base;
            it.fluid_row_gradients(i, &mut grad[row]);
        }
        return;
    }
    let mid = lo + (hi - lo) / 2;
    let (left, right) = grad.split_at_mut(offsets[mid] as usize - base);
    rayon::join(
        || fill_rows(it, lo, mid, left),
        || fill_rows(it, mid, hi, right),
    );
}

/// The pressure acceleration `a_p,i` of the module docs, with the densities `rho` in the
/// denominators and the wall pressures `wall` (one per contributor), divided by
/// `gamma_i`.
pub(crate) fn pressure_acceleration<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    i: usize,
    p: &[R],
    rho: &[R],
    wall: &[R],
    rho0: R,
) -> Vector<R, D> {
    let pi = p[i] / (rho[i] * rho[i]);
    let inv_rho0_2 = R::one() / (rho0 * rho0);
    let mut a = Vector::<R, D>::zeros();
    let m = it.fluid.m;
    for (&j, g) in it.fluid_pairs.neighbors(i).iter().zip(gradients.row(it, i)) {
        let j = j as usize;
        a -= g * (m[j] * (pi + p[j] / (rho[j] * rho[j])));
    }
    it.for_each_boundary_pair(i, |pair| {
        if let Partner::Boundary(k) = pair.partner {
            let coefficient = rho0 * pair.weight * (pi + wall[k as usize] * inv_rho0_2);
            a -= pair.grad_w * coefficient;
        }
    });
    a / it.gamma(i)
}

/// `dt^2 [sum_j m_j (a_i - a_j) . grad W_ij + sum_b Psi_b a_i . grad W_ib]`: the
/// density change the accelerations `a` cause over a step.
pub(crate) fn density_change<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    i: usize,
    a: &[Vector<R, D>],
    rho0: R,
    dt: R,
) -> R {
    let ai = a[i];
    let mut s = R::zero();
    let m = it.fluid.m;
    for (&j, g) in it.fluid_pairs.neighbors(i).iter().zip(gradients.row(it, i)) {
        let j = j as usize;
        s += m[j] * (ai - a[j]).dot(g);
    }
    it.for_each_boundary_pair(i, |pair| {
        s += partner_mass(pair, rho0) * ai.dot(&pair.grad_w)
    });
    dt * dt * s
}

/// Fills `rho` with [`RestWallDensity`] for every particle.
pub(crate) fn fill_rest_wall_density<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    rho: &mut [R],
) {
    let density = RestWallDensity {
        kernel: it.kernel,
        rho0: it.eos.rho0(),
    };
    evaluate(&density, it, rho);
}

/// Fills `a` with [`pressure_acceleration`] for every particle, the wall pressures first
/// extrapolated from `p`.
pub(crate) fn fill_pressure_acceleration<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    p: &[R],
    rho: &[R],
    wall: &mut WallPressure<R>,
    a: &mut [Vector<R, D>],
) {
    let rho0 = it.eos.rho0();
    wall.extrapolate(p);
    let wall = wall.pressures();
    a.par_iter_mut()
        .enumerate()
        .with_min_len(PARTICLES_PER_TASK)
        .for_each(|(i, ai)| *ai = pressure_acceleration(it, gradients, i, p, rho, wall, rho0));
}

/// Fills `predicted` with `rho_adv + density_change(a)`.
pub(crate) fn fill_predicted_density<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    gradients: &FluidGradients<R, D>,
    rho_adv: &[R],
    a: &[Vector<R, D>],
    dt: R,
    predicted: &mut [R],
) {
    let rho0 = it.eos.rho0();
    predicted
        .par_iter_mut()
        .enumerate()
        .with_min_len(PARTICLES_PER_TASK)
        .for_each(|(i, r)| *r = rho_adv[i] + density_change(it, gradients, i, a, rho0, dt));
}

/// The largest step with `v dt + |a| dt^2 / 2 <= C h`: the Courant condition on the
/// distance a particle travels in a step, which stays finite for a fluid at rest under a
/// body force, `dt = 2 C h / (v + sqrt(v^2 + 2 |a| C h))` (infinite when both are zero).
pub fn displacement_step<R: Real>(courant: R, h: R, v_max: R, a_max: R) -> R {
    let reach = courant * h;
    let denominator = v_max + (v_max * v_max + R::of(2.0) * a_max * reach).sqrt();
    if denominator > R::zero() {
        R::of(2.0) * reach / denominator
    } else {
        R::max_value().unwrap_or(R::one())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_displacement_step_reduces_to_both_limits() {
        let (c, h) = (0.4_f64, 0.01);
        assert!((displacement_step(c, h, 2.0, 0.0) - c * h / 2.0).abs() < 1e-15);
        assert!((displacement_step(c, h, 0.0, 9.81) - (2.0 * c * h / 9.81).sqrt()).abs() < 1e-15);
        let dt = displacement_step(c, h, 1.0, 50.0);
        assert!((dt + 25.0 * dt * dt - c * h).abs() < 1e-15, "{dt}");
        assert!(displacement_step(c, h, 0.0, 0.0) > 1e300);
    }

    #[test]
    fn clamped_particles_count_only_compression() {
        let rho = [1001.0_f64, 999.0, 999.0];
        let p = [5.0, 5.0, 0.0];
        let e = DensityErrors::measure(&rho, &p, 1000.0);
        assert!((e.average - 2e-3 / 3.0).abs() < 1e-12, "{e:?}");
        assert!((e.maximum - 1e-3).abs() < 1e-12);
    }

    #[test]
    fn the_average_density_measure_lets_errors_cancel_over_pressurised_particles() {
        // Compressed and expanded pressurised particles cancel; clamped ones do not count,
        // whatever their density; the maximum is the largest compression.
        let rho = [1002.0_f64, 999.0, 1004.0, 990.0];
        let p = [5.0, 5.0, 0.0, 0.0];
        let e = DensityErrors::measure_with(DensityErrorMeasure::AverageDensity, &rho, &p, 1000.0);
        assert!((e.average - 1e-3 / 4.0).abs() < 1e-12, "{e:?}");
        assert!((e.maximum - 4e-3).abs() < 1e-12, "{e:?}");
        let c = DensityErrors::measure(&rho, &p, 1000.0);
        assert!((c.average - 7e-3 / 4.0).abs() < 1e-12, "{c:?}");
        let tolerance = PressureTolerance {
            average: 1e-3,
            maximum: None,
            min_iterations: 1,
            max_iterations: 10,
            measure: DensityErrorMeasure::AverageDensity,
        };
        assert!(tolerance.met(&e));
    }
}

/// The non-pressure rates of the incompressible schemes, the viscous term alone:
/// `dv_i/dt = sum_j viscous_ij / gamma_i`, no density rate.
#[derive(Clone, Copy, Debug)]
pub struct ViscousAcceleration<V> {
    /// The viscous term.
    pub viscosity: V,
}

impl<R: Real, const D: usize, V: PairViscosity<R, D>> PairEquation<R, D>
    for ViscousAcceleration<V>
{
    type Own<L: Lane<R>> = ([L; D], L, L);
    type Sum<L: Lane<R>> = ([L; D], V::Sums<L>);
    type Output = Rates<R, D>;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> ([L; D], L, L) {
        (i.v, i.rho, i.c)
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(
        &self,
        (v, rho, c): &([L; D], L, L),
        pair: &LanePair<L, D>,
    ) -> Self::Sum<L> {
        self.viscosity.pair(pair, v, *rho, *c)
    }

    #[inline(always)]
    fn finish<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
        (a, sums): Self::Sum<R>,
    ) -> Rates<R, D> {
        Rates {
            acceleration: self.viscosity.finish(Vector::<R, D>::from(a), &sums) / it.gamma(i),
            density_rate: R::zero(),
        }
    }
}

/// [`ViscousAcceleration`] for every particle into `out` (zero without a viscous term).
pub(crate) fn non_pressure_rates<R: Real, const D: usize, K: Kernel<R, D>>(
    viscosity: &Viscosity<R>,
    it: &Interactions<'_, R, D, K>,
    out: &mut [Rates<R, D>],
) {
    if matches!(viscosity, Viscosity::None) {
        out.fill(Rates::zero());
        return;
    }
    viscosity.dispatch(it.closes_wall_shear(), NonPressure { it, out });
}

struct NonPressure<'i, 'a, 'o, R: Real, const D: usize, K> {
    it: &'i Interactions<'a, R, D, K>,
    out: &'o mut [Rates<R, D>],
}

impl<R: Real, const D: usize, K: Kernel<R, D>> WithPairViscosity<R, D>
    for NonPressure<'_, '_, '_, R, D, K>
{
    type Output = ();
    fn with<V: PairViscosity<R, D>>(self, viscosity: V) {
        evaluate(&ViscousAcceleration { viscosity }, self.it, self.out);
    }
}
