//! The interface through which boundary models contribute to the fluid's pair sums.
//!
//! A boundary model (integral neglect, mirrored or fixed ghost particles, the boundary
//! integral) never reaches into a scheme. Each step it places its **contributors**, the
//! driver finds which fluid particles are near which contributor, the model sets the
//! contributors' states from the fluid ([`BoundaryModel::prepare`]), and the discrete
//! operators ([`crate::operators`]) then sum over fluid neighbours and contributors with the
//! same code. A contributor `b` carries a state `(v_b, rho_b, p_b)` and enters the sums of
//! fluid particle `i` with a weight:
//!
//! ```text
//! volume contributor (particle models):  V_b grad_i W_ib    and   V_b W_ib
//! surface contributor (boundary integral): S_b W_ib n_b     and   0
//! ```
//!
//! with `n_b` the unit normal of the wall element pointing out of the fluid (into the wall),
//! so that for a particle whose support the wall cuts,
//! `sum_fluid V_j grad W_ij + sum_b S_b W_ib n_b ~ 0`, the same closure a full support gives.
//! A model may also supply a per-particle renormalisation `gamma_i` (the kernel's volume
//! fraction inside the fluid, Ferrand et al. 2013), by which the gradient, divergence and
//! density sums are divided; particle models leave it at 1.

use serde::{Deserialize, Serialize};

use crate::{EquationOfState, Error, Field, Kernel, NeighborList, Particles, Real, Vector};

/// How a set of contributors enters the pair sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContributorKind {
    /// Particles with a volume: weight `V_b grad W_ib` (and `V_b W_ib` in kernel sums).
    Volume,
    /// Wall elements with an area `S_b` and outward normal: weight `S_b W_ib n_b`.
    Surface,
}

/// How a surface contributor's kernel term is closed against the fluid's particle sums.
///
/// A fluid lattice of spacing `dx` whose last row lies `dx / 2` from a wall is a midpoint
/// rule for the kernel integral over the fluid side. Its Euler-Maclaurin error,
/// `-(dx^2 / 24) f'` at the wall for each axis, makes the particle sums exceed the exact
/// wall terms: for the quintic spline at `h = 1.2 dx` the first row's
/// `sum_j V_j W_ij` exceeds `gamma_i` by 1.2 % of the full support (1.8 % at an edge,
/// 2.0 % in a 3D corner) and `sum_j V_j grad W_ij` exceeds `grad gamma_i` by 4 %. Summed
/// over the axes, the error is the Laplacian's: `sum_j V_j W_ij = gamma_i - (dx^2 / 24)
/// lap gamma_i + O(dx^4)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceClosure {
    /// The exact wall terms: `gamma_i` the kernel volume on the fluid side, the pair term
    /// `S_s W_is n_s` (Ferrand et al. 2013).
    #[default]
    Exact,
    /// The wall terms a particle lattice sees: `gamma_i - (dx^2 / 24) lap gamma_i` and
    /// its gradient, with `dx = (m_i / rho0)^(1/D)` the particle's rest spacing. The pair
    /// term becomes `S_s [W_is n_s + (dx^2 / 24) grad_i (grad' W(x_s - x_i) . n_s)]`
    /// (`lap gamma_i = sum_s S_s grad' W(x_s - x_i) . n_s` by the divergence theorem).
    /// Leaves 0.1-0.2 % of the density error and 0.4 % of the gradient's at the first row.
    LatticeCorrected,
}

impl SurfaceClosure {
    /// `dx^2` of [`SurfaceClosure::LatticeCorrected`] for a particle of mass `m`:
    /// `(m / rho0)^(2/D)`, its rest spacing squared.
    pub fn spacing_squared<R: Real, const D: usize>(m: R, rho0: R) -> R {
        (m / rho0).powf(R::of(2.0 / D as f64))
    }
}

/// How a surface contributor's viscous term, the wall shear, enters the Morris, Fox & Zhu
/// (1997) viscous sum (surface kind only).
///
/// Ferrand et al. (2013) give each wall point the shear `-2 nu (v_i - v_s) S_s W_is /
/// delta_is` (`delta_is` the wall-normal distance), which is what the Morris integral over
/// the part of the support beyond the wall gives for the linear no-slip extension of the
/// velocity. It closes the fluid's part only where the fluid's sum is its integral. On a
/// particle lattice the fluid sum `b_i = sum_j s_ij r_ij` (`s_ij` the Morris pair factor)
/// differs from the integral `-2 nu grad gamma_i` by a few per cent, and since the wall
/// shear is a large term (`nu v_i / delta`, against the viscous force `nu v_i / L^2`) the
/// difference acts as a slip that slows a Poiseuille flow's steady profile (VALIDATION.md,
/// "Start-up Poiseuille flow").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallShear {
    /// Ferrand et al.'s wall shear, closed against the exact kernel integral.
    #[default]
    Continuous,
    /// The wall shear closed against the particles present: with
    /// `G_i = sum_s w_s (v_i - v_s) delta_s / (delta_s^2 + eta^2) / sum_s w_s`
    /// (`w_s = S_s W_is`) the wall-normal velocity gradient the wall points give, the wall
    /// term is `G_i (b_i . n_i)`, `n_i` the unit vector of `grad gamma_i`. For a velocity
    /// linear in the distance from a plane wall and zero on it, the fluid sum is
    /// `-G_i (b_i . n_i)` exactly, so the whole sum vanishes as the Laplacian does; in the
    /// continuum `b_i . n_i = -2 nu |grad gamma_i|` and the term is Ferrand et al.'s.
    ParticleClosed,
}

/// How a surface-bounded particle's gradient sums are renormalised in the directions along
/// the wall (surface kind only).
///
/// Ferrand et al. (2013) divide every gradient sum by `gamma_i`. In the wall-normal
/// direction that is what the wall term closes against; along a plane wall the kernel
/// is not truncated, and a linear field `A = c . x` with `c` tangential gives the fluid sum
/// `sum_j V_j (A_j - A_i) grad W_ij = B_i^T c`, `B_i = sum_j V_j (x_j - x_i) (x) grad W_ij`
/// the particles' own moment. In the continuum `t . B_i t = gamma_i`; on a lattice the two
/// differ by an Euler-Maclaurin error that depends on the particle's distance from the
/// wall. Beside a vertical wall of a still tank the first column of particles settles
/// where the horizontal forces balance, and there `t . B_i t != gamma_i`: the column's
/// weight is not carried, it sinks, and the fluid circulates along the wall with a kinetic
/// energy that grows in time (`MODELS.md` in `sph-boundaries` compares the two choices).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TangentialRenormalisation {
    /// Every direction divided by `gamma_i` (Ferrand et al. 2013).
    #[default]
    Geometric,
    /// The tangential part divided by the particles' moment: the sum `g_i` becomes
    /// `n_i (n_i . g_i) / gamma_i + (g_i - n_i (n_i . g_i)) / s_i`, with `n_i` the unit
    /// vector of `grad gamma_i` and `s_i` the mean tangential moment
    /// `b_i = (tr B_i - n_i . B_i n_i) / (D - 1)`, where `B_i` also holds the walls' part
    /// `sum_s S_s (x_s - x_i) (x) W_is n_s` (at a corner the walls close the tangential
    /// moment too, and `B_i = gamma_i I` in the continuum). It is blended in,
    /// `s_i = w_i b_i + (1 - w_i) gamma_i` with `w_i = min(1, 4 (1 - gamma_i))`, so that
    /// the operator is continuous where a wall enters the support, and held within
    /// [`TANGENTIAL_BAND`](crate::operators::TANGENTIAL_BAND) of `gamma_i`. The normal part
    /// is Ferrand et al.'s; along a plane wall a linear field's gradient is exact (the
    /// moment renormalisation of Randles & Libersky 1996 and Bonet & Lok 1999, restricted
    /// to the tangential directions).
    ParticleMoment,
}

/// Whether a wall pair may carry tension, that is pull a fluid particle towards the wall.
///
/// With the pressures of the model as published (fixed ghosts extrapolate `p_w` from the
/// fluid, mirrored ghosts copy it), a fluid particle under negative pressure next to a wall
/// sees `p_i + p_b < 0` and is pulled into it. That happens where a free surface meets a
/// wall in a flow that stretches the fluid (the top corner of a collapsing column), and the
/// particle ends up inside the wall. A rigid wall in contact with a liquid transmits
/// compression only: the contact pressure is non-negative (the unilateral contact
/// condition of Signorini 1933).
///
/// The default is the papers' bilateral form. Unilateral contact keeps the corner of a
/// collapsing column out of the wall (fixed ghosts, delta-SPH and Riemann-SPH), but it is
/// not free: a fluid layer in tension is still pulled away from the wall by the fluid and
/// no longer towards it, so it leaves the wall, which worsens the collapsing column's
/// back-wall height and takes the still 3D tank's pressure error beyond its bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallContact {
    /// A wall pair carries only compression: with fluid particle `i`, the contributor's
    /// pressure enters the pair as `p_b' = max(p_b, 0) + max(-p_i, 0)`, so that
    /// `p_i + p_b' = max(p_i, 0) + max(p_b, 0)`. Exact for the pair sums of the form
    /// `p_i + p_b` (delta-SPH, the Riemann problem's `p*` and `u*`); in the symmetric
    /// `p_i / rho_i^2 + p_b' / rho_b^2` of WCSPH the remaining pull is
    /// `|p_i| (1 / rho_b^2 - 1 / rho_i^2)`, of the order of the density error. A pair in
    /// which both pressures are non-negative is unchanged.
    Unilateral,
    /// The pair uses `p_b` as the model sets it (the papers' form, the default): a wall
    /// pulls a fluid particle under tension.
    #[default]
    Bilateral,
}

impl WallContact {
    /// The contributor pressure a pair with fluid pressure `p_i` uses.
    #[inline(always)]
    pub fn pair_pressure<R: Real>(self, p_i: R, p_b: R) -> R {
        match self {
            WallContact::Unilateral => p_b.max(R::zero()) + (-p_i).max(R::zero()),
            WallContact::Bilateral => p_b,
        }
    }
}

/// The boundary contributors of one step, as the operators read them.
///
/// All slices have one entry per contributor, except `normal`, which is empty for
/// [`ContributorKind::Volume`], and `v_viscous`, which may be empty.
#[derive(Clone, Copy, Debug)]
pub struct Contributors<'a, R: Real, const D: usize> {
    /// How the contributors are weighted.
    pub kind: ContributorKind,
    /// Positions (particle centres or element centroids).
    pub x: &'a [Vector<R, D>],
    /// Velocities in the kinematic terms (continuity, Riemann problems): the wall's own.
    pub v: &'a [Vector<R, D>],
    /// Velocities in the viscous terms (a no-slip model's extrapolated `2 v_wall - v~`), or
    /// empty to use `v` there too.
    pub v_viscous: &'a [Vector<R, D>],
    /// Densities.
    pub rho: &'a [R],
    /// Pressures.
    pub p: &'a [R],
    /// Volumes `V_b` (volume kind) or areas `S_b` (surface kind; lengths in 2D).
    pub measure: &'a [R],
    /// Unit normals pointing out of the fluid (surface kind only).
    pub normal: &'a [Vector<R, D>],
    /// How surface terms are closed (surface kind only).
    pub closure: SurfaceClosure,
    /// How the wall shear enters the Morris viscous sum (surface kind only).
    pub wall_shear: WallShear,
    /// Whether the pairs may carry tension.
    pub contact: WallContact,
    /// How gradient sums are renormalised along the walls (surface kind only).
    pub tangential: TangentialRenormalisation,
}

impl<'a, R: Real, const D: usize> Contributors<'a, R, D> {
    /// Particle-like contributors (dummy or ghost particles): partners `b` at `x` with
    /// velocity `v`, density `rho`, pressure `p` and volume `V_b = volume`, entering the
    /// sums as fluid particles do, `m_b = rho_b V_b`; the same velocity in the viscous
    /// terms, bilateral contact. An error if a field has other than one entry per
    /// contributor.
    pub fn volume(
        x: &'a [Vector<R, D>],
        v: &'a [Vector<R, D>],
        rho: &'a [R],
        p: &'a [R],
        volume: &'a [R],
    ) -> Result<Self, Error> {
        check_contributor_lengths(
            x.len(),
            &[
                (Field::Velocity, v.len()),
                (Field::Density, rho.len()),
                (Field::Pressure, p.len()),
                (Field::Volume, volume.len()),
            ],
        )?;
        Ok(Contributors {
            x,
            v,
            rho,
            p,
            measure: volume,
            ..Contributors::none()
        })
    }

    /// Surface contributors (the boundary integral of Ferrand et al. 2013): quadrature
    /// points `s` at `x` with unit normals `normal` out of the fluid, weights `S_s = area`
    /// (lengths in 2D), and the wall's velocity, density and pressure there; gradient sums
    /// gain `S_s W_is n_s` terms and are divided by `gamma_i`. Exact closure, the same
    /// velocity in the viscous terms, bilateral contact, geometric tangential
    /// renormalisation (set the fields to change them). An error if a field has other than
    /// one entry per point.
    pub fn surface(
        x: &'a [Vector<R, D>],
        v: &'a [Vector<R, D>],
        rho: &'a [R],
        p: &'a [R],
        area: &'a [R],
        normal: &'a [Vector<R, D>],
    ) -> Result<Self, Error> {
        // Area and normals first, so that `volume` never reports the areas as volumes.
        check_contributor_lengths(
            x.len(),
            &[(Field::Area, area.len()), (Field::Normal, normal.len())],
        )?;
        Ok(Contributors {
            kind: ContributorKind::Surface,
            normal,
            ..Contributors::volume(x, v, rho, p, area)?
        })
    }

    /// No contributors at all (integral neglect).
    pub fn none() -> Self {
        Contributors {
            kind: ContributorKind::Volume,
            x: &[],
            v: &[],
            v_viscous: &[],
            rho: &[],
            p: &[],
            measure: &[],
            normal: &[],
            closure: SurfaceClosure::Exact,
            wall_shear: WallShear::Continuous,
            contact: WallContact::Bilateral,
            tangential: TangentialRenormalisation::Geometric,
        }
    }

    /// The number of contributors.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// What a boundary model is given to set its contributors' states for a step.
#[derive(Clone, Copy, Debug)]
pub struct BoundaryContext<'a, R: Real, const D: usize, K> {
    /// The simulation's kernel.
    pub kernel: K,
    /// The domain (minimum-image separations between contributors and fluid).
    pub domain: &'a crate::Domain<R, D>,
    /// The fluid particles at the current stage.
    pub fluid: &'a Particles<R, D>,
    /// Row `b`: the fluid particles within the kernel support of contributor `b`.
    pub fluid_near_contributor: &'a NeighborList,
    /// Row `i`: the contributors within the kernel support of fluid particle `i`.
    pub contributors_near_fluid: &'a NeighborList,
    /// The equation of state (to turn extrapolated pressures into densities).
    pub eos: &'a EquationOfState<R>,
    /// The body force (gravity) per unit mass at this time.
    pub body_force: Vector<R, D>,
    /// The simulated time.
    pub time: R,
    /// `r_c^2`, the squared support radius: list entries farther apart are not partners
    /// (the lists may be built with a Verlet skin, see
    /// [`crate::operators::Interactions::cutoff_squared`]).
    pub cutoff_squared: R,
}

/// A boundary model: places contributors, sets their states, exposes them to the operators.
///
/// The driver calls, once per rate evaluation, [`BoundaryModel::place`], then fills the
/// neighbour lists between fluid and [`BoundaryModel::positions`], then
/// [`BoundaryModel::prepare`]; the operators read [`BoundaryModel::contributors`] and
/// [`BoundaryModel::renormalisation`]. No scheme has a special case for any model.
pub trait BoundaryModel<R: Real, const D: usize>: Send + Sync {
    /// A short name for tables and errors.
    const NAME: &'static str;

    /// Places the contributors for the fluid state at `time` (regenerates mirrored
    /// ghosts, moves walls with a prescribed motion).
    fn place(&mut self, fluid: &Particles<R, D>, time: R) -> Result<(), Error>;

    /// Contributor positions after [`BoundaryModel::place`].
    fn positions(&self) -> &[Vector<R, D>];

    /// Sets the contributors' states (and `gamma_i`, if the model has one) from the fluid.
    fn prepare<K: Kernel<R, D>>(
        &mut self,
        context: &BoundaryContext<'_, R, D, K>,
    ) -> Result<(), Error>;

    /// The contributors with their states, for the operators.
    fn contributors(&self) -> Contributors<'_, R, D>;

    /// The renormalisation `gamma_i` per fluid particle, or `None` for 1 everywhere.
    fn renormalisation(&self) -> Option<&[R]> {
        None
    }

    /// Whether [`BoundaryModel::place`] keeps the same contributors, in the same order,
    /// only moving them, and [`BoundaryModel::prepare`] reads its lists only through
    /// pairs within [`BoundaryContext::cutoff_squared`]: then the driver may reuse lists
    /// built with a Verlet skin while no point has moved farther than the skin allows.
    /// Models that regenerate their contributors (mirrored ghosts) keep this default.
    fn contributors_persist(&self) -> bool {
        false
    }

    /// Called by the driver on every fluid particle after each position update: a model
    /// whose wall is a mirror of the fluid returns the particle's image when the update
    /// carried it through the wall (see `MirroredGhosts` in `sph-boundaries`), `None` when
    /// it stays where it is. Models whose walls hold the fluid by their forces alone keep
    /// this default, which never moves a particle.
    fn confine(
        &self,
        _x: &Vector<R, D>,
        _v: &Vector<R, D>,
    ) -> Option<(Vector<R, D>, Vector<R, D>)> {
        None
    }
}

/// Integral neglect: no boundary term at all, the free-surface default.
///
/// The kernel support is simply truncated where there is no fluid, which is exactly the
/// free-surface condition of SPH (Colagrossi, Antuono & Le Touzé 2009).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IntegralNeglect;

impl<R: Real, const D: usize> BoundaryModel<R, D> for IntegralNeglect {
    const NAME: &'static str = "integral neglect";

    fn place(&mut self, _fluid: &Particles<R, D>, _time: R) -> Result<(), Error> {
        Ok(())
    }

    fn positions(&self) -> &[Vector<R, D>] {
        &[]
    }

    fn prepare<K: Kernel<R, D>>(
        &mut self,
        _context: &BoundaryContext<'_, R, D, K>,
    ) -> Result<(), Error> {
        Ok(())
    }

    fn contributors(&self) -> Contributors<'_, R, D> {
        Contributors::none()
    }

    fn contributors_persist(&self) -> bool {
        true
    }
}

/// An error naming the first field whose length is not `n`, the number of contributors.
fn check_contributor_lengths(n: usize, lengths: &[(Field, usize)]) -> Result<(), Error> {
    match lengths.iter().find(|(_, len)| *len != n) {
        Some(&(field, found)) => Err(Error::LengthMismatch {
            field,
            expected: n,
            found,
        }),
        None => Ok(()),
    }
}
