use serde::{Deserialize, Serialize};

use crate::{Error, Field, Permutation, Permute, Real, Vector, assert_supported_dim};

/// The smoothing length `h` of a particle set: one value for all, or one per particle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothingLength<R> {
    /// The same `h` for every particle.
    Uniform(R),
    /// Particle `i` has `h[i]` (adaptive-resolution and variable-h schemes).
    PerParticle(Vec<R>),
}

impl<R: Real> SmoothingLength<R> {
    /// `h_i`.
    #[inline(always)]
    pub fn at(&self, i: usize) -> R {
        match self {
            SmoothingLength::Uniform(h) => *h,
            SmoothingLength::PerParticle(h) => h[i],
        }
    }

    /// The largest `h_i`, which sizes a neighbour search.
    pub fn max(&self) -> R {
        match self {
            SmoothingLength::Uniform(h) => *h,
            SmoothingLength::PerParticle(h) => h.iter().copied().fold(R::zero(), R::max),
        }
    }
}

/// Disjoint borrows of the fields of [`Particles`] (from [`Particles::fields_mut`]).
#[derive(Debug)]
pub struct FieldsMut<'a, R: Real, const D: usize> {
    /// Positions.
    pub x: &'a mut [Vector<R, D>],
    /// Velocities.
    pub v: &'a mut [Vector<R, D>],
    /// Masses (fixed).
    pub m: &'a [R],
    /// Densities.
    pub rho: &'a mut [R],
    /// Pressures.
    pub p: &'a mut [R],
}

/// Fluid particles in structure-of-arrays form: positions `x`, velocities `v`, masses
/// `m`, densities `rho`, pressures `p` and smoothing lengths `h`.
///
/// Built only through [`Particles::new`] (or deserialised, which runs the same checks):
/// the set is non-empty, every array has one entry per particle, every value is finite,
/// and masses, densities and smoothing lengths are positive. Slices handed out by the
/// `_mut` accessors cannot change the number of particles. Scheme-specific fields live in
/// the scheme's own state, kept aligned through [`Permute`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "ParticleFields<R, D>",
    into = "ParticleFields<R, D>",
    bound = "R: Real + Serialize + for<'a> Deserialize<'a>"
)]
pub struct Particles<R: Real, const D: usize> {
    x: Vec<Vector<R, D>>,
    v: Vec<Vector<R, D>>,
    m: Vec<R>,
    rho: Vec<R>,
    p: Vec<R>,
    h: SmoothingLength<R>,
}

/// The unchecked fields of [`Particles`], as they are serialised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "R: Real + Serialize + for<'a> Deserialize<'a>")]
pub struct ParticleFields<R: Real, const D: usize> {
    /// Positions.
    pub x: Vec<Vector<R, D>>,
    /// Velocities.
    pub v: Vec<Vector<R, D>>,
    /// Masses.
    pub m: Vec<R>,
    /// Densities.
    pub rho: Vec<R>,
    /// Pressures.
    pub p: Vec<R>,
    /// Smoothing lengths.
    pub h: SmoothingLength<R>,
}

impl<R: Real, const D: usize> TryFrom<ParticleFields<R, D>> for Particles<R, D> {
    type Error = Error;

    fn try_from(f: ParticleFields<R, D>) -> Result<Self, Error> {
        Particles::new(f.x, f.v, f.m, f.rho, f.h)?.with_pressure(f.p)
    }
}

impl<R: Real, const D: usize> From<Particles<R, D>> for ParticleFields<R, D> {
    fn from(p: Particles<R, D>) -> Self {
        ParticleFields {
            x: p.x,
            v: p.v,
            m: p.m,
            rho: p.rho,
            p: p.p,
            h: p.h,
        }
    }
}

fn check_len(field: Field, expected: usize, found: usize) -> Result<(), Error> {
    if expected == found {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            field,
            expected,
            found,
        })
    }
}

fn check_vectors<R: Real, const D: usize>(
    field: Field,
    values: &[Vector<R, D>],
) -> Result<(), Error> {
    for (index, value) in values.iter().enumerate() {
        if let Some(component) = (0..D).find(|&k| !value[k].finite()) {
            return Err(Error::NonFinite {
                field,
                index,
                component,
                value: value[component].to_f64(),
            });
        }
    }
    Ok(())
}

fn check_scalars<R: Real>(field: Field, values: &[R], positive: bool) -> Result<(), Error> {
    for (index, &value) in values.iter().enumerate() {
        if !value.finite() {
            return Err(Error::NonFinite {
                field,
                index,
                component: 0,
                value: value.to_f64(),
            });
        }
        if positive && value <= R::zero() {
            return Err(Error::NonPositive {
                field,
                index,
                value: value.to_f64(),
            });
        }
    }
    Ok(())
}

impl<R: Real, const D: usize> Particles<R, D> {
    /// Builds a validated particle set with zero pressure.
    ///
    /// Errors: an empty set, arrays of unequal length, any non-finite value, or a mass,
    /// density or smoothing length that is not positive; the error names the field and the
    /// first offending particle.
    pub fn new(
        x: Vec<Vector<R, D>>,
        v: Vec<Vector<R, D>>,
        m: Vec<R>,
        rho: Vec<R>,
        h: SmoothingLength<R>,
    ) -> Result<Self, Error> {
        assert_supported_dim::<D>();
        let n = x.len();
        if n == 0 {
            return Err(Error::Empty {
                what: "particle set",
            });
        }
        if u32::try_from(n).is_err() {
            return Err(Error::IndexOverflow {
                what: "particles",
                count: n,
            });
        }
        check_len(Field::Velocity, n, v.len())?;
        check_len(Field::Mass, n, m.len())?;
        check_len(Field::Density, n, rho.len())?;
        check_vectors(Field::Position, &x)?;
        check_vectors(Field::Velocity, &v)?;
        check_scalars(Field::Mass, &m, true)?;
        check_scalars(Field::Density, &rho, true)?;
        match &h {
            SmoothingLength::Uniform(h) => check_scalars(Field::SmoothingLength, &[*h], true)?,
            SmoothingLength::PerParticle(h) => {
                check_len(Field::SmoothingLength, n, h.len())?;
                check_scalars(Field::SmoothingLength, h, true)?;
            }
        }
        Ok(Particles {
            x,
            v,
            m,
            rho,
            p: vec![R::zero(); n],
            h,
        })
    }

    /// Sets the pressures (one finite value per particle).
    pub fn with_pressure(mut self, p: Vec<R>) -> Result<Self, Error> {
        check_len(Field::Pressure, self.len(), p.len())?;
        check_scalars(Field::Pressure, &p, false)?;
        self.p = p;
        Ok(self)
    }

    /// The number of particles (at least one).
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Always `false`: a particle set is never empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Positions.
    #[inline]
    pub fn x(&self) -> &[Vector<R, D>] {
        &self.x
    }

    /// Positions, mutable.
    #[inline]
    pub fn x_mut(&mut self) -> &mut [Vector<R, D>] {
        &mut self.x
    }

    /// Velocities.
    #[inline]
    pub fn v(&self) -> &[Vector<R, D>] {
        &self.v
    }

    /// Velocities, mutable.
    #[inline]
    pub fn v_mut(&mut self) -> &mut [Vector<R, D>] {
        &mut self.v
    }

    /// Masses.
    #[inline]
    pub fn m(&self) -> &[R] {
        &self.m
    }

    /// Densities.
    #[inline]
    pub fn rho(&self) -> &[R] {
        &self.rho
    }

    /// Densities, mutable.
    #[inline]
    pub fn rho_mut(&mut self) -> &mut [R] {
        &mut self.rho
    }

    /// Pressures.
    #[inline]
    pub fn p(&self) -> &[R] {
        &self.p
    }

    /// Pressures, mutable.
    #[inline]
    pub fn p_mut(&mut self) -> &mut [R] {
        &mut self.p
    }

    /// The smoothing length description.
    #[inline]
    pub fn smoothing_length(&self) -> &SmoothingLength<R> {
        &self.h
    }

    /// Every field at once, the evolving ones mutable: integrators update positions from
    /// velocities and pressures from densities in one pass.
    pub fn fields_mut(&mut self) -> FieldsMut<'_, R, D> {
        FieldsMut {
            x: &mut self.x,
            v: &mut self.v,
            m: &self.m,
            rho: &mut self.rho,
            p: &mut self.p,
        }
    }

    /// The smoothing length of particle `i`.
    #[inline(always)]
    pub fn h(&self, i: usize) -> R {
        self.h.at(i)
    }

    /// The largest smoothing length, which sizes a neighbour search.
    pub fn h_max(&self) -> R {
        self.h.max()
    }

    /// Volumes `V_i = m_i / rho_i`.
    pub fn volumes(&self) -> impl ExactSizeIterator<Item = R> + '_ {
        self.m.iter().zip(&self.rho).map(|(&m, &rho)| m / rho)
    }

    /// Re-checks every field after the arrays were changed through the `_mut` accessors
    /// (a blow-up check): the first non-finite or non-positive value is an error.
    pub fn validate(&self) -> Result<(), Error> {
        check_vectors(Field::Position, &self.x)?;
        check_vectors(Field::Velocity, &self.v)?;
        check_scalars(Field::Density, &self.rho, true)?;
        check_scalars(Field::Pressure, &self.p, false)
    }
}

impl<R: Real, const D: usize> Permute for Particles<R, D> {
    fn permute(&mut self, permutation: &Permutation) -> Result<(), Error> {
        // Check once up front so a failure leaves every field untouched.
        if permutation.len() != self.len() {
            return Err(Error::PermutationLength {
                permutation: permutation.len(),
                len: self.len(),
            });
        }
        permutation.apply(&mut self.x)?;
        permutation.apply(&mut self.v)?;
        permutation.apply(&mut self.m)?;
        permutation.apply(&mut self.rho)?;
        permutation.apply(&mut self.p)?;
        if let SmoothingLength::PerParticle(h) = &mut self.h {
            permutation.apply(h)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type V = Vector<f64, 2>;

    fn three() -> Particles<f64, 2> {
        Particles::new(
            vec![V::new(0.0, 0.0), V::new(1.0, 0.0), V::new(2.0, 0.0)],
            vec![V::zeros(), V::new(1.0, 0.0), V::new(2.0, 0.0)],
            vec![1.0, 2.0, 3.0],
            vec![1.0; 3],
            SmoothingLength::PerParticle(vec![0.1, 0.2, 0.3]),
        )
        .unwrap()
    }

    #[test]
    fn bad_input_names_field_and_particle() {
        let e = Particles::<f64, 2>::new(
            vec![],
            vec![],
            vec![],
            vec![],
            SmoothingLength::Uniform(1.0),
        );
        assert!(matches!(e, Err(Error::Empty { .. })));
        let e = Particles::new(
            vec![V::zeros(), V::new(f64::NAN, 0.0)],
            vec![V::zeros(); 2],
            vec![1.0; 2],
            vec![1.0; 2],
            SmoothingLength::Uniform(1.0),
        );
        assert!(matches!(
            e,
            Err(Error::NonFinite {
                field: Field::Position,
                index: 1,
                component: 0,
                ..
            })
        ));
        let e = Particles::new(
            vec![V::zeros(); 2],
            vec![V::zeros(); 2],
            vec![1.0, -1.0],
            vec![1.0; 2],
            SmoothingLength::Uniform(1.0),
        );
        assert!(matches!(
            e,
            Err(Error::NonPositive {
                field: Field::Mass,
                index: 1,
                ..
            })
        ));
        let e = Particles::new(
            vec![V::zeros(); 2],
            vec![V::zeros(); 2],
            vec![1.0; 2],
            vec![1.0; 2],
            SmoothingLength::PerParticle(vec![1.0, 0.0]),
        );
        assert!(matches!(
            e,
            Err(Error::NonPositive {
                field: Field::SmoothingLength,
                index: 1,
                ..
            })
        ));
        let e = Particles::new(
            vec![V::zeros(); 2],
            vec![V::zeros(); 3],
            vec![1.0; 2],
            vec![1.0; 2],
            SmoothingLength::Uniform(1.0),
        );
        assert!(matches!(
            e,
            Err(Error::LengthMismatch {
                field: Field::Velocity,
                expected: 2,
                found: 3
            })
        ));
    }

    #[test]
    fn permutation_moves_every_field_together() {
        let mut p = three().with_pressure(vec![10.0, 20.0, 30.0]).unwrap();
        let perm = Permutation::new(vec![2, 0, 1]).unwrap();
        p.permute(&perm).unwrap();
        assert_eq!(p.m(), &[3.0, 1.0, 2.0]);
        assert_eq!(p.p(), &[30.0, 10.0, 20.0]);
        assert_eq!(p.x()[0], V::new(2.0, 0.0));
        assert_eq!(p.v()[1], V::zeros());
        assert_eq!(p.h(0), 0.3);
        assert!(p.permute(&Permutation::identity(2)).is_err());
        assert_eq!(p.m(), &[3.0, 1.0, 2.0], "a failed permute changed the data");
    }

    #[test]
    fn serde_round_trip_validates() {
        let p = three();
        let json = serde_json::to_string(&p).unwrap();
        let back: Particles<f64, 2> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p);
        let broken = json.replace("[1.0,2.0,3.0]", "[1.0,-2.0,3.0]");
        assert_ne!(broken, json);
        assert!(serde_json::from_str::<Particles<f64, 2>>(&broken).is_err());
    }
}
