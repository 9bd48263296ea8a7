//! Pair equations and the one evaluator that runs them.
//!
//! A [`PairEquation`] is a sum over the partners of each fluid particle `i` (fluid
//! neighbours and boundary contributors, the pairs of
//! [`Interactions::for_each_pair`]) written as small pieces, after the division of
//! labour of PySPH (Ramachandran et al. 2021): what the sum reads of particle `i`
//! ([`PairEquation::own`]), what it starts from ([`PairEquation::start`], the empty sum
//! unless a self term goes first), the term of one pair ([`PairEquation::pair`]) and what
//! is made of the finished sum ([`PairEquation::finish`]). The pieces are written once over a lane type
//! `L: Lane<R>` and without branches (a condition is a [`Lane::select`]), so the same source
//! runs
//!
//! - one pair at a time with `L = R` (the reference, and the path for wall elements);
//! - in *pair lanes*: one particle against a vector ([`vector_lanes`]) of its partners at a time,
//!   the lanes then summed in row order;
//! - in *cluster lanes* (the cluster pair scheme of Páll & Hess 2013): the [`vector_lanes`]
//!   consecutive particles of a cluster against each partner of the union of their rows,
//!   each lane summing its own particle's pairs in its own row order.
//!
//! [`evaluate`] is the only place that chooses among them (and among instruction sets,
//! [`on_widest_lanes`]); every path gives the reference's bits, because each lane's sum
//! adds the same terms in the same order and adds `+0` for the entries its particle does
//! not visit (a sum that starts at `+0` is never `-0`, and `x + 0 = x` otherwise).

// Lane loops index several arrays by the same lane or axis.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::boundary::ContributorKind;
use crate::lane::{
    Lane, MAX_LANES, Terms, WithLanes, on_every_lanes, on_widest_lanes, vector_lanes,
};
use crate::operators::{Interactions, Pair, Partner};
use crate::parallel::PARTICLES_PER_TASK;
use crate::{Kernel, NeighborList, Real, SmoothingLength, Vector};

/// Who the partners of a [`LanePair`] are.
#[derive(Clone, Copy, Debug)]
pub enum Partners {
    /// One partner for every lane (cluster lanes, or one pair).
    One(Partner),
    /// One partner per lane (pair lanes; lanes past the row's end hold particle `i`).
    PerLane([Partner; MAX_LANES]),
}

/// One pair per lane: what [`Pair`] holds, as lanes, and no branch on the partner's kind.
#[derive(Clone, Copy, Debug)]
pub struct LanePair<L: Terms, const D: usize> {
    /// `r_ij = x_i - x_j` (minimum image on periodic axes).
    pub r_ij: [L; D],
    /// `|r_ij|`.
    pub r: L,
    /// The pair's smoothing length (`(h_i + h_j) / 2`, or `h_i` for boundary partners).
    pub h: L,
    /// `W_ij` (0 for wall elements).
    pub w: L,
    /// `grad_i W_ij`, or `W_ib n_b` for a wall element.
    pub grad_w: [L; D],
    /// `V_j` (or `S_b` for a wall element).
    pub weight: L,
    /// `m_j`.
    pub mass: L,
    /// The partner's velocity (kinematic terms).
    pub v: [L; D],
    /// The partner's velocity in viscous terms (a wall model's no-slip velocity).
    pub v_viscous: [L; D],
    /// The partner's density.
    pub rho: L,
    /// The partner's pressure (after the wall contact rule).
    pub p: L,
    /// The partner's sound speed.
    pub c: L,
    /// Where the partner is a wall element ([`ContributorKind::Surface`]); never in lanes,
    /// which hold particle partners only.
    pub surface: L::Mask,
    /// Where the partner is a boundary contributor (a wall particle or element).
    pub contributor: L::Mask,
    /// Whether any lane may hold a wall element: `false` on the vector paths (particle
    /// partners only), so an equation can skip its wall-element arithmetic there (a branch
    /// on this is the same for every lane). Where it is `false`, `surface` is all false.
    pub surfaces: bool,
    /// Who the partners are, for [`LanePair::gather`].
    pub partners: Partners,
}

impl<L: Terms, const D: usize> LanePair<L, D> {
    /// A per-particle quantity of each lane's partner: `fluid(j)` for fluid partner `j`,
    /// `boundary(b)` for contributor `b` (an equation's own per-particle arrays, such as
    /// delta-SPH's density gradients).
    #[inline(always)]
    pub fn gather<R>(&self, fluid: impl Fn(usize) -> R, boundary: impl Fn(usize) -> R) -> L
    where
        L: Lane<R>,
        R: Copy,
    {
        let of = |p: Partner| match p {
            Partner::Fluid(j) => fluid(j as usize),
            Partner::Boundary(b) => boundary(b as usize),
        };
        match &self.partners {
            Partners::One(p) => L::splat(of(*p)),
            Partners::PerLane(ps) => {
                let mut a = [of(ps[0]); MAX_LANES];
                for l in 1..L::WIDTH {
                    a[l] = of(ps[l]);
                }
                L::from_slice(&a)
            }
        }
    }

    /// Component `k` of a per-particle vector of each lane's partner, `fluid[j][k]` for
    /// fluid partner `j` and 0 for a boundary contributor: [`LanePair::gather`] without
    /// closures, for the vector fields of an equation's own (select the boundary lanes'
    /// value with [`LanePair::contributor`]).
    #[inline(always)]
    pub fn gather_fluid<R: Real, const E: usize>(&self, fluid: &[Vector<R, E>], k: usize) -> L
    where
        L: Lane<R>,
    {
        match &self.partners {
            Partners::One(Partner::Fluid(j)) => L::splat(fluid[*j as usize][k]),
            Partners::One(Partner::Boundary(_)) => L::empty(),
            Partners::PerLane(ps) => {
                let mut a = [R::zero(); MAX_LANES];
                for l in 0..L::WIDTH {
                    if let Partner::Fluid(j) = ps[l] {
                        a[l] = fluid[j as usize][k];
                    }
                }
                L::from_slice(&a)
            }
        }
    }

    /// A per-particle scalar of each lane's partner, `fluid[j]` for fluid partner `j` and 0
    /// for a boundary contributor: [`LanePair::gather`] without closures (select the
    /// boundary lanes' value with [`LanePair::contributor`]).
    #[inline(always)]
    pub fn gather_scalar<R: Real>(&self, fluid: &[R]) -> L
    where
        L: Lane<R>,
    {
        match &self.partners {
            Partners::One(Partner::Fluid(j)) => L::splat(fluid[*j as usize]),
            Partners::One(Partner::Boundary(_)) => L::empty(),
            Partners::PerLane(ps) => {
                let mut a = [R::zero(); MAX_LANES];
                for l in 0..L::WIDTH {
                    if let Partner::Fluid(j) = ps[l] {
                        a[l] = fluid[j as usize];
                    }
                }
                L::from_slice(&a)
            }
        }
    }

    /// `V_j grad W_ij`.
    #[inline(always)]
    pub fn volume_gradient<R>(&self) -> [L; D]
    where
        L: Lane<R>,
    {
        crate::each!(k => self.grad_w[k] * self.weight)
    }

    /// `m_j grad W_ij`.
    #[inline(always)]
    pub fn mass_gradient<R>(&self) -> [L; D]
    where
        L: Lane<R>,
    {
        crate::each!(k => self.grad_w[k] * self.mass)
    }
}

/// The fluid particle(s) `i` of a sum, one per lane (cluster lanes) or one for every lane.
#[derive(Clone, Copy, Debug)]
pub struct ParticleLanes<L: Terms, const D: usize> {
    /// Positions.
    pub x: [L; D],
    /// Velocities.
    pub v: [L; D],
    /// Masses.
    pub m: L,
    /// Densities.
    pub rho: L,
    /// Pressures.
    pub p: L,
    /// Sound speeds.
    pub c: L,
    /// Volumes `m / rho`.
    pub volume: L,
    /// Smoothing lengths.
    pub h: L,
    /// The first particle.
    pub first: usize,
    /// How many particles (1 unless cluster lanes; the lanes past it repeat `first`).
    pub count: usize,
}

impl<L: Terms, const D: usize> ParticleLanes<L, D> {
    /// The lanes' particles `first .. first + count`, the rest repeating `first`.
    #[inline(always)]
    fn of<R: Real, K>(it: &Interactions<'_, R, D, K>, first: usize, count: usize) -> Self
    where
        L: Lane<R>,
        K: Kernel<R, D>,
    {
        let f = &it.fluid;
        let mut index = [first; MAX_LANES];
        for (l, i) in index.iter_mut().enumerate().take(count) {
            *i = first + l;
        }
        let load = |values: &[R]| {
            let mut a = [R::zero(); MAX_LANES];
            for l in 0..L::WIDTH {
                a[l] = values[index[l]];
            }
            L::from_slice(&a)
        };
        let mut x = [[R::zero(); MAX_LANES]; D];
        let mut v = [[R::zero(); MAX_LANES]; D];
        let mut h = [R::zero(); MAX_LANES];
        for l in 0..L::WIDTH {
            let i = index[l];
            for d in 0..D {
                x[d][l] = f.x[i][d];
                v[d][l] = f.v[i][d];
            }
            h[l] = it.h(i);
        }
        ParticleLanes {
            x: crate::each!(d => L::from_slice(&x[d])),
            v: crate::each!(d => L::from_slice(&v[d])),
            m: load(f.m),
            rho: load(f.rho),
            p: load(f.p),
            c: load(f.c),
            volume: load(f.volume),
            h: L::from_slice(&h),
            first,
            count,
        }
    }

    /// Particle `i` in every lane.
    #[inline(always)]
    fn splat<R: Real, K>(it: &Interactions<'_, R, D, K>, i: usize) -> Self
    where
        L: Lane<R>,
        K: Kernel<R, D>,
    {
        let f = &it.fluid;
        ParticleLanes {
            x: crate::each!(d => L::splat(f.x[i][d])),
            v: crate::each!(d => L::splat(f.v[i][d])),
            m: L::splat(f.m[i]),
            rho: L::splat(f.rho[i]),
            p: L::splat(f.p[i]),
            c: L::splat(f.c[i]),
            volume: L::splat(f.volume[i]),
            h: L::splat(it.h(i)),
            first: i,
            count: 1,
        }
    }

    /// A per-particle quantity of each lane's particle (an equation's own arrays).
    #[inline(always)]
    pub fn gather<R: Copy>(&self, f: impl Fn(usize) -> R) -> L
    where
        L: Lane<R>,
    {
        if self.count == 1 {
            return L::splat(f(self.first));
        }
        let mut a = [f(self.first); MAX_LANES];
        for (l, x) in a.iter_mut().enumerate().take(self.count) {
            *x = f(self.first + l);
        }
        L::from_slice(&a)
    }

    /// A per-particle scalar of each lane's particle: [`ParticleLanes::gather`] without a
    /// closure.
    #[inline(always)]
    pub fn gather_scalar<R: Real>(&self, values: &[R]) -> L
    where
        L: Lane<R>,
    {
        if self.count == 1 {
            return L::splat(values[self.first]);
        }
        let mut a = [values[self.first]; MAX_LANES];
        a[..self.count].copy_from_slice(&values[self.first..self.first + self.count]);
        L::from_slice(&a)
    }

    /// Component `k` of a per-particle vector of each lane's particle: [`ParticleLanes::gather`]
    /// without a closure.
    #[inline(always)]
    pub fn gather_vector<R: Real, const E: usize>(&self, values: &[Vector<R, E>], k: usize) -> L
    where
        L: Lane<R>,
    {
        if self.count == 1 {
            return L::splat(values[self.first][k]);
        }
        let mut a = [values[self.first][k]; MAX_LANES];
        for (l, x) in a.iter_mut().enumerate().take(self.count) {
            *x = values[self.first + l][k];
        }
        L::from_slice(&a)
    }
}

/// A sum over the partners of each fluid particle, written once over lanes (see the
/// module documentation).
///
/// `Sum<L>` is what the pairs add up: a lane type, or arrays and tuples of them
/// ([`Terms`]). The evaluator adds `pair`'s terms in row order, lane by lane, and hands the
/// finished sum of particle `i` to `finish`. The pieces must not branch on lane values
/// (use [`Lane::select`]): an unused lane holds finite but meaningless values, and its
/// terms are dropped by a select, so they may be infinite or NaN. Write arrays of lanes with
/// [`each!`](crate::each) and the helpers of [`crate::lane`] (`dot`, `sub`, `scale`), and
/// read per-particle arrays with [`ParticleLanes::gather_vector`] and
/// [`LanePair::gather_fluid`], rather than through closures: a closure called from the
/// evaluator's loops can be compiled out of line, without the vector instruction set.
pub trait PairEquation<R: Real, const D: usize>: Sync {
    /// What the pair terms read of particle `i` (per lane).
    type Own<L: Lane<R>>: Copy;
    /// The sums.
    type Sum<L: Lane<R>>: Terms<Mask = L::Mask, Scalar = Self::Sum<R>>;
    /// What `finish` makes of particle `i`'s sums.
    type Output: Copy + Send + Sync;

    /// What the terms read of the particle(s) in `particle`.
    fn own<L: Lane<R>>(&self, particle: &ParticleLanes<L, D>) -> Self::Own<L>;

    /// What particle `i`'s sums start from: the empty sum unless overridden. A self term
    /// (the `m_i W_ii` of a summation density) enters here, so that it is added first on
    /// every path, as a hand-written loop adds it. It must not be `-0` in any lane: the
    /// vector paths add `+0` for the entries a lane's particle does not visit.
    #[inline(always)]
    fn start<L: Lane<R>>(&self, own: &Self::Own<L>) -> Self::Sum<L> {
        let _ = own;
        <Self::Sum<L> as Terms>::empty()
    }

    /// The terms of one pair (per lane).
    fn pair<L: Lane<R>>(&self, own: &Self::Own<L>, pair: &LanePair<L, D>) -> Self::Sum<L>;

    /// Particle `i`'s result from its sums.
    fn finish<K: Kernel<R, D>>(
        &self,
        it: &Interactions<'_, R, D, K>,
        i: usize,
        sum: Self::Sum<R>,
    ) -> Self::Output;
}

/// Whether the cluster lists pay for themselves: a cluster lane costs about a quarter of
/// a vector of pair lanes, so the clusters pay while their unions hold at most four
/// vectors' worth of partners per vector of per-particle lanes. Clusters of particles far
/// apart (no locality order) have unions far longer than their rows, and the per-particle
/// lanes are then cheaper. `fluid_clusters` and `boundary_clusters` are the unions of
/// `fluid_pairs` and `boundary_pairs` over clusters of [`vector_lanes`] particles.
pub fn clusters_pay<R: Real>(
    fluid_pairs: &NeighborList,
    boundary_pairs: Option<&NeighborList>,
    fluid_clusters: &NeighborList,
    boundary_clusters: Option<&NeighborList>,
) -> bool {
    let width = vector_lanes::<R>();
    let rows = |list: Option<&NeighborList>, i: usize| list.map_or(0, |l| l.neighbors(i).len());
    let vectors: usize = (0..fluid_pairs.len())
        .map(|i| (rows(Some(fluid_pairs), i) + rows(boundary_pairs, i)).div_ceil(width))
        .sum();
    let partners = fluid_clusters.num_pairs() + boundary_clusters.map_or(0, |l| l.num_pairs());
    partners <= 4 * vectors
}

/// How [`evaluate_on`] runs an equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// One pair at a time ([`Interactions::for_each_pair`]): the reference.
    Pairwise,
    /// One particle against a vector of partners at a time (particle partners only).
    PairLanes,
    /// A cluster of particles against each partner of their rows' union (cluster lists
    /// given, particle partners only).
    ClusterLanes,
}

impl Path {
    /// The fastest path `it` allows: cluster lanes where cluster lists are given, pair
    /// lanes where the partners are particles, else pair by pair.
    pub fn fastest<R: Real, const D: usize, K: Kernel<R, D>>(
        it: &Interactions<'_, R, D, K>,
    ) -> Self {
        if it.has_clusters() {
            Path::ClusterLanes
        } else if it.has_pair_lanes() {
            Path::PairLanes
        } else {
            Path::Pairwise
        }
    }

    /// Whether `it` allows this path.
    pub fn applies<R: Real, const D: usize, K: Kernel<R, D>>(
        self,
        it: &Interactions<'_, R, D, K>,
    ) -> bool {
        match self {
            Path::Pairwise => true,
            Path::PairLanes => it.has_pair_lanes(),
            Path::ClusterLanes => it.has_clusters(),
        }
    }
}

/// Evaluates `equation` for every fluid particle into `out` (one entry per particle), on
/// the fastest path ([`Path::fastest`]) and the widest instruction set, in parallel over
/// clusters of [`vector_lanes`] particles. The same bits on every path, instruction set and
/// thread count.
///
/// # Panics
///
/// If `out` does not hold one entry per fluid particle.
pub fn evaluate<R: Real, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    out: &mut [E::Output],
) {
    evaluate_on(Path::fastest(it), equation, it, out);
}

/// [`evaluate`] on a given path (for tests that compare paths).
///
/// # Panics
///
/// If `out` does not hold one entry per fluid particle, or `it` does not allow `path`
/// ([`Path::applies`]).
pub fn evaluate_on<R: Real, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    path: Path,
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    out: &mut [E::Output],
) {
    evaluate_into(path, equation, it, out, &|o: &mut E::Output, v| *o = v);
}

/// [`evaluate`] handing each particle's output to `write` with that particle's entry of
/// `out` (to add a term's output to rates already there, say).
///
/// # Panics
///
/// If `out` does not hold one entry per fluid particle.
pub fn evaluate_with<R, const D: usize, K, E, T, W>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    out: &mut [T],
    write: W,
) where
    R: Real,
    K: Kernel<R, D>,
    E: PairEquation<R, D>,
    T: Send,
    W: Fn(&mut T, E::Output) + Sync,
{
    evaluate_into(Path::fastest(it), equation, it, out, &write);
}

fn evaluate_into<R, const D: usize, K, E, T, W>(
    path: Path,
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    out: &mut [T],
    write: &W,
) where
    R: Real,
    K: Kernel<R, D>,
    E: PairEquation<R, D>,
    T: Send,
    W: Fn(&mut T, E::Output) + Sync,
{
    assert_eq!(out.len(), it.len(), "one output per fluid particle");
    assert!(
        path.applies(it),
        "{path:?} does not apply to these interactions"
    );
    let width = vector_lanes::<R>();
    if path == Path::ClusterLanes {
        let size = it.clusters.map(|c| c.size);
        assert_eq!(
            size,
            Some(width),
            "cluster lists of this CPU's vector width"
        );
    }
    out.par_chunks_mut(width)
        .enumerate()
        .with_min_len(PARTICLES_PER_TASK / width)
        .for_each(|(c, chunk)| {
            on_widest_lanes(Chunk {
                path,
                equation,
                it,
                c,
                out: chunk,
                write,
            })
        });
}

/// [`evaluate_on`] for every path `it` allows on every instruction set this CPU has
/// (sequentially): each run's name and outputs, the pairwise reference first.
pub fn evaluate_everywhere<R: Real, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
) -> Vec<(String, Vec<E::Output>)> {
    let mut runs = Vec::new();
    for path in [Path::Pairwise, Path::PairLanes, Path::ClusterLanes] {
        if !path.applies(it) {
            continue;
        }
        let every = on_every_lanes(Everywhere { path, equation, it });
        // Cluster lists hold clusters of one width: the instruction sets of another skip.
        for (isa, out) in every {
            if let Some(out) = out {
                runs.push((format!("{path:?} ({isa})"), out));
            }
        }
    }
    runs
}

/// One cluster's worth of particles on one path, generic over the lanes.
struct Chunk<'e, 'i, 'a, 'o, 'w, R: Real, const D: usize, K, E, T, W> {
    path: Path,
    equation: &'e E,
    it: &'i Interactions<'a, R, D, K>,
    c: usize,
    out: &'o mut [T],
    write: &'w W,
}

impl<R, const D: usize, K, E, T, W> WithLanes<R> for Chunk<'_, '_, '_, '_, '_, R, D, K, E, T, W>
where
    R: Real,
    K: Kernel<R, D>,
    E: PairEquation<R, D>,
    W: Fn(&mut T, E::Output),
{
    type Output = ();

    #[inline(always)]
    fn with<L: Lane<R>>(self) {
        let first = self.c * L::WIDTH;
        let write = self.write;
        match self.path {
            Path::ClusterLanes => {
                cluster::<R, L, D, K, E>(self.equation, self.it, first, self.out.len(), |l, v| {
                    write(&mut self.out[l], v)
                })
            }
            Path::PairLanes => {
                for (l, o) in self.out.iter_mut().enumerate() {
                    write(
                        o,
                        pair_lanes::<R, L, D, K, E>(self.equation, self.it, first + l),
                    );
                }
            }
            Path::Pairwise => {
                for (l, o) in self.out.iter_mut().enumerate() {
                    write(o, pairwise(self.equation, self.it, first + l));
                }
            }
        }
    }
}

/// Every particle on one path, sequentially.
struct Everywhere<'e, 'i, 'a, R: Real, const D: usize, K, E> {
    path: Path,
    equation: &'e E,
    it: &'i Interactions<'a, R, D, K>,
}

impl<R: Real, const D: usize, K, E> Clone for Everywhere<'_, '_, '_, R, D, K, E> {
    fn clone(&self) -> Self {
        Everywhere {
            path: self.path,
            equation: self.equation,
            it: self.it,
        }
    }
}

impl<R: Real, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>> WithLanes<R>
    for Everywhere<'_, '_, '_, R, D, K, E>
{
    type Output = Option<Vec<E::Output>>;

    fn with<L: Lane<R>>(self) -> Option<Vec<E::Output>> {
        if self.path == Path::ClusterLanes && self.it.clusters.map(|c| c.size) != Some(L::WIDTH) {
            return None;
        }
        let n = self.it.len();
        let mut out = Vec::with_capacity(n);
        for first in (0..n).step_by(L::WIDTH) {
            let count = (n - first).min(L::WIDTH);
            match self.path {
                Path::Pairwise => {
                    out.extend((first..first + count).map(|i| pairwise(self.equation, self.it, i)))
                }
                Path::PairLanes => out.extend(
                    (first..first + count)
                        .map(|i| pair_lanes::<R, L, D, K, E>(self.equation, self.it, i)),
                ),
                Path::ClusterLanes => {
                    cluster::<R, L, D, K, E>(self.equation, self.it, first, count, |_, v| {
                        out.push(v)
                    });
                }
            }
        }
        Some(out)
    }
}

/// A [`Pair`] as one lane.
#[inline(always)]
fn one_lane<R: Real, const D: usize>(pair: &Pair<R, D>) -> LanePair<R, D> {
    LanePair {
        r_ij: pair.r_ij.into(),
        r: pair.r,
        h: pair.h,
        w: pair.w,
        grad_w: pair.grad_w.into(),
        weight: pair.weight,
        mass: pair.mass,
        v: pair.v.into(),
        v_viscous: pair.v_viscous.into(),
        rho: pair.rho,
        p: pair.p,
        c: pair.c,
        surface: pair.kind == ContributorKind::Surface,
        contributor: matches!(pair.partner, Partner::Boundary(_)),
        surfaces: pair.kind == ContributorKind::Surface,
        partners: Partners::One(pair.partner),
    }
}

/// Particle `i` pair by pair: the reference.
#[inline(always)]
fn pairwise<R: Real, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    i: usize,
) -> E::Output {
    let own = equation.own(&ParticleLanes::<R, D>::splat(it, i));
    let mut sum = equation.start(&own);
    it.for_each_pair(i, |pair| {
        sum.add_where(true, equation.pair(&own, &one_lane(pair)))
    });
    equation.finish(it, i, sum)
}

/// Particle `i` against its partners a vector at a time, lanes summed in row order.
#[inline(always)]
fn pair_lanes<R: Real, L: Lane<R>, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    i: usize,
) -> E::Output {
    let particle = ParticleLanes::<L, D>::splat(it, i);
    let own = equation.own(&particle);
    let f = &it.fluid;
    let xi = f.x[i];
    let hi = it.h(i);
    let periodic = it.domain.has_periodic_axis();
    let fluid = it.fluid_pairs.neighbors(i);
    let walls = if it.boundary.is_empty() {
        &[][..]
    } else {
        it.boundary_pairs.neighbors(i)
    };
    let b = &it.boundary;
    let p_i = f.p[i];
    let total = fluid.len() + walls.len();
    let uniform_h = matches!(f.h, SmoothingLength::Uniform(_));
    let inv_hi = L::splat(R::one() / hi);
    let mut sum = equation.start(&own).lane(0);
    let mut start = 0;
    while start < total {
        // The entries of this block, lane by lane; lanes past the rows hold particle i at
        // distance 0 (finite in every term) and are inactive.
        let mut partners = [Partner::Fluid(i as u32); MAX_LANES];
        let mut valid = [false; MAX_LANES];
        let mut boundary = [false; MAX_LANES];
        let mut sep = [[R::zero(); MAX_LANES]; D];
        let mut h = [hi; MAX_LANES];
        let (mut weight, mut mass, mut rho, mut p, mut c) = (
            [f.volume[i]; MAX_LANES],
            [f.m[i]; MAX_LANES],
            [f.rho[i]; MAX_LANES],
            [p_i; MAX_LANES],
            [f.c[i]; MAX_LANES],
        );
        let mut v = [[R::zero(); MAX_LANES]; D];
        let mut v_viscous = [[R::zero(); MAX_LANES]; D];
        for l in 0..L::WIDTH {
            let k = start + l;
            let (xj, vj, vvj) = if k < fluid.len() {
                let j = fluid[k];
                let ju = j as usize;
                partners[l] = Partner::Fluid(j);
                valid[l] = ju != i;
                if let SmoothingLength::PerParticle(hs) = f.h {
                    h[l] = (hi + hs[ju]) * R::of(0.5);
                }
                (weight[l], mass[l], rho[l], p[l], c[l]) =
                    (f.volume[ju], f.m[ju], f.rho[ju], f.p[ju], f.c[ju]);
                (f.x[ju], f.v[ju], f.v[ju])
            } else if k < total {
                let k = walls[k - fluid.len()];
                let ku = k as usize;
                partners[l] = Partner::Boundary(k);
                valid[l] = true;
                boundary[l] = true;
                let rho_b = b.rho[ku];
                (weight[l], mass[l], rho[l], p[l]) = (
                    b.measure[ku],
                    rho_b * b.measure[ku],
                    rho_b,
                    b.contact.pair_pressure(p_i, b.p[ku]),
                );
                c[l] = if it.boundary_c.is_empty() {
                    it.eos.sound_speed(rho_b)
                } else {
                    it.boundary_c[ku]
                };
                let vv = if b.v_viscous.is_empty() {
                    b.v[ku]
                } else {
                    b.v_viscous[ku]
                };
                (b.x[ku], b.v[ku], vv)
            } else {
                (xi, f.v[i], f.v[i])
            };
            let r_ij = if periodic {
                it.domain.separation(&xi, &xj)
            } else {
                xi - xj
            };
            for d in 0..D {
                sep[d][l] = r_ij[d];
                v[d][l] = vj[d];
                v_viscous[d][l] = vvj[d];
            }
        }
        let r_ij: [L; D] = crate::each!(d => L::from_slice(&sep[d]));
        let r2 = lane_squared_norm(&r_ij);
        let r = r2.square_root();
        let h_l = if uniform_h {
            particle.h
        } else {
            L::from_slice(&h)
        };
        let inv_h = if uniform_h {
            inv_hi
        } else {
            L::splat(R::one()) / h_l
        };
        let (w, grad_w) = it.kernel.w_and_grad_lanes(&r_ij, r, h_l, inv_h);
        let active = L::mask_from_slice(&valid) & r2.less_or_equal(L::splat(it.cutoff_squared));
        let none = r2.less_than(r2) & L::mask_from_slice(&boundary);
        let pair = LanePair {
            r_ij,
            r,
            h: h_l,
            w,
            grad_w,
            weight: L::from_slice(&weight),
            mass: L::from_slice(&mass),
            v: crate::each!(d => L::from_slice(&v[d])),
            v_viscous: crate::each!(d => L::from_slice(&v_viscous[d])),
            rho: L::from_slice(&rho),
            p: L::from_slice(&p),
            c: L::from_slice(&c),
            surface: none,
            contributor: L::mask_from_slice(&boundary),
            surfaces: false,
            partners: Partners::PerLane(partners),
        };
        let mut block = <E::Sum<L> as Terms>::empty();
        block.add_where(active, equation.pair(&own, &pair));
        for l in 0..L::WIDTH {
            sum.add_where(true, block.lane(l));
        }
        start += L::WIDTH;
    }
    equation.finish(it, i, sum)
}

/// `d . d` summed axis by axis in lanes ([`squared_norm`]'s order).
#[inline(always)]
fn lane_squared_norm<R, L: Lane<R>, const D: usize>(d: &[L; D]) -> L {
    let mut s = d[0] * d[0];
    for k in 1..D {
        s = s + d[k] * d[k];
    }
    s
}

/// The cluster of particles `first .. first + count` in lanes, one lane per particle,
/// against each partner of the union of their rows; lane `l`'s output goes to `write(l, ..)`.
#[inline(always)]
fn cluster<R: Real, L: Lane<R>, const D: usize, K: Kernel<R, D>, E: PairEquation<R, D>>(
    equation: &E,
    it: &Interactions<'_, R, D, K>,
    first: usize,
    count: usize,
    mut write: impl FnMut(usize, E::Output),
) {
    let lists = it.clusters.expect("cluster lists (checked by the caller)");
    let particle = ParticleLanes::<L, D>::of(it, first, count);
    let own = equation.own(&particle);
    let f = &it.fluid;
    let b = &it.boundary;
    let c = first / L::WIDTH;
    let fluid = lists.fluid.neighbors(c);
    let walls = if b.is_empty() {
        &[][..]
    } else {
        lists.boundary.neighbors(c)
    };
    let periodic = it.domain.has_periodic_axis();
    let uniform_h = matches!(f.h, SmoothingLength::Uniform(_));
    let inv_h_own = L::splat(R::one()) / particle.h;
    let cutoff = L::splat(it.cutoff_squared);
    let mut in_cluster = [false; MAX_LANES];
    for x in in_cluster.iter_mut().take(count) {
        *x = true;
    }
    let valid = L::mask_from_slice(&in_cluster);
    // The lanes' indices, to tell the partner's own lane by comparisons.
    let mut index = [R::zero(); MAX_LANES];
    for (l, x) in index.iter_mut().enumerate() {
        *x = R::of(l as f64);
    }
    let lane_index = L::from_slice(&index);
    let half = L::splat(R::of(0.5));
    let zero = L::empty();
    let (all, none) = (zero.less_or_equal(zero), zero.less_than(zero));
    let own_p: [R; MAX_LANES] = crate::each!(l => {
        if l < L::WIDTH {
            particle.p.lane(l)
        } else {
            R::zero()
        }
    });
    let mut sum = equation.start(&own);
    for k in 0..fluid.len() + walls.len() {
        let (xj, pair_fields, partner, own_lane) = if k < fluid.len() {
            let j = fluid[k];
            let ju = j as usize;
            let (h, inv_h) = if uniform_h {
                (particle.h, inv_h_own)
            } else {
                let h = (particle.h + L::splat(f.h.at(ju))) * L::splat(R::of(0.5));
                (h, L::splat(R::one()) / h)
            };
            let fields = PartnerFields {
                h,
                inv_h,
                weight: L::splat(f.volume[ju]),
                mass: L::splat(f.m[ju]),
                v: f.v[ju],
                v_viscous: f.v[ju],
                rho: L::splat(f.rho[ju]),
                p: L::splat(f.p[ju]),
                c: L::splat(f.c[ju]),
            };
            (f.x[ju], fields, Partner::Fluid(j), ju.wrapping_sub(first))
        } else {
            let k = walls[k - fluid.len()];
            let ku = k as usize;
            let rho_b = b.rho[ku];
            let p_b = b.p[ku];
            let contact = b.contact;
            let fields = PartnerFields {
                h: particle.h,
                inv_h: inv_h_own,
                weight: L::splat(b.measure[ku]),
                mass: L::splat(rho_b * b.measure[ku]),
                v: b.v[ku],
                v_viscous: if b.v_viscous.is_empty() {
                    b.v[ku]
                } else {
                    b.v_viscous[ku]
                },
                rho: L::splat(rho_b),
                p: {
                    let mut p = [R::zero(); MAX_LANES];
                    for l in 0..L::WIDTH {
                        p[l] = contact.pair_pressure(own_p[l], p_b);
                    }
                    L::from_slice(&p)
                },
                c: L::splat(if it.boundary_c.is_empty() {
                    it.eos.sound_speed(rho_b)
                } else {
                    it.boundary_c[ku]
                }),
            };
            (b.x[ku], fields, Partner::Boundary(k), usize::MAX)
        };
        let r_ij: [L; D] = if periodic {
            let mut sep = [[R::zero(); MAX_LANES]; D];
            for l in 0..L::WIDTH {
                let xi = Vector::<R, D>::from_fn(|d, _| particle.x[d].lane(l));
                let s = it.domain.separation(&xi, &xj);
                for d in 0..D {
                    sep[d][l] = s[d];
                }
            }
            crate::each!(d => L::from_slice(&sep[d]))
        } else {
            crate::each!(d => particle.x[d] - L::splat(xj[d]))
        };
        let r2 = lane_squared_norm(&r_ij);
        let r = r2.square_root();
        let (w, grad_w) = it
            .kernel
            .w_and_grad_lanes(&r_ij, r, pair_fields.h, pair_fields.inv_h);
        // Lane `own_lane` is the partner itself (none past the lanes, or for a contributor).
        let own_index = L::splat(R::of(own_lane as f64));
        let not_own =
            lane_index.less_than(own_index - half) | lane_index.greater_than(own_index + half);
        let active = valid & not_own & r2.less_or_equal(cutoff);
        let pair = LanePair {
            r_ij,
            r,
            h: pair_fields.h,
            w,
            grad_w,
            weight: pair_fields.weight,
            mass: pair_fields.mass,
            v: crate::each!(d => L::splat(pair_fields.v[d])),
            v_viscous: crate::each!(d => L::splat(pair_fields.v_viscous[d])),
            rho: pair_fields.rho,
            p: pair_fields.p,
            c: pair_fields.c,
            surface: none,
            contributor: if matches!(partner, Partner::Boundary(_)) {
                all
            } else {
                none
            },
            surfaces: false,
            partners: Partners::One(partner),
        };
        sum.add_where(active, equation.pair(&own, &pair));
    }
    for l in 0..count {
        write(l, equation.finish(it, first + l, sum.lane(l)));
    }
}

/// What a cluster's pairs with one partner share.
#[derive(Clone, Copy)]
struct PartnerFields<R: Real, L, const D: usize> {
    h: L,
    inv_h: L,
    weight: L,
    mass: L,
    v: Vector<R, D>,
    v_viscous: Vector<R, D>,
    rho: L,
    p: L,
    c: L,
}
