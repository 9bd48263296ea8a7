//! Heat conduction: Cleary, P. W. and Monaghan, J. J. (1999), "Conduction modelling using
//! smoothed particle hydrodynamics", J. Comput. Phys. 148, 227-264.
//!
//! The energy equation `rho c dT/dt = div(k grad T)` with Brookshaw's (1985) SPH second
//! derivative and, as Cleary & Monaghan propose, the harmonic mean of the conductivities,
//! which keeps the heat flux continuous across a jump in `k` (two bodies in contact):
//!
//! ```text
//! c_i dT_i/dt = sum_j 4 m_j / (rho_i rho_j) * k_i k_j / (k_i + k_j)
//!                     * (T_i - T_j) * r_ij . grad_i W_ij / (r_ij^2 + eta^2)
//! ```
//!
//! with `eta = 0`: `r_ij . grad_i W_ij / r_ij^2` is their `F_ij` (`grad_i W_ij = r_ij F_ij`).
//! A positive `eta^2` (`0.01 h^2` in Monaghan 2005, as in the Morris viscosity) is an
//! option; at a fixed `h / dx` it biases the diffusivity by a resolution-independent
//! amount, which shows as an error floor in the contact validation. Each pair's two terms
//! are equal and opposite after multiplying by `m c`, so `sum_i m_i c_i T_i` (the heat
//! content) is conserved to round-off. Boundary contributors add nothing: walls are
//! adiabatic.

use sph_core::equation::{LanePair, PairEquation, ParticleLanes, evaluate_with};
use sph_core::lane::{Lane, dot};
use sph_core::operators::Interactions;
use sph_core::{Error as InputError, Kernel, Real, RegisteredFields};

use crate::Error;
use crate::with_fields::FieldEquation;

/// Heat conduction of Cleary & Monaghan (1999) on three registered scalar fields: the
/// temperature it advances, and per-particle conductivity `k` and specific heat capacity
/// `c`, both positive.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatConduction<R> {
    /// The temperature field (advanced).
    pub temperature: String,
    /// The conductivity field `k` (read).
    pub conductivity: String,
    /// The specific heat capacity field `c` (read).
    pub heat_capacity: String,
    /// `eta^2 / h^2` (0 in Cleary & Monaghan 1999).
    pub regularisation: R,
}

impl<R: Real> HeatConduction<R> {
    /// The fields `temperature`, `conductivity` and `heat_capacity`, `eta = 0`.
    pub fn new() -> Self {
        HeatConduction {
            temperature: "temperature".into(),
            conductivity: "conductivity".into(),
            heat_capacity: "heat_capacity".into(),
            regularisation: R::zero(),
        }
    }
}

impl<R: Real> HeatConduction<R> {
    /// The pair sum over `fields`. Errors: a field missing or not scalar, a conductivity
    /// or heat capacity that is not positive (naming the particle).
    pub fn sum<'a, const D: usize>(
        &self,
        fields: &'a RegisteredFields<R, D>,
    ) -> Result<HeatConductionSum<'a, R>, Error> {
        let sum = HeatConductionSum {
            temperature: fields.scalar(&self.temperature)?,
            conductivity: fields.scalar(&self.conductivity)?,
            heat_capacity: fields.scalar(&self.heat_capacity)?,
            regularisation: self.regularisation,
        };
        positive(&self.conductivity, sum.conductivity)?;
        positive(&self.heat_capacity, sum.heat_capacity)?;
        Ok(sum)
    }
}

impl<R: Real> Default for HeatConduction<R> {
    fn default() -> Self {
        HeatConduction::new()
    }
}

/// The pair sum of [`HeatConduction`] over borrowed fields, its output `dT_i/dt`
/// ([`HeatConduction::sum`]).
#[derive(Clone, Copy, Debug)]
pub struct HeatConductionSum<'a, R> {
    temperature: &'a [R],
    conductivity: &'a [R],
    heat_capacity: &'a [R],
    regularisation: R,
}

/// What the sum reads of particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct Own<L> {
    temperature: L,
    conductivity: L,
    /// `4 / rho_i`.
    four_over_rho: L,
}

impl<R: Real, const D: usize> PairEquation<R, D> for HeatConductionSum<'_, R> {
    type Own<L: Lane<R>> = Own<L>;
    type Sum<L: Lane<R>> = L;
    type Output = R;

    #[inline(always)]
    fn own<L: Lane<R>>(&self, i: &ParticleLanes<L, D>) -> Own<L> {
        Own {
            temperature: i.gather_scalar(self.temperature),
            conductivity: i.gather_scalar(self.conductivity),
            four_over_rho: L::splat(R::of(4.0)) / i.rho,
        }
    }

    #[inline(always)]
    fn pair<L: Lane<R>>(&self, i: &Own<L>, pair: &LanePair<L, D>) -> L {
        let t_j = pair.gather_scalar(self.temperature);
        let k_j = pair.gather_scalar(self.conductivity);
        let k = i.conductivity * k_j / (i.conductivity + k_j);
        let r2 = dot(&pair.r_ij, &pair.r_ij);
        let f =
            dot(&pair.r_ij, &pair.grad_w) / (r2 + L::splat(self.regularisation) * pair.h * pair.h);
        let term = i.four_over_rho * (pair.mass / pair.rho) * k * (i.temperature - t_j) * f;
        // Walls are adiabatic; particles at one point (r = 0, F_ij = 0/0) exchange nothing.
        let exchanges = L::select(r2.greater_than(L::empty()), term, L::empty());
        L::select(pair.contributor, L::empty(), exchanges)
    }

    #[inline(always)]
    fn finish<K: Kernel<R, D>>(&self, _: &Interactions<'_, R, D, K>, i: usize, sum: R) -> R {
        sum / self.heat_capacity[i]
    }
}

fn positive<R: Real>(name: &str, values: &[R]) -> Result<(), Error> {
    match values.iter().position(|v| !(v.finite() && *v > R::zero())) {
        None => Ok(()),
        Some(index) => Err(InputError::FieldValue {
            name: name.to_owned(),
            index,
            value: values[index].to_f64(),
            expected: "positive and finite",
        }
        .into()),
    }
}

impl<R: Real, const D: usize> FieldEquation<R, D> for HeatConduction<R> {
    fn advanced_fields(&self) -> Vec<String> {
        vec![self.temperature.clone()]
    }

    fn add_rates<K: Kernel<R, D>>(
        &self,
        interactions: &Interactions<'_, R, D, K>,
        fields: &RegisteredFields<R, D>,
        rates: &mut RegisteredFields<R, D>,
    ) -> Result<(), Error> {
        let sum = self.sum(fields)?;
        evaluate_with(
            &sum,
            interactions,
            rates.scalar_mut(&self.temperature)?,
            |rate: &mut R, added| *rate += added,
        );
        Ok(())
    }
}
