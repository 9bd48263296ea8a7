//! The evaluator's paths against the pairwise reference, for any pair equation.

use sph_core::equation::{PairEquation, evaluate_everywhere};
use sph_core::operators::Interactions;
use sph_core::{Kernel, Real, Vector};
use sph_schemes::Rates;

use crate::PropertyFailure;

/// The raw bits of an equation's output, for bit-identity checks.
pub trait OutputBits {
    /// Every component's bits, in a fixed order.
    fn bits(&self) -> Vec<u64>;
}

impl<R: Real, const D: usize> OutputBits for Rates<R, D> {
    fn bits(&self) -> Vec<u64> {
        let mut b: Vec<u64> = self.acceleration.iter().map(|a| a.bits()).collect();
        b.push(self.density_rate.bits());
        b
    }
}

impl OutputBits for f64 {
    fn bits(&self) -> Vec<u64> {
        vec![self.to_bits()]
    }
}

impl OutputBits for f32 {
    fn bits(&self) -> Vec<u64> {
        vec![u64::from(self.to_bits())]
    }
}

impl<R: Real, const D: usize> OutputBits for Vector<R, D> {
    fn bits(&self) -> Vec<u64> {
        self.iter().map(|a| a.bits()).collect()
    }
}

/// Runs `equation` over `it` on every path the interactions allow (pair by pair, pair
/// lanes, cluster lanes) on every instruction set this CPU has, and checks that every run
/// gives the pairwise reference's bits for every particle. Returns the number of runs
/// compared with the reference; the failure names the run, the particle and both values.
pub fn check_equation_paths<R: Real, const D: usize, K: Kernel<R, D>, E>(
    name: &str,
    equation: &E,
    it: &Interactions<'_, R, D, K>,
) -> Result<usize, PropertyFailure>
where
    E: PairEquation<R, D>,
    E::Output: OutputBits + std::fmt::Debug,
{
    let runs = evaluate_everywhere(equation, it);
    let (reference_name, reference) = &runs[0];
    for (run, out) in &runs[1..] {
        for (i, (a, b)) in reference.iter().zip(out).enumerate() {
            if a.bits() != b.bits() {
                return Err(PropertyFailure {
                    component: name.to_string(),
                    property: "every path gives the pairwise bits",
                    detail: format!("particle {i}: {reference_name} {a:?}, {run} {b:?}"),
                });
            }
        }
    }
    Ok(runs.len() - 1)
}
