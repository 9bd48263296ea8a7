use serde::{Deserialize, Serialize};

use crate::Error;

/// A reordering of `n` entries in gather form: after applying it, entry `i` holds what
/// was entry `order[i]` before.
///
/// Built by neighbour finders (for example a Morton/Z-order sort of particles by cell) and
/// applied to every per-particle array through [`Permute`], so that particles close in
/// space are close in memory.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<u32>", into = "Vec<u32>")]
pub struct Permutation {
    order: Vec<u32>,
}

impl TryFrom<Vec<u32>> for Permutation {
    type Error = Error;

    fn try_from(order: Vec<u32>) -> Result<Self, Error> {
        Permutation::new(order)
    }
}

impl From<Permutation> for Vec<u32> {
    fn from(p: Permutation) -> Self {
        p.order
    }
}

impl Permutation {
    /// Checks that `order` is a bijection of `0..order.len()`.
    pub fn new(order: Vec<u32>) -> Result<Self, Error> {
        let mut seen = vec![false; order.len()];
        for (i, &o) in order.iter().enumerate() {
            let slot = seen
                .get_mut(o as usize)
                .ok_or_else(|| Error::InvalidPermutation {
                    reason: format!("entry {i} is {o}, out of range for length {}", order.len()),
                })?;
            if *slot {
                return Err(Error::InvalidPermutation {
                    reason: format!("value {o} appears twice (again at entry {i})"),
                });
            }
            *slot = true;
        }
        Ok(Permutation { order })
    }

    /// The identity on `n` entries.
    pub fn identity(n: u32) -> Self {
        Permutation {
            order: (0..n).collect(),
        }
    }

    /// The gather order: new entry `i` is old entry `order()[i]`.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The number of entries.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether it permutes nothing.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The inverse permutation: `inverse().order()[order()[i]] == i`.
    pub fn inverse(&self) -> Permutation {
        let mut inv = vec![0u32; self.order.len()];
        for (i, &o) in self.order.iter().enumerate() {
            inv[o as usize] = i as u32;
        }
        Permutation { order: inv }
    }

    /// Reorders one per-particle array in place (through one scratch copy).
    pub fn apply<T: Clone>(&self, data: &mut [T]) -> Result<(), Error> {
        if data.len() != self.order.len() {
            return Err(Error::PermutationLength {
                permutation: self.order.len(),
                len: data.len(),
            });
        }
        let old = data.to_vec();
        for (slot, &o) in data.iter_mut().zip(&self.order) {
            *slot = old[o as usize].clone();
        }
        Ok(())
    }
}

/// Per-particle state that can be reordered.
///
/// [`crate::Particles`] implements it; a scheme implements it for its own `State` (predicted
/// positions, pressure-solver coefficients) by applying the permutation to each field, so
/// that a space-filling-curve reordering keeps every array aligned.
pub trait Permute {
    /// Applies `permutation` to every per-particle field.
    fn permute(&mut self, permutation: &Permutation) -> Result<(), Error>;
}

impl<T: Clone> Permute for Vec<T> {
    fn permute(&mut self, permutation: &Permutation) -> Result<(), Error> {
        permutation.apply(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_gathers_and_inverse_undoes() {
        let p = Permutation::new(vec![2, 0, 3, 1]).unwrap();
        let mut v = vec!['a', 'b', 'c', 'd'];
        p.apply(&mut v).unwrap();
        assert_eq!(v, vec!['c', 'a', 'd', 'b']);
        p.inverse().apply(&mut v).unwrap();
        assert_eq!(v, vec!['a', 'b', 'c', 'd']);
    }

    #[test]
    fn non_bijections_and_wrong_lengths_are_errors() {
        assert!(Permutation::new(vec![0, 0]).is_err());
        assert!(Permutation::new(vec![0, 2]).is_err());
        let p = Permutation::identity(3);
        assert!(matches!(
            p.apply(&mut [1, 2]),
            Err(Error::PermutationLength {
                permutation: 3,
                len: 2
            })
        ));
    }
}
