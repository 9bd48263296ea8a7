//! Per-particle fields registered by name beside the fixed ones of [`crate::Particles`]:
//! a temperature, a stress tensor, a transport velocity.
//!
//! A field holds `components` reals per particle, stored flat (`values[i * components + k]`
//! is component `k` of particle `i`; a tensor's components are row-major). Whoever carries a
//! [`RegisteredFields`] beside the particles permutes it with them ([`Permute`]), so the
//! values stay aligned through locality reorderings.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::{Error, Matrix, Permutation, Permute, Real, Vector};

/// What a registered field holds per particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldKind {
    /// One real.
    Scalar,
    /// `D` reals.
    Vector,
    /// `D x D` reals, row-major.
    Tensor,
}

impl FieldKind {
    /// Reals per particle in `d` dimensions: 1, `d` or `d^2`.
    pub fn components(self, d: usize) -> usize {
        match self {
            FieldKind::Scalar => 1,
            FieldKind::Vector => d,
            FieldKind::Tensor => d * d,
        }
    }
}

impl fmt::Display for FieldKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FieldKind::Scalar => "scalar",
            FieldKind::Vector => "vector",
            FieldKind::Tensor => "tensor",
        })
    }
}

/// One registered field: its name, kind and flat values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegisteredField<R> {
    name: String,
    kind: FieldKind,
    values: Vec<R>,
}

impl<R: Real> RegisteredField<R> {
    /// The name it was registered under.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What it holds per particle.
    pub fn kind(&self) -> FieldKind {
        self.kind
    }

    /// All values, particle after particle.
    pub fn values(&self) -> &[R] {
        &self.values
    }

    /// All values, mutable (the length cannot change).
    pub fn values_mut(&mut self) -> &mut [R] {
        &mut self.values
    }
}

/// The fields registered for a particle set of a fixed size, in registration order.
///
/// Built empty with [`RegisteredFields::new`] and grown with `register_*`, each of which
/// checks the name (non-empty, not taken), the length (one entry per particle) and that
/// every value is finite.
///
/// ```
/// use sph_core::{RegisteredFields, Vector};
///
/// let mut fields = RegisteredFields::<f64, 2>::new(3);
/// fields.register_scalar("temperature", vec![300.0, 310.0, 320.0])?;
/// fields.register_vector("transport_velocity", vec![Vector::<f64, 2>::zeros(); 3])?;
/// assert_eq!(fields.scalar("temperature")?[1], 310.0);
/// assert!(fields.register_scalar("temperature", vec![0.0; 3]).is_err());
/// # Ok::<(), sph_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "RegisteredFieldsData<R>",
    into = "RegisteredFieldsData<R>",
    bound = "R: Real + Serialize + for<'a> Deserialize<'a>"
)]
pub struct RegisteredFields<R: Real, const D: usize> {
    particles: usize,
    fields: Vec<RegisteredField<R>>,
}

/// The unchecked form of [`RegisteredFields`], as it is serialised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "R: Real + Serialize + for<'a> Deserialize<'a>")]
pub struct RegisteredFieldsData<R> {
    /// The number of particles.
    pub particles: usize,
    /// The fields.
    pub fields: Vec<RegisteredField<R>>,
}

impl<R: Real, const D: usize> TryFrom<RegisteredFieldsData<R>> for RegisteredFields<R, D> {
    type Error = Error;

    fn try_from(data: RegisteredFieldsData<R>) -> Result<Self, Error> {
        let mut fields = RegisteredFields::new(data.particles);
        for f in data.fields {
            fields.register(f.name, f.kind, f.values)?;
        }
        Ok(fields)
    }
}

impl<R: Real, const D: usize> From<RegisteredFields<R, D>> for RegisteredFieldsData<R> {
    fn from(f: RegisteredFields<R, D>) -> Self {
        RegisteredFieldsData {
            particles: f.particles,
            fields: f.fields,
        }
    }
}

impl<R: Real, const D: usize> RegisteredFields<R, D> {
    /// No fields, for `particles` particles.
    pub fn new(particles: usize) -> Self {
        RegisteredFields {
            particles,
            fields: Vec::new(),
        }
    }

    /// The number of particles every field has an entry for.
    pub fn particles(&self) -> usize {
        self.particles
    }

    /// The number of fields.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Whether no field is registered.
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// The fields in registration order.
    pub fn iter(&self) -> std::slice::Iter<'_, RegisteredField<R>> {
        self.fields.iter()
    }

    /// The field named `name`, if any.
    pub fn get(&self, name: &str) -> Option<&RegisteredField<R>> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The field named `name`, mutable (values only: names, kinds and lengths are fixed).
    pub fn get_mut(&mut self, name: &str) -> Option<&mut RegisteredField<R>> {
        self.fields.iter_mut().find(|f| f.name == name)
    }

    /// Registers `values` (flat, [`FieldKind::components`] per particle) under `name`.
    pub fn register(
        &mut self,
        name: impl Into<String>,
        kind: FieldKind,
        values: Vec<R>,
    ) -> Result<(), Error> {
        let name = name.into();
        if name.is_empty() {
            return Err(Error::FieldName {
                name,
                reason: "the name is empty",
            });
        }
        if self.get(&name).is_some() {
            return Err(Error::FieldName {
                name,
                reason: "a field of that name is already registered",
            });
        }
        let components = kind.components(D);
        if values.len() != self.particles * components {
            return Err(Error::FieldLength {
                name,
                expected: self.particles * components,
                found: values.len(),
                components,
            });
        }
        check_finite(&name, components, &values)?;
        self.fields.push(RegisteredField { name, kind, values });
        Ok(())
    }

    /// Registers a scalar field.
    pub fn register_scalar(
        &mut self,
        name: impl Into<String>,
        values: Vec<R>,
    ) -> Result<(), Error> {
        self.register(name, FieldKind::Scalar, values)
    }

    /// Registers a vector field.
    pub fn register_vector(
        &mut self,
        name: impl Into<String>,
        values: Vec<Vector<R, D>>,
    ) -> Result<(), Error> {
        let flat = values.iter().flat_map(|v| v.iter().copied()).collect();
        self.register(name, FieldKind::Vector, flat)
    }

    /// Registers a tensor field (stored row-major).
    pub fn register_tensor(
        &mut self,
        name: impl Into<String>,
        values: Vec<Matrix<R, D>>,
    ) -> Result<(), Error> {
        let flat = values
            .iter()
            .flat_map(|m| (0..D * D).map(move |k| m[(k / D, k % D)]))
            .collect();
        self.register(name, FieldKind::Tensor, flat)
    }

    fn index(&self, name: &str, kind: FieldKind) -> Result<usize, Error> {
        self.fields
            .iter()
            .position(|f| f.name == name && f.kind == kind)
            .ok_or_else(|| Error::UnknownField {
                name: name.to_owned(),
                kind,
                registered: self.names().join(", "),
            })
    }

    /// The names in registration order.
    pub fn names(&self) -> Vec<&str> {
        self.fields.iter().map(|f| f.name.as_str()).collect()
    }

    /// The flat values of the field `name` of kind `kind`.
    pub fn values(&self, name: &str, kind: FieldKind) -> Result<&[R], Error> {
        Ok(&self.fields[self.index(name, kind)?].values)
    }

    /// The flat values of the field `name` of kind `kind`, mutable.
    pub fn values_mut(&mut self, name: &str, kind: FieldKind) -> Result<&mut [R], Error> {
        let k = self.index(name, kind)?;
        Ok(&mut self.fields[k].values)
    }

    /// The scalar field `name`, one value per particle.
    pub fn scalar(&self, name: &str) -> Result<&[R], Error> {
        self.values(name, FieldKind::Scalar)
    }

    /// The scalar field `name`, mutable.
    pub fn scalar_mut(&mut self, name: &str) -> Result<&mut [R], Error> {
        self.values_mut(name, FieldKind::Scalar)
    }

    /// Particle `i`'s value of the vector field `name`.
    pub fn vector_at(&self, name: &str, i: usize) -> Result<Vector<R, D>, Error> {
        let v = self.values(name, FieldKind::Vector)?;
        Ok(Vector::<R, D>::from_column_slice(&v[i * D..(i + 1) * D]))
    }

    /// Particle `i`'s value of the tensor field `name`.
    pub fn tensor_at(&self, name: &str, i: usize) -> Result<Matrix<R, D>, Error> {
        let v = self.values(name, FieldKind::Tensor)?;
        Ok(Matrix::<R, D>::from_row_slice(
            &v[i * D * D..(i + 1) * D * D],
        ))
    }

    /// The fields named `names`, in that order, with every value zero (the rates of the
    /// fields an equation advances, say).
    pub fn zeros_of(&self, names: &[String]) -> Result<Self, Error> {
        let mut out = RegisteredFields::new(self.particles);
        for name in names {
            let f = self.get(name).ok_or_else(|| Error::UnknownField {
                name: name.clone(),
                kind: FieldKind::Scalar,
                registered: self.names().join(", "),
            })?;
            out.register(name.clone(), f.kind, vec![R::zero(); f.values.len()])?;
        }
        Ok(out)
    }

    /// Whether `other` has the same fields (names, kinds, in order) for as many particles.
    pub fn same_layout(&self, other: &Self) -> bool {
        self.particles == other.particles
            && self.fields.len() == other.fields.len()
            && self
                .fields
                .iter()
                .zip(&other.fields)
                .all(|(a, b)| a.name == b.name && a.kind == b.kind)
    }

    /// Checks that every value is finite (a blow-up check, a restart).
    pub fn validate(&self) -> Result<(), Error> {
        for f in &self.fields {
            check_finite(&f.name, f.kind.components(D), &f.values)?;
        }
        Ok(())
    }

    /// The fields, mutable (values only: names, kinds and lengths are fixed).
    pub fn iter_mut(&mut self) -> std::slice::IterMut<'_, RegisteredField<R>> {
        self.fields.iter_mut()
    }
}

fn check_finite<R: Real>(name: &str, components: usize, values: &[R]) -> Result<(), Error> {
    match values.iter().position(|v| !v.finite()) {
        None => Ok(()),
        Some(k) => Err(Error::FieldValue {
            name: name.to_owned(),
            index: k / components.max(1),
            value: values[k].to_f64(),
            expected: "finite",
        }),
    }
}

/// Reorders a flat array of `stride` values per entry in place, as [`Permutation::apply`]
/// reorders one value per entry.
pub fn permute_strided<T: Copy>(
    values: &mut [T],
    stride: usize,
    permutation: &Permutation,
) -> Result<(), Error> {
    if values.len() != permutation.len() * stride {
        return Err(Error::PermutationLength {
            permutation: permutation.len(),
            len: values.len() / stride.max(1),
        });
    }
    let old = values.to_vec();
    for (i, &o) in permutation.order().iter().enumerate() {
        let o = o as usize;
        values[i * stride..(i + 1) * stride].copy_from_slice(&old[o * stride..(o + 1) * stride]);
    }
    Ok(())
}

impl<R: Real, const D: usize> Permute for RegisteredFields<R, D> {
    fn permute(&mut self, permutation: &Permutation) -> Result<(), Error> {
        // Check once up front so a failure leaves every field untouched.
        if permutation.len() != self.particles {
            return Err(Error::PermutationLength {
                permutation: permutation.len(),
                len: self.particles,
            });
        }
        for f in &mut self.fields {
            permute_strided(&mut f.values, f.kind.components(D), permutation)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_moves_each_particles_components_together() {
        let mut fields = RegisteredFields::<f64, 2>::new(3);
        fields.register_scalar("t", vec![0.0, 1.0, 2.0]).unwrap();
        let v = (0..3)
            .map(|i| Vector::<f64, 2>::new(i as f64, 10.0 + i as f64))
            .collect();
        fields.register_vector("u", v).unwrap();
        let m = (0..3)
            .map(|i| Matrix::<f64, 2>::new(i as f64, 1.0, 2.0, 3.0 + i as f64))
            .collect();
        fields.register_tensor("s", m).unwrap();
        let p = Permutation::new(vec![2, 0, 1]).unwrap();
        fields.permute(&p).unwrap();
        assert_eq!(fields.scalar("t").unwrap(), &[2.0, 0.0, 1.0]);
        assert_eq!(
            fields.vector_at("u", 0).unwrap(),
            Vector::<f64, 2>::new(2.0, 12.0)
        );
        assert_eq!(
            fields.tensor_at("s", 1).unwrap(),
            Matrix::<f64, 2>::new(0.0, 1.0, 2.0, 3.0)
        );
        fields.permute(&p.inverse()).unwrap();
        assert_eq!(fields.scalar("t").unwrap(), &[0.0, 1.0, 2.0]);
    }

    #[test]
    fn bad_registrations_are_refused_and_named() {
        let mut fields = RegisteredFields::<f64, 3>::new(2);
        let short = fields.register_vector("u", vec![Vector::<f64, 3>::zeros()]);
        assert!(
            matches!(
                short,
                Err(Error::FieldLength {
                    expected: 6,
                    found: 3,
                    ..
                })
            ),
            "{short:?}"
        );
        let nan = fields.register_scalar("t", vec![1.0, f64::NAN]);
        assert!(
            matches!(nan, Err(Error::FieldValue { index: 1, .. })),
            "{nan:?}"
        );
        assert!(fields.register_scalar("", vec![0.0; 2]).is_err());
        fields.register_scalar("t", vec![1.0, 2.0]).unwrap();
        assert!(fields.register_scalar("t", vec![1.0, 2.0]).is_err());
        let wrong_kind = fields.values("t", FieldKind::Vector);
        assert!(
            matches!(&wrong_kind, Err(Error::UnknownField { registered, .. }) if registered == "t"),
            "{wrong_kind:?}"
        );
        assert!(fields.permute(&Permutation::identity(3)).is_err());
        assert_eq!(fields.scalar("t").unwrap(), &[1.0, 2.0]);
    }

    #[test]
    fn serialisation_checks_what_it_reads() {
        let mut fields = RegisteredFields::<f64, 2>::new(2);
        fields.register_scalar("t", vec![1.0, 2.0]).unwrap();
        let data: RegisteredFieldsData<f64> = fields.clone().into();
        assert_eq!(
            RegisteredFields::<f64, 2>::try_from(data.clone()),
            Ok(fields)
        );
        let mut bad = data;
        bad.particles = 3;
        assert!(RegisteredFields::<f64, 2>::try_from(bad).is_err());
    }
}
