//! Point clouds with named fields, and the atomic file writes every writer goes through.

use std::io::Write;
use std::path::{Path, PathBuf};

use sph_core::{FieldKind, Particles, Real, RegisteredFields, Vector};

use crate::error::Error;

/// Points (padded to 3 components) with named per-point fields, the common input of the
/// VTU and PLY writers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// Positions; 2D points have `z = 0`.
    pub points: Vec<[f64; 3]>,
    /// Scalar fields, one value per point.
    pub scalars: Vec<(String, Vec<f64>)>,
    /// Vector fields (padded to 3 components).
    pub vectors: Vec<(String, Vec<[f64; 3]>)>,
    /// Integer fields (ids).
    pub integers: Vec<(String, Vec<u32>)>,
    /// Tensor fields (padded to 3 x 3, row-major).
    pub tensors: Vec<(String, Vec<[f64; 9]>)>,
}

/// Pads a `D`-vector to three `f64` components.
pub fn pad<R: Real, const D: usize>(v: &Vector<R, D>) -> [f64; 3] {
    std::array::from_fn(|k| if k < D { v[k].to_f64() } else { 0.0 })
}

impl PointCloud {
    /// The fluid particles: `velocity`, `density`, `pressure`, `mass`, and `id` (each
    /// particle's index in the initial set, `original` from
    /// `Simulation::original_indices`).
    pub fn from_particles<R: Real, const D: usize>(
        particles: &Particles<R, D>,
        original: &[u32],
    ) -> Self {
        let scalar = |s: &[R]| s.iter().map(|v| v.to_f64()).collect::<Vec<f64>>();
        PointCloud {
            points: particles.x().iter().map(pad).collect(),
            scalars: vec![
                ("density".into(), scalar(particles.rho())),
                ("pressure".into(), scalar(particles.p())),
                ("mass".into(), scalar(particles.m())),
            ],
            vectors: vec![("velocity".into(), particles.v().iter().map(pad).collect())],
            integers: vec![("id".into(), original.to_vec())],
            tensors: Vec::new(),
        }
    }

    /// Adds the registered fields under their names: scalars, vectors (padded to 3
    /// components) and tensors (padded to 3 x 3). A name already in the cloud makes the
    /// writers refuse it.
    pub fn add_fields<R: Real, const D: usize>(&mut self, fields: &RegisteredFields<R, D>) {
        for f in fields.iter() {
            let v = f.values();
            let name = f.name().to_owned();
            match f.kind() {
                FieldKind::Scalar => self
                    .scalars
                    .push((name, v.iter().map(|x| x.to_f64()).collect())),
                FieldKind::Vector => self.vectors.push((
                    name,
                    v.chunks_exact(D)
                        .map(|c| std::array::from_fn(|k| if k < D { c[k].to_f64() } else { 0.0 }))
                        .collect(),
                )),
                FieldKind::Tensor => self.tensors.push((
                    name,
                    v.chunks_exact(D * D)
                        .map(|c| {
                            std::array::from_fn(|k| {
                                let (r, col) = (k / 3, k % 3);
                                if r < D && col < D {
                                    c[r * D + col].to_f64()
                                } else {
                                    0.0
                                }
                            })
                        })
                        .collect(),
                )),
            }
        }
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks every field has one value per point.
    pub(crate) fn check(&self) -> Result<(), Error> {
        let n = self.points.len();
        let lengths = self
            .scalars
            .iter()
            .map(|(name, v)| (name, v.len()))
            .chain(self.vectors.iter().map(|(name, v)| (name, v.len())))
            .chain(self.integers.iter().map(|(name, v)| (name, v.len())))
            .chain(self.tensors.iter().map(|(name, v)| (name, v.len())));
        let mut seen = std::collections::HashSet::new();
        for (name, len) in lengths {
            if len != n {
                return Err(Error::FieldLength {
                    field: name.clone(),
                    expected: n,
                    found: len,
                });
            }
            if !seen.insert(name) {
                return Err(Error::DuplicateField {
                    field: name.clone(),
                });
            }
        }
        Ok(())
    }
}

/// Writes a file through `write` to a temporary name beside `path`, syncs it and renames
/// it over `path`: readers see the old file or the new one, never a part.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), Error> {
    let tmp = temporary_name(path);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut out = std::io::BufWriter::new(file);
        write(&mut out)?;
        out.flush()?;
        out.get_ref().sync_all()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::file(path, e)
    })
}

fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}
