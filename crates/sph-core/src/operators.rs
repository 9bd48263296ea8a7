//! The discrete-operator layer: SPH sums over fluid neighbours and boundary contributors,
//! written once and shared by every formulation.
//!
//! [`Interactions`] bundles what a sum over the partners of particle `i` needs (kernel,
//! domain, fluid fields, CSR lists, boundary contributors, `gamma_i`) and walks them with
//! [`Interactions::for_each_pair`], which hands each partner to the caller as a [`Pair`]:
//! fluid neighbours first, then boundary contributors, with the same fields. A pair's
//! vector weight is `weight * grad_w` (`V_j grad_i W_ij` for particles, `S_b W_ib n_b` for
//! wall elements, see [`crate::boundary`]) and its mass weight `mass * grad_w`; every
//! operator below is written in those weights only, so it works on both kinds of partner.
//!
//! With `r_ij = x_i - x_j`, `v_ij = v_i - v_j`, `V_j = m_j / rho_j`, `gamma_i` the
//! boundary renormalisation (1 without a boundary integral):
//!
//! ```text
//! summation density       rho_i   = (m_i W_ii + sum_j m_j W_ij) / gamma_i
//! divergence              D_i{v}  = -1 / (gamma_i rho_i) sum_j m_j v_ij . grad W_ij
//! symmetric gradient      G_i{A}  = rho_i / gamma_i sum_j m_j (A_i / rho_i^2 + A_j / rho_j^2) grad W_ij
//! difference gradient     G-_i{A} = 1 / gamma_i sum_j V_j (A_j - A_i) grad W_ij
//! correction matrix       L_i     = (sum_j V_j (x_j - x_i) (x) grad W_ij)^-1
//! renormalised gradient   GL_i{A} = L_i^T sum_j V_j (A_j - A_i) grad W_ij
//! Morris viscous term     a_i     = sum_j m_j (mu_i + mu_j) (r_ij . grad W_ij)
//!                                   / (rho_i rho_j (r_ij^2 + eta^2)) v_ij
//! artificial viscosity    a_i     = -sum_j m_j Pi_ij grad W_ij
//! ```
//!
//! The symmetric gradient and the divergence are skew-adjoint,
//! `sum_i V_i v_i . G_i{p} = -sum_i V_i p_i D_i{v}`, which is what makes the pressure
//! work of a WCSPH step equal the change of internal energy; the renormalised gradient
//! (Randles & Libersky 1996; Bonet & Lok 1999) is exact for linear fields. References:
//! Monaghan (1992, 1994, 2005); Morris, Fox & Zhu (1997); Monaghan & Gingold (1983).

use std::sync::LazyLock;

use crate::boundary::{ContributorKind, Contributors, SurfaceClosure};
use crate::{
    Domain, EquationOfState, Error, Field, Kernel, Matrix, NeighborList, Particles, Real,
    SmoothingLength, Vector, try_inverse,
};

/// How far [`TangentialRenormalisation::ParticleMoment`](crate::boundary::TangentialRenormalisation::ParticleMoment)
/// may move the tangential normaliser from `gamma_i`, as a fraction of it. The lattice
/// errors it corrects are a few per cent; a larger difference means a free surface or a
/// disordered support, where moment corrections amplify the pressure force.
pub const TANGENTIAL_BAND: f64 = 0.05;

/// The fluid fields the operators read, one entry per particle.
#[derive(Clone, Copy, Debug)]
pub struct FluidFields<'a, R: Real, const D: usize> {
    /// Positions.
    pub x: &'a [Vector<R, D>],
    /// Velocities.
    pub v: &'a [Vector<R, D>],
    /// Masses.
    pub m: &'a [R],
    /// Densities.
    pub rho: &'a [R],
    /// Pressures.
    pub p: &'a [R],
    /// Volumes `m / rho` (kept by the caller so no pair divides).
    pub volume: &'a [R],
    /// Local sound speeds `c(rho)` (likewise precomputed).
    pub c: &'a [R],
    /// Smoothing lengths.
    pub h: &'a SmoothingLength<R>,
}

impl<'a, R: Real, const D: usize> FluidFields<'a, R, D> {
    /// The fields of `particles`, with the volumes `V_i = m_i / rho_i` and the sound speeds
    /// `c_i = c(rho_i)` that the caller keeps (so no pair divides or evaluates the equation
    /// of state): `particles.volumes()` and [`EquationOfState::sound_speed`] give them.
    /// An error if either has other than one entry per particle.
    pub fn new(particles: &'a Particles<R, D>, volume: &'a [R], c: &'a [R]) -> Result<Self, Error> {
        for (field, len) in [(Field::Volume, volume.len()), (Field::SoundSpeed, c.len())] {
            if len != particles.len() {
                return Err(Error::LengthMismatch {
                    field,
                    expected: particles.len(),
                    found: len,
                });
            }
        }
        Ok(FluidFields {
            x: particles.x(),
            v: particles.v(),
            m: particles.m(),
            rho: particles.rho(),
            p: particles.p(),
            volume,
            c,
            h: particles.smoothing_length(),
        })
    }
}

/// Where a pair's partner comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Partner {
    /// Fluid particle `j`.
    Fluid(u32),
    /// Boundary contributor `b`.
    Boundary(u32),
}

/// One partner `j` of particle `i` in a pair sum.
#[derive(Clone, Copy, Debug)]
pub struct Pair<R: Real, const D: usize> {
    /// Who the partner is.
    pub partner: Partner,
    /// How it is weighted: [`ContributorKind::Volume`] for fluid neighbours and particle
    /// walls, [`ContributorKind::Surface`] for wall elements.
    pub kind: ContributorKind,
    /// `r_ij = x_i - x_j` (minimum image on periodic axes).
    pub r_ij: Vector<R, D>,
    /// `|r_ij|`.
    pub r: R,
    /// The pair's smoothing length (`(h_i + h_j) / 2`, or `h_i` for boundary partners).
    pub h: R,
    /// `W_ij` (0 for surface contributors).
    pub w: R,
    /// `grad_i W_ij`, or `W_ib n_b` for a surface contributor (plus the lattice term of
    /// [`SurfaceClosure::LatticeCorrected`]).
    pub grad_w: Vector<R, D>,
    /// `V_j` (or `S_b` for a surface contributor).
    pub weight: R,
    /// `m_j` (`rho_b V_b` or `rho_b S_b` for contributors).
    pub mass: R,
    /// The partner's velocity (kinematic terms: continuity, Riemann problems).
    pub v: Vector<R, D>,
    /// The partner's velocity in viscous terms: `v` for fluid partners, a wall model's
    /// no-slip velocity for boundary partners.
    pub v_viscous: Vector<R, D>,
    /// The partner's density.
    pub rho: R,
    /// The partner's pressure.
    pub p: R,
    /// The partner's sound speed.
    pub c: R,
}

impl<R: Real, const D: usize> Pair<R, D> {
    /// The volume-weighted kernel gradient `V_j grad W_ij` (or `S_b W_ib n_b`).
    #[inline(always)]
    pub fn volume_gradient(&self) -> Vector<R, D> {
        self.grad_w * self.weight
    }

    /// The mass-weighted kernel gradient `m_j grad W_ij`.
    #[inline(always)]
    pub fn mass_gradient(&self) -> Vector<R, D> {
        self.grad_w * self.mass
    }

    /// The unit direction from `i` towards the partner along which the pair interacts:
    /// `-r_ij / r` for particles, the wall normal `n_b` for a surface contributor (not the
    /// direction to its quadrature point); `None` where it is undefined (`r = 0`, or a
    /// surface point beyond the support).
    #[inline(always)]
    pub fn direction(&self) -> Option<Vector<R, D>> {
        match self.kind {
            ContributorKind::Volume => (self.r > R::zero()).then(|| -self.r_ij / self.r),
            ContributorKind::Surface => {
                let g = self.grad_w.norm();
                (g > R::zero()).then(|| self.grad_w / g)
            }
        }
    }
}

/// The cluster lists of the cluster lanes ([`crate::equation`]): row `c` of each is the
/// ascending union of the rows of the cluster of fluid particles
/// `c N .. (c + 1) N`, `N` = `size`
/// ([`NeighborList::block_unions_into`]), for the fluid list and the boundary list.
#[derive(Clone, Copy, Debug)]
pub struct ClusterLists<'a> {
    /// The particles per cluster, `N` ([`crate::lane::vector_lanes`] on the CPU that runs the
    /// cluster lanes).
    pub size: usize,
    /// The union of the clusters' fluid rows.
    pub fluid: &'a NeighborList,
    /// The union of the clusters' boundary rows (may be empty when there are no
    /// contributors).
    pub boundary: &'a NeighborList,
}

/// What the boundary pairs of one fluid particle share.
#[derive(Clone, Copy, Debug)]
struct WallPairSetup<R> {
    /// The particle's pressure.
    p_i: R,
    /// The squared lattice spacing of [`SurfaceClosure::LatticeCorrected`], if that closure.
    lattice_dx2: Option<R>,
}

/// Everything a pair sum over the partners of a fluid particle needs.
#[derive(Clone, Copy, Debug)]
pub struct Interactions<'a, R: Real, const D: usize, K> {
    /// The kernel.
    pub kernel: K,
    /// The domain (for minimum-image separations).
    pub domain: &'a Domain<R, D>,
    /// The equation of state (sound speed of boundary contributors).
    pub eos: &'a EquationOfState<R>,
    /// The fluid.
    pub fluid: FluidFields<'a, R, D>,
    /// Row `i`: the fluid neighbours of particle `i` (it may include `i`; it is skipped).
    pub fluid_pairs: &'a NeighborList,
    /// The boundary contributors.
    pub boundary: Contributors<'a, R, D>,
    /// Row `i`: the contributors near particle `i` (may be empty when there are none).
    pub boundary_pairs: &'a NeighborList,
    /// `gamma_i` per fluid particle, or `None` for 1.
    pub gamma: Option<&'a [R]>,
    /// `r_c^2`, the square of the kernel's support radius at the largest smoothing length:
    /// partners with `r_ij . r_ij > r_c^2` ([`squared_norm`]) are skipped. Lists built at
    /// `r_c` hold no such partner; lists built with a Verlet skin (a larger radius, reused
    /// over several steps) do, and skipping them gives the same partners, in the same
    /// ascending order, so the same sums to the bit.
    pub cutoff_squared: R,
    /// The contributors' sound speeds `c(rho_b)`, one per contributor, or empty to have
    /// each pair evaluate the equation of state.
    pub boundary_c: &'a [R],
    /// The cluster lists of the cluster lanes ([`crate::equation`]), built from
    /// `fluid_pairs` and `boundary_pairs`, or `None`.
    pub clusters: Option<ClusterLists<'a>>,
}

/// The boundary list of fluid-only interactions: never read, since there are no
/// contributors.
static NO_CONTRIBUTORS: LazyLock<NeighborList> = LazyLock::new(NeighborList::new);

impl<'a, R: Real, const D: usize, K: Kernel<R, D>> Interactions<'a, R, D, K> {
    /// The operators over fluid particles alone: no boundary contributors, `gamma_i = 1`,
    /// cut off at the kernel's support at the largest smoothing length,
    /// `r_c^2 = (kappa h_max)^2` ([`Kernel::support_radius`]). `fluid_pairs` holds row `i`
    /// for every particle (built at `r_c` or beyond; partners beyond `r_c` are skipped).
    /// `eos` gives `rho0` and `c0` to the formulations that read them. An error if the
    /// list's rows do not match the particles.
    pub fn fluid_only(
        kernel: K,
        domain: &'a Domain<R, D>,
        eos: &'a EquationOfState<R>,
        fluid: FluidFields<'a, R, D>,
        fluid_pairs: &'a NeighborList,
    ) -> Result<Self, Error> {
        if fluid_pairs.len() != fluid.x.len() {
            return Err(Error::LengthMismatch {
                field: Field::NeighborRows,
                expected: fluid.x.len(),
                found: fluid_pairs.len(),
            });
        }
        let cutoff = kernel.support_radius(fluid.h.max());
        Ok(Interactions {
            kernel,
            domain,
            eos,
            fluid,
            fluid_pairs,
            boundary: Contributors::none(),
            boundary_pairs: &NO_CONTRIBUTORS,
            gamma: None,
            cutoff_squared: cutoff * cutoff,
            boundary_c: &[],
            clusters: None,
        })
    }

    /// The number of fluid particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.fluid.x.len()
    }

    /// Whether there are no fluid particles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.fluid.x.is_empty()
    }

    /// The smoothing length of fluid particle `i`.
    #[inline(always)]
    pub fn h(&self, i: usize) -> R {
        self.fluid.h.at(i)
    }

    /// `gamma_i` (1 without a renormalising boundary).
    #[inline(always)]
    pub fn gamma(&self, i: usize) -> R {
        self.gamma.map_or(R::one(), |g| g[i])
    }

    /// A gradient sum `g` of particle `i` divided by the boundary renormalisation:
    /// `g / gamma_i`, or, beside walls with
    /// [`TangentialRenormalisation::ParticleMoment`](crate::boundary::TangentialRenormalisation::ParticleMoment),
    /// the normal part (along `grad gamma_i`) divided by `gamma_i` as Ferrand et al.
    /// (2013) do and the tangential part by the particles' mean tangential moment. The
    /// weakly compressible formulations divide their momentum sums by this.
    pub fn renormalise(&self, i: usize, g: Vector<R, D>) -> Vector<R, D> {
        let gamma = self.gamma(i);
        if self.boundary.kind != ContributorKind::Surface
            || self.boundary.tangential
                != crate::boundary::TangentialRenormalisation::ParticleMoment
        {
            return g / gamma;
        }
        // w_i = min(1, 4 (1 - gamma_i)): 0 where no wall is within the support. A line
        // (D = 1) has no direction along a wall.
        let blend = (R::of(4.0) * (R::one() - gamma)).min(R::one());
        if blend <= R::zero() || D < 2 {
            return g / gamma;
        }
        // B_i with the walls' part, sum_s S_s (x_s - x_i) (x) W_is n_s: at a corner the
        // walls close the tangential moment too, and with it B_i = gamma_i I in the
        // continuum. sum_s S_s W_is n_s points along -grad gamma_i (only its direction is
        // used).
        let mut wall = Vector::<R, D>::zeros();
        self.for_each_boundary_pair(i, |pair| wall += pair.volume_gradient());
        let length = wall.norm();
        if length <= R::zero() {
            return g / gamma;
        }
        let n = wall / length;
        let moment = self.moment_matrix(i);
        // The mean tangential moment t . B_i t over the tangent plane, trace(P B P) / (D - 1).
        let mut tangential = R::zero();
        for k in 0..D {
            tangential += moment[(k, k)];
        }
        tangential = (tangential - n.dot(&(moment * n))) / R::of((D - 1) as f64);
        let band = R::of(TANGENTIAL_BAND);
        let s = (tangential * blend + gamma * (R::one() - blend))
            .max(gamma * (R::one() - band))
            .min(gamma * (R::one() + band));
        let normal = n * n.dot(&g);
        normal / gamma + (g - normal) / s
    }

    /// Calls `visit` for every partner of fluid particle `i` except `i` itself: its fluid
    /// neighbours in list order, then its boundary contributors.
    ///
    /// One loop over both lists with one call of `visit`: with a call in each of two loops
    /// the compiler keeps a formulation's pair body out of line, builds each `Pair` in
    /// memory and calls it per pair.
    #[inline(always)]
    pub fn for_each_pair<F: FnMut(&Pair<R, D>)>(&self, i: usize, mut visit: F) {
        let xi = self.fluid.x[i];
        let hi = self.h(i);
        let fluid = self.fluid_pairs.neighbors(i);
        let walls = if self.boundary.is_empty() {
            &[][..]
        } else {
            self.boundary_pairs.neighbors(i)
        };
        let wall = self.wall_pair_setup(i);
        for k in 0..fluid.len() + walls.len() {
            let pair = if k < fluid.len() {
                self.fluid_pair(i, &xi, hi, fluid[k])
            } else {
                self.boundary_pair(&xi, hi, &wall, walls[k - fluid.len()])
            };
            if let Some(pair) = pair {
                visit(&pair);
            }
        }
    }

    /// Whether the pair lanes of [`crate::equation`] apply: particle partners only (no
    /// surface contributors).
    #[inline]
    pub fn has_pair_lanes(&self) -> bool {
        self.boundary.is_empty() || self.boundary.kind == ContributorKind::Volume
    }

    /// Whether the cluster lanes of [`crate::equation`] apply: cluster lists are given and
    /// the partners are particles ([`Interactions::has_pair_lanes`]).
    #[inline]
    pub fn has_clusters(&self) -> bool {
        self.clusters.is_some() && self.has_pair_lanes()
    }

    /// Writes `grad_i W_ij` of every entry `j` of fluid particle `i`'s fluid row into
    /// `out` (one per entry, in row order), with the bits [`Interactions::for_each_pair`]
    /// hands over, and zero for the entries it skips (`i` itself, partners beyond the
    /// cutoff). A pair sum over a row weighted by these is the same sum to the bit: a
    /// skipped entry adds a signed zero to a sum that starts at `+0`.
    ///
    /// # Panics
    ///
    /// If `out` is not as long as the row.
    pub fn fluid_row_gradients(&self, i: usize, out: &mut [Vector<R, D>]) {
        let xi = self.fluid.x[i];
        let hi = self.h(i);
        let row = self.fluid_pairs.neighbors(i);
        assert_eq!(out.len(), row.len(), "one gradient per row entry");
        for (g, &j) in out.iter_mut().zip(row) {
            *g = self
                .fluid_pair(i, &xi, hi, j)
                .map_or(Vector::<R, D>::zeros(), |pair| pair.grad_w);
        }
    }

    /// Calls `visit` for every boundary contributor of fluid particle `i`, in list order
    /// (the second half of [`Interactions::for_each_pair`]).
    #[inline(always)]
    pub fn for_each_boundary_pair<F: FnMut(&Pair<R, D>)>(&self, i: usize, mut visit: F) {
        if self.boundary.is_empty() {
            return;
        }
        let xi = self.fluid.x[i];
        let hi = self.h(i);
        let wall = self.wall_pair_setup(i);
        for &k in self.boundary_pairs.neighbors(i) {
            if let Some(pair) = self.boundary_pair(&xi, hi, &wall, k) {
                visit(&pair);
            }
        }
    }

    /// Fluid neighbour `j` of particle `i` (at `xi`, smoothing length `hi`) as a pair, or
    /// `None` for `i` itself and for entries beyond the cutoff.
    #[inline(always)]
    fn fluid_pair(&self, i: usize, xi: &Vector<R, D>, hi: R, j: u32) -> Option<Pair<R, D>> {
        if j as usize == i {
            return None;
        }
        let r_ij = self.domain.separation(xi, &self.fluid.x[j as usize]);
        let r2 = squared_norm(&r_ij);
        if r2 > self.cutoff_squared {
            return None;
        }
        let mut pair = self.fluid_partner(r_ij, hi, j);
        pair.r = r2.sqrt();
        (pair.w, pair.grad_w) = self.kernel.w_and_grad(&r_ij, pair.r, pair.h);
        Some(pair)
    }

    /// Fluid partner `j` at separation `r_ij` with its fields but not the kernel terms
    /// (`r`, `w`, `grad_w` zero).
    #[inline(always)]
    fn fluid_partner(&self, r_ij: Vector<R, D>, hi: R, j: u32) -> Pair<R, D> {
        let f = &self.fluid;
        let ju = j as usize;
        let h = match f.h {
            SmoothingLength::Uniform(h) => *h,
            SmoothingLength::PerParticle(hs) => (hi + hs[ju]) * R::of(0.5),
        };
        Pair {
            partner: Partner::Fluid(j),
            kind: ContributorKind::Volume,
            r_ij,
            r: R::zero(),
            h,
            w: R::zero(),
            grad_w: Vector::<R, D>::zeros(),
            weight: f.volume[ju],
            mass: f.m[ju],
            v: f.v[ju],
            v_viscous: f.v[ju],
            rho: f.rho[ju],
            p: f.p[ju],
            c: f.c[ju],
        }
    }

    /// What every boundary pair of particle `i` shares: its pressure (for the contact
    /// rule) and, for lattice-corrected surfaces, the squared spacing.
    #[inline(always)]
    fn wall_pair_setup(&self, i: usize) -> WallPairSetup<R> {
        let b = &self.boundary;
        WallPairSetup {
            p_i: self.fluid.p[i],
            lattice_dx2: (b.kind == ContributorKind::Surface
                && b.closure == SurfaceClosure::LatticeCorrected)
                .then(|| SurfaceClosure::spacing_squared::<R, D>(self.fluid.m[i], self.eos.rho0())),
        }
    }

    /// Boundary contributor `k` of the particle at `xi` as a pair, or `None` beyond the
    /// cutoff.
    #[inline(always)]
    fn boundary_pair(
        &self,
        xi: &Vector<R, D>,
        hi: R,
        wall: &WallPairSetup<R>,
        k: u32,
    ) -> Option<Pair<R, D>> {
        let b = &self.boundary;
        let ku = k as usize;
        let r_ij = self.domain.separation(xi, &b.x[ku]);
        let r2 = squared_norm(&r_ij);
        if r2 > self.cutoff_squared {
            return None;
        }
        let r = r2.sqrt();
        let mut pair = self.boundary_partner(r_ij, hi, wall, k);
        pair.r = r;
        (pair.w, pair.grad_w) = match b.kind {
            ContributorKind::Volume => self.kernel.w_and_grad(&r_ij, r, hi),
            ContributorKind::Surface => {
                let n = b.normal[ku];
                let mut g = n * self.kernel.w(r, hi);
                if let Some(dx2) = wall.lattice_dx2 {
                    g += lattice_correction(&self.kernel, &r_ij, r, hi, &n) * dx2;
                }
                (R::zero(), g)
            }
        };
        Some(pair)
    }

    /// Boundary contributor `k` at separation `r_ij` with its fields but not the kernel
    /// terms (`r`, `w`, `grad_w` zero).
    #[inline(always)]
    fn boundary_partner(
        &self,
        r_ij: Vector<R, D>,
        hi: R,
        wall: &WallPairSetup<R>,
        k: u32,
    ) -> Pair<R, D> {
        let b = &self.boundary;
        let ku = k as usize;
        let rho = b.rho[ku];
        Pair {
            partner: Partner::Boundary(k),
            kind: b.kind,
            r_ij,
            r: R::zero(),
            h: hi,
            w: R::zero(),
            grad_w: Vector::<R, D>::zeros(),
            weight: b.measure[ku],
            mass: rho * b.measure[ku],
            v: b.v[ku],
            v_viscous: if b.v_viscous.is_empty() {
                b.v[ku]
            } else {
                b.v_viscous[ku]
            },
            rho,
            p: b.contact.pair_pressure(wall.p_i, b.p[ku]),
            c: if self.boundary_c.is_empty() {
                self.eos.sound_speed(rho)
            } else {
                self.boundary_c[ku]
            },
        }
    }

    /// Summation density `rho_i = (m_i W_ii + sum_j m_j W_ij) / gamma_i`.
    pub fn summation_density(&self, i: usize) -> R {
        let hi = self.h(i);
        let mut rho = self.fluid.m[i] * self.kernel.w(R::zero(), hi);
        self.for_each_pair(i, |pair| rho += pair.mass * pair.w);
        rho / self.gamma(i)
    }

    /// The Shepard sum `(V_i W_ii + sum_j V_j W_ij) / gamma_i`, 1 for a full support.
    pub fn shepard_sum(&self, i: usize) -> R {
        let hi = self.h(i);
        let mut s = self.fluid.volume[i] * self.kernel.w(R::zero(), hi);
        self.for_each_pair(i, |pair| s += pair.weight * pair.w);
        s / self.gamma(i)
    }

    /// The divergence `D_i{v} = -1 / (gamma_i rho_i) sum_j m_j (v_i - v_j) . grad W_ij`;
    /// the continuity equation reads `drho_i/dt = -rho_i D_i{v}`.
    pub fn divergence(&self, i: usize) -> R {
        let vi = self.fluid.v[i];
        let mut s = R::zero();
        self.for_each_pair(i, |pair| s += continuity_term(pair, &vi));
        -s / (self.gamma(i) * self.fluid.rho[i])
    }

    /// The symmetric gradient
    /// `G_i{A} = rho_i / gamma_i sum_j m_j (A_i / rho_i^2 + A_j / rho_j^2) grad W_ij`
    /// of the field whose value at the partner is `a(pair)` (and `a_i` at `i`).
    pub fn symmetric_gradient<A: Fn(&Pair<R, D>) -> R>(
        &self,
        i: usize,
        a_i: R,
        a: A,
    ) -> Vector<R, D> {
        let rho_i = self.fluid.rho[i];
        let ai = a_i / (rho_i * rho_i);
        let mut s = Vector::<R, D>::zeros();
        self.for_each_pair(i, |pair| {
            s += symmetric_term(pair, ai, a(pair));
        });
        s * (rho_i / self.gamma(i))
    }

    /// The difference gradient `G-_i{A} = 1 / gamma_i sum_j V_j (A_j - A_i) grad W_ij`.
    pub fn difference_gradient<A: Fn(&Pair<R, D>) -> R>(
        &self,
        i: usize,
        a_i: R,
        a: A,
    ) -> Vector<R, D> {
        let mut s = Vector::<R, D>::zeros();
        self.for_each_pair(i, |pair| s += pair.volume_gradient() * (a(pair) - a_i));
        s / self.gamma(i)
    }

    /// The moment matrix `B_i = sum_j V_j (x_j - x_i) (x) grad W_ij` (the identity for a
    /// full, regular support), over every partner: surface contributors add the walls'
    /// part `sum_s S_s (x_s - x_i) (x) W_is n_s`.
    pub fn moment_matrix(&self, i: usize) -> Matrix<R, D> {
        let mut b = Matrix::<R, D>::zeros();
        self.for_each_pair(i, |pair| {
            b -= pair.r_ij * pair.volume_gradient().transpose();
        });
        b
    }

    /// The correction matrix `L_i = B_i^-1` (Randles & Libersky 1996; Bonet & Lok 1999),
    /// or the identity where `|det B_i| <= sqrt(eps)` (an isolated particle or one on a
    /// line), the usual fallback that leaves such a particle's gradient uncorrected.
    pub fn correction_matrix(&self, i: usize) -> Matrix<R, D> {
        correction_from_moments(&self.moment_matrix(i))
    }

    /// The renormalised gradient `GL_i{A} = L_i^T sum_j V_j (A_j - A_i) grad W_ij`, exact
    /// for linear `A` wherever `L_i` exists: with `A_j - A_i = c . (x_j - x_i)` the sum is
    /// `B_i^T c`.
    pub fn renormalised_gradient<A: Fn(&Pair<R, D>) -> R>(
        &self,
        i: usize,
        correction: &Matrix<R, D>,
        a_i: R,
        a: A,
    ) -> Vector<R, D> {
        let mut s = Vector::<R, D>::zeros();
        self.for_each_pair(i, |pair| s += pair.volume_gradient() * (a(pair) - a_i));
        correction.tr_mul(&s)
    }

    /// The Morris, Fox & Zhu (1997) viscous acceleration for a dynamic viscosity `mu`
    /// (the same for every particle):
    /// `sum_j m_j 2 mu (r_ij . grad W_ij) / (rho_i rho_j (r_ij^2 + eta^2)) v_ij`, with
    /// `eta^2 = regularisation h^2` (the paper's 0.01).
    /// With [`WallShear::ParticleClosed`](crate::boundary::WallShear::ParticleClosed)
    /// walls the wall shear is that of [`ClosedWallShear`].
    pub fn morris_viscous_acceleration(&self, i: usize, mu: R, regularisation: R) -> Vector<R, D> {
        let (vi, rho_i) = (self.fluid.v[i], self.fluid.rho[i]);
        let mut a = Vector::<R, D>::zeros();
        if self.closes_wall_shear() {
            let mut sum = ClosedWallShear::new(mu, regularisation);
            self.for_each_pair(i, |pair| a += sum.add(pair, &vi, rho_i));
            return a + sum.finish();
        }
        self.for_each_pair(i, |pair| {
            a += morris_term(pair, &vi, rho_i, mu, regularisation)
        });
        a
    }

    /// Whether the boundary's wall shear is closed against the particles
    /// ([`WallShear::ParticleClosed`](crate::boundary::WallShear::ParticleClosed) surface
    /// contributors), so that viscous sums go through [`ClosedWallShear`].
    #[inline]
    pub fn closes_wall_shear(&self) -> bool {
        self.boundary.kind == ContributorKind::Surface
            && self.boundary.wall_shear == crate::boundary::WallShear::ParticleClosed
            && !self.boundary.is_empty()
    }

    /// The artificial-viscosity acceleration `-sum_j m_j Pi_ij grad W_ij`.
    pub fn artificial_viscous_acceleration(
        &self,
        i: usize,
        viscosity: &ArtificialViscosity<R>,
    ) -> Vector<R, D> {
        let (vi, rho_i, ci) = (self.fluid.v[i], self.fluid.rho[i], self.fluid.c[i]);
        let mut a = Vector::<R, D>::zeros();
        self.for_each_pair(i, |pair| {
            a -= pair.mass_gradient() * viscosity.pi(pair, &vi, rho_i, ci);
        });
        a
    }
}

/// `L = B^-1`, or the identity where `|det B| <= sqrt(eps)`.
pub fn correction_from_moments<R: Real, const D: usize>(b: &Matrix<R, D>) -> Matrix<R, D> {
    if crate::determinant(b).abs() <= R::EPSILON.sqrt() {
        return Matrix::<R, D>::identity();
    }
    try_inverse(b).unwrap_or_else(Matrix::<R, D>::identity)
}

/// `d . d` summed axis by axis, `d_0^2 + d_1^2 + ...`: the neighbour rule's squared
/// distance (every finder in `sph-neighbors` computes it this way), so a pair sum that
/// filters its list by it keeps exactly the pairs a list built at that radius holds. It
/// has the bits of nalgebra's `norm_squared`, so `squared_norm(d).sqrt()` is `d.norm()`.
#[inline(always)]
pub fn squared_norm<R: Real, const D: usize>(d: &Vector<R, D>) -> R {
    let mut s = d[0] * d[0];
    for k in 1..D {
        s += d[k] * d[k];
    }
    s
}

/// One pair's term of the continuity equation, `m_j (v_i - v_j) . grad W_ij`.
#[inline(always)]
pub fn continuity_term<R: Real, const D: usize>(pair: &Pair<R, D>, v_i: &Vector<R, D>) -> R {
    (v_i - pair.v).dot(&pair.mass_gradient())
}

/// One pair's term of the symmetric gradient, `m_j (A_i / rho_i^2 + A_j / rho_j^2) grad W_ij`,
/// given `a_i_over_rho2 = A_i / rho_i^2`.
#[inline(always)]
pub fn symmetric_term<R: Real, const D: usize>(
    pair: &Pair<R, D>,
    a_i_over_rho2: R,
    a_j: R,
) -> Vector<R, D> {
    symmetric_term_of_ratios(pair, a_i_over_rho2, a_j / (pair.rho * pair.rho))
}

/// [`symmetric_term`] given `a_j_over_rho2 = A_j / rho_j^2` as well (computed as
/// `a_j / (rho_j * rho_j)`, the same bits).
#[inline(always)]
pub fn symmetric_term_of_ratios<R: Real, const D: usize>(
    pair: &Pair<R, D>,
    a_i_over_rho2: R,
    a_j_over_rho2: R,
) -> Vector<R, D> {
    pair.mass_gradient() * (a_i_over_rho2 + a_j_over_rho2)
}

/// `eta^2 = 0.01 h^2`, the regularisation that keeps `1 / r^2` finite in the viscous
/// terms (Monaghan 1992).
#[inline(always)]
pub fn eta_squared<R: Real>(h: R) -> R {
    R::of(0.01) * h * h
}

/// `(1 / 24) grad_i (grad' W(x_s - x_i) . n)` with `r_ij = x_i - x_s`: per `dx^2`, the
/// Euler-Maclaurin correction of a surface term ([`SurfaceClosure::LatticeCorrected`]).
/// With `u = x_s - x_i`, `grad_u (W'(r) u . n / r) = (u . n) (W'' / r - W' / r^2) u / r
/// + (W' / r) n`, and `grad_i = -grad_u`; `W''` by a central difference of `W'` over
/// `1e-4 h` (relative error about 1e-8 in `f64`, where the kernel is smooth).
fn lattice_correction<R: Real, const D: usize, K: Kernel<R, D>>(
    kernel: &K,
    r_ij: &Vector<R, D>,
    r: R,
    h: R,
    n: &Vector<R, D>,
) -> Vector<R, D> {
    if r <= R::zero() {
        return Vector::<R, D>::zeros();
    }
    let step = h * R::of(1e-4);
    let (below, above) = ((r - step).max(R::zero()), r + step);
    let dw = kernel.dw_dr(r, h);
    let d2w = (kernel.dw_dr(above, h) - kernel.dw_dr(below, h)) / (above - below);
    let u = -r_ij;
    let un = u.dot(n);
    let grad_u = u * (un * (d2w / r - dw / (r * r)) / r) + n * (dw / r);
    -grad_u / R::of(24.0)
}

/// One pair's Morris (1997) viscous term for a uniform dynamic viscosity `mu`,
/// `m_j 2 mu (r_ij . grad W_ij) / (rho_i rho_j (r_ij^2 + eta^2)) v_ij`, with
/// `eta^2 = regularisation h^2` (the paper's 0.01).
///
/// For a surface contributor (`grad W -> W_is n_s`, `m_j -> rho_s S_s`) the distance in the
/// denominator is the wall-normal one, `delta = -r_is . n_s`, so the term is the wall shear
/// stress `-2 nu v_is S_s W_is / delta` (with `eta^2` regularising `delta -> 0`): the
/// Morris sum over the part of the support beyond the wall, evaluated for the linear
/// (no-slip) extension of the velocity through the wall, is
/// `-(2 nu v_is / delta) |grad gamma_i|` with `|grad gamma_i| = sum_s S_s W_is` (the form of
/// Ferrand et al. 2013). `r_is^2` there would weaken oblique points by `(delta / r)^2`.
#[inline(always)]
pub fn morris_term<R: Real, const D: usize>(
    pair: &Pair<R, D>,
    v_i: &Vector<R, D>,
    rho_i: R,
    mu: R,
    regularisation: R,
) -> Vector<R, D> {
    (v_i - pair.v_viscous) * morris_factor(pair, rho_i, mu, regularisation)
}

/// The scalar factor `s_ij` of [`morris_term`], which is `s_ij (v_i - v_j)`:
/// `m_j 2 mu (r_ij . grad W_ij) / (rho_i rho_j (r_ij^2 + eta^2))` (negative), with the
/// wall-normal distance in place of `r_ij` for a surface contributor (0 beyond its support).
#[inline(always)]
pub fn morris_factor<R: Real, const D: usize>(
    pair: &Pair<R, D>,
    rho_i: R,
    mu: R,
    regularisation: R,
) -> R {
    let r_dot_grad = pair.r_ij.dot(&pair.grad_w);
    let distance_sq = match pair.kind {
        ContributorKind::Volume => pair.r * pair.r,
        ContributorKind::Surface => {
            let g2 = pair.grad_w.norm_squared();
            if g2 <= R::zero() {
                return R::zero();
            }
            r_dot_grad * r_dot_grad / g2
        }
    };
    pair.mass * (mu + mu) * r_dot_grad
        / (rho_i * pair.rho * (distance_sq + regularisation * pair.h * pair.h))
}

/// The Morris viscous sum of one particle with the wall shear of
/// [`WallShear::ParticleClosed`](crate::boundary::WallShear::ParticleClosed): particle
/// partners enter as in [`morris_term`] and add `s_ij r_ij` to the moment `b_i`; surface
/// points add to the wall-normal gradient estimate
/// `G_i = sum_s w_s (v_i - v_s) delta_s / (delta_s^2 + eta^2) / sum_s w_s`
/// (`w_s = S_s W_is`, `delta_s = -r_is . n_s`), and [`ClosedWallShear::finish`] adds the wall
/// term `G_i (b_i . n_i)`, `n_i = grad gamma_i / |grad gamma_i|`.
///
/// Where the wall points' normals cancel (`|sum_s w_s n_s| < sum_s w_s / 1000`: a particle
/// midway in a slot as thin as the support) there is no one wall-normal direction, and the
/// wall term falls back to Ferrand et al.'s per-point shear.
#[derive(Clone, Copy, Debug)]
pub struct ClosedWallShear<R: Real, const D: usize> {
    mu: R,
    regularisation: R,
    moment: Vector<R, D>,
    gradient: Vector<R, D>,
    weight: R,
    normal: Vector<R, D>,
    continuous: Vector<R, D>,
}

impl<R: Real, const D: usize> ClosedWallShear<R, D> {
    /// An empty sum for dynamic viscosity `mu` and `eta^2 = regularisation h^2`.
    pub fn new(mu: R, regularisation: R) -> Self {
        ClosedWallShear {
            mu,
            regularisation,
            moment: Vector::<R, D>::zeros(),
            gradient: Vector::<R, D>::zeros(),
            weight: R::zero(),
            normal: Vector::<R, D>::zeros(),
            continuous: Vector::<R, D>::zeros(),
        }
    }

    /// Adds one pair; returns the acceleration it contributes now (a particle partner's
    /// Morris term; zero for a surface point, whose share comes with
    /// [`ClosedWallShear::finish`]).
    #[inline(always)]
    pub fn add(&mut self, pair: &Pair<R, D>, v_i: &Vector<R, D>, rho_i: R) -> Vector<R, D> {
        let s = morris_factor(pair, rho_i, self.mu, self.regularisation);
        let dv = v_i - pair.v_viscous;
        match pair.kind {
            ContributorKind::Volume => {
                self.moment += pair.r_ij * s;
                dv * s
            }
            ContributorKind::Surface => {
                let g = pair.grad_w.norm();
                if g > R::zero() {
                    let w = g * pair.weight;
                    let delta = -pair.r_ij.dot(&pair.grad_w) / g;
                    let eta2 = self.regularisation * pair.h * pair.h;
                    self.gradient += dv * (w * delta / (delta * delta + eta2));
                    self.weight += w;
                    self.normal += pair.grad_w * pair.weight;
                    self.continuous += dv * s;
                }
                Vector::<R, D>::zeros()
            }
        }
    }

    /// The wall term, `G_i (b_i . n_i)` (zero without wall points in reach).
    pub fn finish(&self) -> Vector<R, D> {
        if self.weight <= R::zero() {
            return Vector::<R, D>::zeros();
        }
        let n = self.normal.norm();
        if n * R::of(1000.0) < self.weight {
            return self.continuous;
        }
        self.gradient * (self.moment.dot(&self.normal) / (n * self.weight))
    }
}

/// Which pairs the artificial viscosity acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViscositySwitch {
    /// Only approaching pairs, `v_ij . r_ij < 0` (Monaghan & Gingold 1983): a shock
    /// viscosity that does not act in expansion.
    Approaching,
    /// Every pair: the form that models a physical viscosity (Monaghan 2005, sec. 5.6),
    /// used with [`ArtificialViscosity::from_kinematic_viscosity`].
    AllPairs,
}

/// Monaghan's artificial viscosity (Monaghan & Gingold 1983; Monaghan 1992):
///
/// ```text
/// Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij,   mu_ij = h v_ij . r_ij / (r_ij^2 + eta^2)
/// ```
///
/// with `c_ij`, `rho_ij` the pair means and `eta^2 = 0.01 h^2`, applied to approaching pairs
/// or to all pairs ([`ViscositySwitch`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ArtificialViscosity<R> {
    /// The linear (bulk) coefficient.
    pub alpha: R,
    /// The quadratic (von Neumann-Richtmyer) coefficient.
    pub beta: R,
    /// Which pairs it acts on.
    pub switch: ViscositySwitch,
}

impl<R: Real> ArtificialViscosity<R> {
    /// The classic shock viscosity with the given `alpha`, `beta` on approaching pairs.
    pub fn new(alpha: R, beta: R) -> Self {
        ArtificialViscosity {
            alpha,
            beta,
            switch: ViscositySwitch::Approaching,
        }
    }

    /// The artificial viscosity equivalent to a kinematic viscosity `nu` in `D`
    /// dimensions: `alpha h c = 2 (D + 2) nu` (Monaghan 2005, eq. 6.12 with the
    /// dimension-dependent factor), `beta = 0`, acting on all pairs.
    pub fn from_kinematic_viscosity<const D: usize>(nu: R, h: R, c: R) -> Self {
        crate::assert_supported_dim::<D>();
        ArtificialViscosity {
            alpha: R::of(2.0 * (D as f64 + 2.0)) * nu / (h * c),
            beta: R::zero(),
            switch: ViscositySwitch::AllPairs,
        }
    }

    /// `Pi_ij` for one pair (0 for receding pairs under [`ViscositySwitch::Approaching`]).
    #[inline(always)]
    pub fn pi<const D: usize>(&self, pair: &Pair<R, D>, v_i: &Vector<R, D>, rho_i: R, c_i: R) -> R {
        let vr = (v_i - pair.v_viscous).dot(&pair.r_ij);
        let hv = pair.h * vr;
        let d = pair.r * pair.r + eta_squared(pair.h);
        let half = R::of(0.5);
        let c = (c_i + pair.c) * half;
        let rho = (rho_i + pair.rho) * half;
        // `(-alpha c mu + beta mu^2) / rho` with `mu = h v_ij . r_ij / d`, over one
        // division: divisions are the pair loop's slowest instructions after the square root.
        let pi = hv * (self.beta * hv - self.alpha * c * d) / (d * d * rho);
        // Computed for receding pairs too, then dropped by a select: an early return would
        // branch on the sign of v_ij . r_ij, which in a disordered flow is random from pair
        // to pair, so the branch would be mispredicted about half the time (timings in
        // docs/2026-12-23-benchmarks-history.md).
        if self.switch == ViscositySwitch::Approaching && vr >= R::zero() {
            R::zero()
        } else {
            pi
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_squared_norm_has_the_bits_of_nalgebras() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..10_000 {
            let d3 = Vector::<f64, 3>::new(next(), next() * 1e-3, next() * 1e3);
            assert_eq!(
                squared_norm(&d3).to_bits(),
                d3.norm_squared().to_bits(),
                "{d3:?}"
            );
            assert_eq!(squared_norm(&d3).sqrt().to_bits(), d3.norm().to_bits());
            let d2 = Vector::<f32, 2>::new(next() as f32, next() as f32 * 1e-2);
            assert_eq!(
                squared_norm(&d2).to_bits(),
                d2.norm_squared().to_bits(),
                "{d2:?}"
            );
        }
    }
}
