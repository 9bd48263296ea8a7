//! delta-SPH (Antuono, Colagrossi, Marrone & Molteni 2010, "Free-surface flows solved by
//! means of SPH schemes with numerical diffusive terms", Comput. Phys. Commun. 181, 532-549;
//! Marrone, Antuono, Colagrossi, Colicchio, Le Touzé & Graziani 2011, "delta-SPH model for
//! simulating violent impact flows", Comput. Methods Appl. Mech. Engrg. 200, 1526-1542).
//!
//! With `r_ji = x_j - x_i`, `V_j = m_j / rho_j`, `c0` the reference sound speed:
//!
//! ```text
//! drho_i/dt = -rho_i sum_j (v_j - v_i) . grad_i W_ij V_j + delta h c0 sum_j psi_ij . grad_i W_ij V_j
//! psi_ij    = 2 (rho_j - rho_i) r_ji / |r_ji|^2 - (<grad rho>^L_i + <grad rho>^L_j)
//! <grad rho>^L_i = sum_j (rho_j - rho_i) L_i grad_i W_ij V_j      (renormalised gradient)
//! dv_i/dt   = -1 / rho_i sum_j (p_i + p_j) grad_i W_ij V_j
//!             + alpha h c0 rho0 / rho_i sum_j pi_ij grad_i W_ij V_j + g,
//! pi_ij     = (v_j - v_i) . r_ji / |r_ji|^2
//! ```
//!
//! `delta = 0.1` (Antuono et al. 2010); `alpha` is the artificial viscosity of Marrone et
//! al. 2011 (0 gives the inviscid scheme). With per-particle smoothing lengths `h` is taken
//! inside the sums as the pair's `h_ij = (h_i + h_j) / 2`, which keeps the viscous pair
//! force antisymmetric (the papers use one `h`). The density gradients are computed in
//! [`Formulation::pre_pass`] with the correction matrix `L_i` of every particle; where `L_i`
//! does not exist (a particle with too few neighbours) the uncorrected gradient is used.

use rayon::prelude::*;
use sph_core::operators::{Interactions, LANES, Pair, Partner, correction_from_moments};
use sph_core::parallel::PARTICLES_PER_TASK;
use sph_core::{Kernel, Matrix, Real, Vector};

use crate::Error;
use crate::formulation::{DensityEvolution, Formulation, Rates, on_widest_simd};

/// The delta-SPH scheme of Antuono et al. (2010) with the momentum equation of Marrone et
/// al. (2011).
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaSph<R: Real, const D: usize> {
    delta: R,
    alpha: R,
    density_gradient: Vec<Vector<R, D>>,
}

impl<R: Real, const D: usize> DeltaSph<R, D> {
    /// delta-SPH with the papers' `delta = 0.1` and artificial viscosity `alpha`.
    pub fn new(alpha: R) -> Result<Self, Error> {
        Self::with_delta(R::of(0.1), alpha)
    }

    /// delta-SPH with an explicit diffusion coefficient.
    pub fn with_delta(delta: R, alpha: R) -> Result<Self, Error> {
        for (name, value) in [("delta", delta), ("alpha", alpha)] {
            if !(value.finite() && value >= R::zero()) {
                return Err(Error::Parameter {
                    name,
                    value: value.to_f64(),
                    expected: "finite and non-negative",
                });
            }
        }
        Ok(DeltaSph {
            delta,
            alpha,
            density_gradient: Vec::new(),
        })
    }

    /// The diffusion coefficient `delta`.
    pub fn delta(&self) -> R {
        self.delta
    }

    /// The renormalised density gradients of the last evaluation.
    pub fn density_gradients(&self) -> &[Vector<R, D>] {
        &self.density_gradient
    }
}

impl<R: Real, const D: usize> Formulation<R, D> for DeltaSph<R, D> {
    fn name(&self) -> &'static str {
        "delta-SPH"
    }

    fn density_evolution(&self) -> DensityEvolution {
        DensityEvolution::Continuity
    }

    fn kinematic_viscosity(&self, _rho0: R, h: R, c0: R) -> Option<R> {
        // Marrone et al. 2011: nu = alpha h c0 / (2 (D + 2)) for this form.
        (self.alpha > R::zero()).then(|| self.alpha * h * c0 / R::of(2.0 * (D as f64 + 2.0)))
    }

    fn pre_pass<K: Kernel<R, D>>(&mut self, it: &Interactions<'_, R, D, K>) {
        self.density_gradient
            .resize(it.len(), Vector::<R, D>::zeros());
        self.density_gradient
            .par_chunks_mut(LANES)
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK / LANES)
            .for_each(|(c, out)| {
                if it.has_clusters() {
                    on_widest_simd(ClusterDensityGradient { it, c, out });
                    return;
                }
                for (l, g) in out.iter_mut().enumerate() {
                    let i = c * LANES + l;
                    *g = if it.has_pair_lanes() {
                        on_widest_simd(LaneDensityGradient { it, i })
                    } else {
                        pairwise_density_gradient(it, i)
                    };
                }
            });
    }

    /// The rates of a cluster in lanes, one lane per particle
    /// ([`Interactions::cluster_partners`]) where cluster lists are given, else particle
    /// by particle; the same bits either way.
    #[inline]
    fn cluster_rates<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        c: usize,
        out: &mut [Rates<R, D>],
    ) {
        if it.has_clusters() {
            on_widest_simd(ClusterRates {
                delta_sph: self,
                it,
                c,
                out,
            });
            return;
        }
        for (l, rates) in out.iter_mut().enumerate() {
            *rates = Formulation::<R, D>::rates(self, it, c * LANES + l);
        }
    }

    /// Yes: the pre-pass and the rates run in cluster lanes.
    fn uses_cluster_lists(&self) -> bool {
        true
    }

    /// The rates from the pair loop in lanes ([`Interactions::pair_lanes`]) where the
    /// partners are particles, else from [`DeltaSph::pairwise_rates`]; the same bits
    /// either way.
    #[inline]
    fn rates<K: Kernel<R, D>>(&self, it: &Interactions<'_, R, D, K>, i: usize) -> Rates<R, D> {
        if it.has_pair_lanes() {
            return on_widest_simd(LaneRates {
                delta_sph: self,
                it,
                i,
            });
        }
        self.pairwise_rates(it, i)
    }
}

impl<R: Real, const D: usize> DeltaSph<R, D> {
    /// The rates of particle `i` from its partners one pair at a time
    /// ([`Interactions::for_each_pair`]): the reference that the lanes of
    /// [`Formulation::rates`] reproduce to the bit, and the path for surface contributors.
    /// Needs the density gradients of this evaluation's [`Formulation::pre_pass`].
    #[inline]
    pub fn pairwise_rates<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
    ) -> Rates<R, D> {
        let f = &it.fluid;
        let (vi, rho_i, pi) = (f.v[i], f.rho[i], f.p[i]);
        let gi = self.density_gradient[i];
        let two = R::of(2.0);
        let mut div = R::zero();
        let mut diffusion = R::zero();
        let mut pressure = Vector::<R, D>::zeros();
        let mut viscous = Vector::<R, D>::zeros();
        it.for_each_pair(i, |pair| {
            let vg = pair.volume_gradient();
            let v_ji = pair.v - vi;
            div += v_ji.dot(&vg);
            pressure += vg * (pi + pair.p);
            let r2 = pair.r * pair.r;
            if r2 > R::zero() {
                // r_ji = -r_ij. A boundary contributor has no gradient of its own: it
                // takes i's, which is the mirror-consistent choice for particle walls.
                let gj = match pair.partner {
                    sph_core::operators::Partner::Fluid(j) => self.density_gradient[j as usize],
                    sph_core::operators::Partner::Boundary(_) => gi,
                };
                let psi = -pair.r_ij * (two * (pair.rho - rho_i) / r2) - (gi + gj);
                // h enters per pair as the symmetric h_ij: with per-particle smoothing
                // lengths a factor h_i outside the sum would break the antisymmetry of the
                // viscous pair force (and momentum conservation).
                diffusion += psi.dot(&vg) * pair.h;
                let v_ji_viscous = pair.v_viscous - vi;
                viscous += vg * (pair.h * v_ji_viscous.dot(&-pair.r_ij) / r2);
            }
        });
        self.combine(
            it,
            i,
            PairSums {
                div,
                diffusion,
                pressure,
                viscous,
            },
        )
    }

    /// The rates of particle `i` from its four pair sums.
    #[inline(always)]
    fn combine<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
        sums: PairSums<R, D>,
    ) -> Rates<R, D> {
        let (rho_i, c0, rho0) = (it.fluid.rho[i], it.eos.c0(), it.eos.rho0());
        let acceleration = it.renormalise(
            i,
            -sums.pressure / rho_i + sums.viscous * (self.alpha * c0 * rho0 / rho_i),
        );
        Rates {
            acceleration,
            density_rate: (-rho_i * sums.div + self.delta * c0 * sums.diffusion) / it.gamma(i),
        }
    }
}

/// `<grad rho>^L_i` from [`Interactions::correction_matrix`] and
/// [`Interactions::renormalised_gradient`], two passes over the pairs: the reference that
/// [`LaneDensityGradient`] reproduces to the bit in one pass, and the path for surface
/// contributors.
fn pairwise_density_gradient<R: Real, const D: usize, K: Kernel<R, D>>(
    it: &Interactions<'_, R, D, K>,
    i: usize,
) -> Vector<R, D> {
    let rho_i = it.fluid.rho[i];
    let correction = it.correction_matrix(i);
    it.renormalised_gradient(i, &correction, rho_i, |pair| pair.rho)
}

/// `<grad rho>^L_i` with the moment matrix and the gradient sum of
/// [`pairwise_density_gradient`] summed in one pass over the pairs in lanes: the same
/// terms, each sum in row order, so the same bits.
struct LaneDensityGradient<'a, 'b, R: Real, const D: usize, K> {
    it: &'a Interactions<'b, R, D, K>,
    i: usize,
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd
    for LaneDensityGradient<'_, '_, R, D, K>
{
    type Output = Vector<R, D>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vector<R, D> {
        let (it, i) = (self.it, self.i);
        let rho_i = it.fluid.rho[i];
        let mut moment = Matrix::<R, D>::zeros();
        let mut sum = Vector::<R, D>::zeros();
        let mut blocks = it.pair_lanes(i);
        while let Some(lanes) = blocks.next_block() {
            let mut t_moment = [[[R::zero(); LANES]; D]; D];
            let mut t_sum = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let pair = lanes.pair(l);
                let active = lanes.active[l];
                // The terms of `moment_matrix` and `renormalised_gradient`.
                let m = pair.r_ij * pair.volume_gradient().transpose();
                let g = pair.volume_gradient() * (pair.rho - rho_i);
                for r in 0..D {
                    for c in 0..D {
                        t_moment[r][c][l] = if active { m[(r, c)] } else { R::zero() };
                    }
                    t_sum[r][l] = if active { g[r] } else { R::zero() };
                }
            }
            for l in 0..LANES {
                for r in 0..D {
                    for c in 0..D {
                        moment[(r, c)] -= t_moment[r][c][l];
                    }
                    sum[r] += t_sum[r][l];
                }
            }
        }
        correction_from_moments(&moment).tr_mul(&sum)
    }
}

/// The four pair sums of one particle's delta-SPH rates.
#[derive(Clone, Copy, Debug)]
struct PairSums<R: Real, const D: usize> {
    /// `sum_j (v_j - v_i) . grad_i W_ij V_j`.
    div: R,
    /// `sum_j h_ij psi_ij . grad_i W_ij V_j`.
    diffusion: R,
    /// `sum_j (p_i + p_j) grad_i W_ij V_j`.
    pressure: Vector<R, D>,
    /// `sum_j h_ij pi_ij grad_i W_ij V_j`.
    viscous: Vector<R, D>,
}

/// What a lane's pair terms read of particle `i`.
#[derive(Clone, Copy, Debug)]
struct Own<R: Real, const D: usize> {
    v: Vector<R, D>,
    rho: R,
    p: R,
    density_gradient: Vector<R, D>,
}

/// One lane's terms of the four sums of [`DeltaSph::pairwise_rates`] (where the comments
/// are), partner density gradient `g_j`: `+0` where the lane is inactive, and for the
/// diffusive and viscous terms also where `r = 0`.
#[inline(always)]
fn lane_terms<R: Real, const D: usize>(
    pair: &Pair<R, D>,
    active: bool,
    own: &Own<R, D>,
    g_j: &Vector<R, D>,
) -> PairSums<R, D> {
    let two = R::of(2.0);
    let vg = pair.volume_gradient();
    let d = (pair.v - own.v).dot(&vg);
    let p = vg * (own.p + pair.p);
    let r2 = pair.r * pair.r;
    let psi = -pair.r_ij * (two * (pair.rho - own.rho) / r2) - (own.density_gradient + g_j);
    let diff = psi.dot(&vg) * pair.h;
    let visc = vg * (pair.h * (pair.v_viscous - own.v).dot(&-pair.r_ij) / r2);
    let apart = active && r2 > R::zero();
    PairSums {
        div: if active { d } else { R::zero() },
        diffusion: if apart { diff } else { R::zero() },
        pressure: Vector::<R, D>::from_fn(|k, _| if active { p[k] } else { R::zero() }),
        viscous: Vector::<R, D>::from_fn(|k, _| if apart { visc[k] } else { R::zero() }),
    }
}

/// The rates of particle `i` from its partners in lanes: the terms of
/// [`DeltaSph::pairwise_rates`] for [`LANES`] partners at once, summed in row order, so
/// the same bits.
struct LaneRates<'a, 'b, R: Real, const D: usize, K> {
    delta_sph: &'a DeltaSph<R, D>,
    it: &'a Interactions<'b, R, D, K>,
    i: usize,
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd for LaneRates<'_, '_, R, D, K> {
    type Output = Rates<R, D>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Rates<R, D> {
        let (it, i, gradients) = (self.it, self.i, &self.delta_sph.density_gradient);
        let f = &it.fluid;
        let (vi, rho_i, pi) = (f.v[i], f.rho[i], f.p[i]);
        let gi = gradients[i];
        let mut div = R::zero();
        let mut diffusion = R::zero();
        let mut pressure = Vector::<R, D>::zeros();
        let mut viscous = Vector::<R, D>::zeros();
        let mut blocks = it.pair_lanes(i);
        while let Some(lanes) = blocks.next_block() {
            // The partners' density gradients: indexed loads, kept out of the vector loop.
            let mut gj = [[R::zero(); LANES]; D];
            for (l, partner) in lanes.partner.iter().enumerate() {
                let g = match *partner {
                    Partner::Fluid(j) => gradients[j as usize],
                    Partner::Boundary(_) => gi,
                };
                for k in 0..D {
                    gj[k][l] = g[k];
                }
            }
            let mut t_div = [R::zero(); LANES];
            let mut t_diffusion = [R::zero(); LANES];
            let mut t_pressure = [[R::zero(); LANES]; D];
            let mut t_viscous = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let g_j = Vector::<R, D>::from_fn(|k, _| gj[k][l]);
                let own = Own {
                    v: vi,
                    rho: rho_i,
                    p: pi,
                    density_gradient: gi,
                };
                let t = lane_terms(&lanes.pair(l), lanes.active[l], &own, &g_j);
                t_div[l] = t.div;
                t_diffusion[l] = t.diffusion;
                for k in 0..D {
                    t_pressure[k][l] = t.pressure[k];
                    t_viscous[k][l] = t.viscous[k];
                }
            }
            for l in 0..LANES {
                div += t_div[l];
                diffusion += t_diffusion[l];
                for k in 0..D {
                    pressure[k] += t_pressure[k][l];
                    viscous[k] += t_viscous[k][l];
                }
            }
        }
        self.delta_sph.combine(
            it,
            i,
            PairSums {
                div,
                diffusion,
                pressure,
                viscous,
            },
        )
    }
}

/// `<grad rho>^L_i` of the [`LANES`] particles of cluster `c`, one per lane
/// ([`Interactions::cluster_partners`]): the terms of [`LaneDensityGradient`], each lane's
/// sums in its own row order, so the same bits.
struct ClusterDensityGradient<'a, 'b, 'o, R: Real, const D: usize, K> {
    it: &'a Interactions<'b, R, D, K>,
    c: usize,
    out: &'o mut [Vector<R, D>],
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd
    for ClusterDensityGradient<'_, '_, '_, R, D, K>
{
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let it = self.it;
        let mut partners = it.cluster_partners(self.c);
        let own = *partners.particles();
        let mut moment = [[[R::zero(); LANES]; D]; D];
        let mut sum = [[R::zero(); LANES]; D];
        while let Some(lanes) = partners.next_partner() {
            let mut t_moment = [[[R::zero(); LANES]; D]; D];
            let mut t_sum = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let pair = lanes.pair(l);
                let active = lanes.active[l];
                let m = pair.r_ij * pair.volume_gradient().transpose();
                let g = pair.volume_gradient() * (pair.rho - own.rho[l]);
                for r in 0..D {
                    for c in 0..D {
                        t_moment[r][c][l] = if active { m[(r, c)] } else { R::zero() };
                    }
                    t_sum[r][l] = if active { g[r] } else { R::zero() };
                }
            }
            for l in 0..LANES {
                for r in 0..D {
                    for c in 0..D {
                        moment[r][c][l] -= t_moment[r][c][l];
                    }
                    sum[r][l] += t_sum[r][l];
                }
            }
        }
        for (l, g) in self.out.iter_mut().enumerate().take(own.count) {
            let m = Matrix::<R, D>::from_fn(|r, c| moment[r][c][l]);
            let s = Vector::<R, D>::from_fn(|r, _| sum[r][l]);
            *g = correction_from_moments(&m).tr_mul(&s);
        }
    }
}

/// The rates of the [`LANES`] particles of cluster `c`, one per lane
/// ([`Interactions::cluster_partners`]): the terms of [`DeltaSph::pairwise_rates`], each
/// lane's sums in its own row order, so the same bits.
struct ClusterRates<'a, 'b, 'o, R: Real, const D: usize, K> {
    delta_sph: &'a DeltaSph<R, D>,
    it: &'a Interactions<'b, R, D, K>,
    c: usize,
    out: &'o mut [Rates<R, D>],
}

impl<R: Real, const D: usize, K: Kernel<R, D>> pulp::WithSimd
    for ClusterRates<'_, '_, '_, R, D, K>
{
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let (it, gradients) = (self.it, &self.delta_sph.density_gradient);
        let mut partners = it.cluster_partners(self.c);
        let own = *partners.particles();
        let first = own.first;
        let at = |l: usize| if l < own.count { first + l } else { first };
        // Plain loops, not `array::from_fn`: where the compiler leaves `from_fn` out of
        // line, the lane function calls it for every partner and runs at about half speed
        // (timings in docs/2026-12-23-benchmarks-history.md).
        let mut gi = [[R::zero(); LANES]; D];
        for (l, g) in (0..LANES).map(|l| (l, gradients[at(l)])) {
            for k in 0..D {
                gi[k][l] = g[k];
            }
        }
        let mut div = [R::zero(); LANES];
        let mut diffusion = [R::zero(); LANES];
        let mut pressure = [[R::zero(); LANES]; D];
        let mut viscous = [[R::zero(); LANES]; D];
        while let Some(lanes) = partners.next_partner() {
            // The partner's density gradient: its own, or, for a boundary contributor,
            // each particle's.
            let fluid_gradient = match lanes.partner {
                Partner::Fluid(j) => Some(gradients[j as usize]),
                Partner::Boundary(_) => None,
            };
            let mut t_div = [R::zero(); LANES];
            let mut t_diffusion = [R::zero(); LANES];
            let mut t_pressure = [[R::zero(); LANES]; D];
            let mut t_viscous = [[R::zero(); LANES]; D];
            for l in 0..LANES {
                let gi_l = Vector::<R, D>::from_fn(|k, _| gi[k][l]);
                let g_j = fluid_gradient.unwrap_or(gi_l);
                let lane = Own {
                    v: own.v(l),
                    rho: own.rho[l],
                    p: own.p[l],
                    density_gradient: gi_l,
                };
                let t = lane_terms(&lanes.pair(l), lanes.active[l], &lane, &g_j);
                t_div[l] = t.div;
                t_diffusion[l] = t.diffusion;
                for k in 0..D {
                    t_pressure[k][l] = t.pressure[k];
                    t_viscous[k][l] = t.viscous[k];
                }
            }
            for l in 0..LANES {
                div[l] += t_div[l];
                diffusion[l] += t_diffusion[l];
                for k in 0..D {
                    pressure[k][l] += t_pressure[k][l];
                    viscous[k][l] += t_viscous[k][l];
                }
            }
        }
        for (l, rates) in self.out.iter_mut().enumerate().take(own.count) {
            *rates = self.delta_sph.combine(
                it,
                first + l,
                PairSums {
                    div: div[l],
                    diffusion: diffusion[l],
                    pressure: Vector::<R, D>::from_fn(|k, _| pressure[k][l]),
                    viscous: Vector::<R, D>::from_fn(|k, _| viscous[k][l]),
                },
            );
        }
    }
}
