//! The registered fields a simulation carries, with the rates and saved values its
//! integrators need.

use rayon::prelude::*;
use sph_core::parallel::ELEMENTS_PER_TASK;
use sph_core::{Permutation, Permute, Real, RegisteredFields};

/// The registered fields and, for those the formulation advances, their rates, the rates
/// of the step's start and the values saved at it, all permuted with the particles.
#[derive(Clone, Debug)]
pub(crate) struct CarriedFields<R: Real, const D: usize> {
    pub(crate) values: RegisteredFields<R, D>,
    /// The advanced fields' rates at the last evaluation.
    pub(crate) rates: RegisteredFields<R, D>,
    rates0: RegisteredFields<R, D>,
    saved: RegisteredFields<R, D>,
}

/// `out = a + s b`, element by element.
fn axpy<R: Real>(out: &mut [R], a: &[R], s: R, b: &[R]) {
    out.par_iter_mut()
        .zip(a.par_iter().zip(b.par_iter()))
        .with_min_len(ELEMENTS_PER_TASK)
        .for_each(|(o, (a, b))| *o = *a + s * *b);
}

impl<R: Real, const D: usize> CarriedFields<R, D> {
    /// `values`, the fields named `advanced` advanced (each must be registered).
    pub(crate) fn new(
        values: RegisteredFields<R, D>,
        advanced: &[String],
    ) -> Result<Self, sph_core::Error> {
        let rates = values.zeros_of(advanced)?;
        Ok(CarriedFields {
            rates0: rates.clone(),
            saved: rates.clone(),
            rates,
            values,
        })
    }

    pub(crate) fn zero_rates(&mut self) {
        for f in self.rates.iter_mut() {
            f.values_mut().fill(R::zero());
        }
    }

    /// Saves the advanced fields and their rates (the start of a step).
    pub(crate) fn save(&mut self) {
        for ((saved, rate0), rate) in self
            .saved
            .iter_mut()
            .zip(self.rates0.iter_mut())
            .zip(self.rates.iter())
        {
            let now = self
                .values
                .get(saved.name())
                .expect("advanced fields are registered");
            saved.values_mut().copy_from_slice(now.values());
            rate0.values_mut().copy_from_slice(rate.values());
        }
    }

    /// `f += dt df/dt` with the last rates.
    pub(crate) fn advance(&mut self, dt: R) {
        for rate in self.rates.iter() {
            let f = self
                .values
                .get_mut(rate.name())
                .expect("advanced fields are registered");
            f.values_mut()
                .par_iter_mut()
                .zip(rate.values().par_iter())
                .with_min_len(ELEMENTS_PER_TASK)
                .for_each(|(f, r)| *f += dt * *r);
        }
    }

    /// `f = f_saved + dt df/dt` with the last rates.
    pub(crate) fn set_from_saved(&mut self, dt: R) {
        for (rate, saved) in self.rates.iter().zip(self.saved.iter()) {
            let f = self
                .values
                .get_mut(rate.name())
                .expect("advanced fields are registered");
            axpy(f.values_mut(), saved.values(), dt, rate.values());
        }
    }

    /// `f = f_saved + half (df/dt_saved + df/dt)`: the trapezoidal corrector.
    pub(crate) fn trapezoid(&mut self, half: R) {
        for ((rate, rate0), saved) in self
            .rates
            .iter()
            .zip(self.rates0.iter())
            .zip(self.saved.iter())
        {
            let f = self
                .values
                .get_mut(rate.name())
                .expect("advanced fields are registered");
            f.values_mut()
                .par_iter_mut()
                .zip(saved.values().par_iter())
                .zip(rate0.values().par_iter().zip(rate.values().par_iter()))
                .with_min_len(ELEMENTS_PER_TASK)
                .for_each(|((f, s), (r0, r))| *f = *s + half * (*r0 + *r));
        }
    }
}

impl<R: Real, const D: usize> Permute for CarriedFields<R, D> {
    fn permute(&mut self, permutation: &Permutation) -> Result<(), sph_core::Error> {
        self.values.permute(permutation)?;
        self.rates.permute(permutation)?;
        self.rates0.permute(permutation)?;
        self.saved.permute(permutation)
    }
}
