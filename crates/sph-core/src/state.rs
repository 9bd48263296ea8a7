//! The driver's data between two steps: particles, time, step, registered fields and the
//! rates an integrator carries into the next step. Checkpoint readers and writers need only
//! this, not the schemes that produce it.

use serde::{Deserialize, Serialize};

use crate::{Particles, Real, RegisteredFields, Vector};

/// The state of a simulation between two steps: what a checkpoint holds and a restart
/// continues from (`Simulation::state` and `Simulation::restore` in `sph-schemes`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "R: Real + Serialize + for<'a> Deserialize<'a>")]
pub struct SimulationState<R: Real, const D: usize> {
    /// The particles, in the simulation's current (possibly reordered) order.
    pub particles: Particles<R, D>,
    /// The simulated time.
    pub time: R,
    /// The number of steps taken.
    pub step: u64,
    /// For each particle, its index in the initial particle set.
    pub original_index: Vec<u32>,
    /// Rate evaluations since the last locality reordering.
    pub evaluations_since_reorder: u32,
    /// The registered fields, in the particles' order.
    pub fields: RegisteredFields<R, D>,
    /// The rates the integrator carries into the next step, if it carries any (the
    /// leapfrog and position Verlet reuse the last evaluation).
    pub rates: Option<CachedRates<R, D>>,
}

impl<R: Real, const D: usize> SimulationState<R, D> {
    /// The state borrowed.
    pub fn view(&self) -> SimulationStateView<'_, R, D> {
        SimulationStateView {
            particles: &self.particles,
            time: self.time,
            step: self.step,
            original_index: &self.original_index,
            evaluations_since_reorder: self.evaluations_since_reorder,
            fields: &self.fields,
            rates: self.rates.as_ref().map(|r| CachedRatesView {
                acceleration: &r.acceleration,
                density_rate: &r.density_rate,
                fields: &r.fields,
            }),
        }
    }
}

/// A [`SimulationState`] borrowed from where it lives (a running simulation): what a
/// checkpoint writes, without a copy of the particles.
#[derive(Clone, Copy, Debug)]
pub struct SimulationStateView<'a, R: Real, const D: usize> {
    /// The particles, in the simulation's current order.
    pub particles: &'a Particles<R, D>,
    /// The simulated time.
    pub time: R,
    /// The number of steps taken.
    pub step: u64,
    /// For each particle, its index in the initial particle set.
    pub original_index: &'a [u32],
    /// Rate evaluations since the last locality reordering.
    pub evaluations_since_reorder: u32,
    /// The registered fields.
    pub fields: &'a RegisteredFields<R, D>,
    /// The rates the integrator carries into the next step, if any.
    pub rates: Option<CachedRatesView<'a, R, D>>,
}

impl<R: Real, const D: usize> SimulationStateView<'_, R, D> {
    /// An owned copy of the borrowed state.
    pub fn to_state(&self) -> SimulationState<R, D> {
        SimulationState {
            particles: self.particles.clone(),
            time: self.time,
            step: self.step,
            original_index: self.original_index.to_vec(),
            evaluations_since_reorder: self.evaluations_since_reorder,
            fields: self.fields.clone(),
            rates: self.rates.map(|r| CachedRates {
                acceleration: r.acceleration.to_vec(),
                density_rate: r.density_rate.to_vec(),
                fields: r.fields.clone(),
            }),
        }
    }
}

/// [`CachedRates`] borrowed.
#[derive(Clone, Copy, Debug)]
pub struct CachedRatesView<'a, R: Real, const D: usize> {
    /// `dv/dt` per particle.
    pub acceleration: &'a [Vector<R, D>],
    /// `drho/dt` per particle.
    pub density_rate: &'a [R],
    /// The rates of the advanced registered fields.
    pub fields: &'a RegisteredFields<R, D>,
}

/// Accelerations and density rates of the last evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "R: Real + Serialize + for<'a> Deserialize<'a>")]
pub struct CachedRates<R: Real, const D: usize> {
    /// `dv/dt` per particle, body force included.
    pub acceleration: Vec<Vector<R, D>>,
    /// `drho/dt` per particle.
    pub density_rate: Vec<R>,
    /// The rates of the advanced registered fields.
    pub fields: RegisteredFields<R, D>,
}
