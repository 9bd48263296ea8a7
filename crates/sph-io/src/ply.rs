//! PLY point output (Turk 1994, "The PLY polygon file format"), `binary_little_endian 1.0`:
//! one `vertex` element with `x y z` and every field of the cloud as a `double` property
//! (vectors as `<name>_x`, `_y`, `_z`; integer fields as `uint`), the input surface
//! reconstruction tools such as splashsurf read.

use std::io::Write;
use std::path::Path;

use crate::error::Error;
use crate::points::{PointCloud, write_atomic};

/// Writes `cloud` as a binary PLY file at `path` (atomically).
pub fn write_ply(path: &Path, cloud: &PointCloud) -> Result<(), Error> {
    cloud.check()?;
    write_atomic(path, |out| {
        writeln!(out, "ply")?;
        writeln!(out, "format binary_little_endian 1.0")?;
        writeln!(out, "comment written by sph-io")?;
        writeln!(out, "element vertex {}", cloud.len())?;
        for axis in ["x", "y", "z"] {
            writeln!(out, "property double {axis}")?;
        }
        for (name, _) in &cloud.scalars {
            writeln!(out, "property double {name}")?;
        }
        for (name, _) in &cloud.vectors {
            for axis in ["x", "y", "z"] {
                writeln!(out, "property double {name}_{axis}")?;
            }
        }
        for (name, _) in &cloud.tensors {
            for r in ["x", "y", "z"] {
                for c in ["x", "y", "z"] {
                    writeln!(out, "property double {name}_{r}{c}")?;
                }
            }
        }
        for (name, _) in &cloud.integers {
            writeln!(out, "property uint {name}")?;
        }
        writeln!(out, "end_header")?;
        for i in 0..cloud.len() {
            for c in cloud.points[i] {
                out.write_all(&c.to_le_bytes())?;
            }
            for (_, v) in &cloud.scalars {
                out.write_all(&v[i].to_le_bytes())?;
            }
            for (_, v) in &cloud.vectors {
                for c in v[i] {
                    out.write_all(&c.to_le_bytes())?;
                }
            }
            for (_, v) in &cloud.tensors {
                for c in v[i] {
                    out.write_all(&c.to_le_bytes())?;
                }
            }
            for (_, v) in &cloud.integers {
                out.write_all(&v[i].to_le_bytes())?;
            }
        }
        Ok(())
    })
}
