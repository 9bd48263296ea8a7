//! Fluid particles from a CSV file: a block of `shape = "file"`.
//!
//! ```text
//! # comment lines and blank lines are skipped
//! x,y,vx,vy,p
//! 0.01,0.01,0.0,-0.5,12.5
//! ...
//! ```
//!
//! The header names the columns, in any order: the coordinates `x`, `y` (and `z` in 3D)
//! are required; the velocity `vx`, `vy` (, `vz`) all or none; the pressure `p` or the
//! density `rho`, not both. A quantity the file does not give comes from the block's keys.

use std::path::{Path, PathBuf};

use crate::error::Error;

/// What the header may name, for error messages.
pub const PARTICLE_COLUMNS: &str = "x, y (and z in 3D), optionally vx, vy (and vz) together, \
    and p or rho";

/// The particles of a CSV file, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleTable {
    /// The file.
    pub path: PathBuf,
    /// The 1-based line of each particle's row.
    pub lines: Vec<usize>,
    /// Positions, `dimension` coordinates each.
    pub x: Vec<Vec<f64>>,
    /// Velocities, if the file has them.
    pub v: Option<Vec<Vec<f64>>>,
    /// Pressures, if the file has them.
    pub p: Option<Vec<f64>>,
    /// Densities, if the file has them (all positive).
    pub rho: Option<Vec<f64>>,
}

/// A column the header may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Column {
    Position(usize),
    Velocity(usize),
    Pressure,
    Density,
}

/// Reads `path` for a case of `dimension` axes; every problem is an error naming the file,
/// the line and what is accepted.
pub fn read_particle_csv(path: &Path, dimension: usize) -> Result<ParticleTable, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
    let refuse = |line: usize, reason: String| Error::ParticleFile {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = rows.next() else {
        return Err(refuse(
            0,
            format!("no header line; the columns are {PARTICLE_COLUMNS}"),
        ));
    };
    let axes = ["x", "y", "z"];
    let mut columns = Vec::new();
    for name in header.split(',').map(str::trim) {
        let column = match name {
            "p" => Column::Pressure,
            "rho" => Column::Density,
            _ => match (
                axes[..dimension].iter().position(|a| *a == name),
                name.strip_prefix('v')
                    .and_then(|a| axes[..dimension].iter().position(|b| *b == a)),
            ) {
                (Some(a), _) => Column::Position(a),
                (None, Some(a)) => Column::Velocity(a),
                _ => {
                    return Err(refuse(
                        header_line,
                        format!(
                            "unknown column `{name}` in {dimension}D; the columns are {PARTICLE_COLUMNS}"
                        ),
                    ));
                }
            },
        };
        if columns.contains(&column) {
            return Err(refuse(header_line, format!("column `{name}` twice")));
        }
        columns.push(column);
    }
    let has = |c: Column| columns.contains(&c);
    let positions = (0..dimension).all(|a| has(Column::Position(a)));
    let velocities = (0..dimension).filter(|&a| has(Column::Velocity(a))).count();
    if !positions || (velocities != 0 && velocities != dimension) {
        return Err(refuse(
            header_line,
            format!("the header `{header}` lacks a column; the columns are {PARTICLE_COLUMNS}"),
        ));
    }
    if has(Column::Pressure) && has(Column::Density) {
        return Err(refuse(
            header_line,
            "both p and rho: give one, the other follows from the equation of state".into(),
        ));
    }
    let mut table = ParticleTable {
        path: path.to_path_buf(),
        lines: Vec::new(),
        x: Vec::new(),
        v: (velocities > 0).then(Vec::new),
        p: has(Column::Pressure).then(Vec::new),
        rho: has(Column::Density).then(Vec::new),
    };
    for (line, row) in rows {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(refuse(
                line,
                format!("{} fields, the header has {}", fields.len(), columns.len()),
            ));
        }
        let (mut x, mut v) = (vec![0.0; dimension], vec![0.0; dimension]);
        for (field, (&column, name)) in fields.iter().zip(columns.iter().zip(header.split(','))) {
            let name = name.trim();
            let value: f64 = field
                .parse()
                .map_err(|_| refuse(line, format!("`{field}` in column {name} is not a number")))?;
            if !value.is_finite() {
                return Err(refuse(
                    line,
                    format!("{value} in column {name}: expected a finite number"),
                ));
            }
            match column {
                Column::Position(a) => x[a] = value,
                Column::Velocity(a) => v[a] = value,
                Column::Pressure => table.p.get_or_insert_default().push(value),
                Column::Density if value <= 0.0 => {
                    return Err(refuse(
                        line,
                        format!("density {value}: expected a positive density"),
                    ));
                }
                Column::Density => table.rho.get_or_insert_default().push(value),
            }
        }
        table.lines.push(line);
        table.x.push(x);
        if let Some(vs) = &mut table.v {
            vs.push(v);
        }
    }
    if table.x.is_empty() {
        return Err(refuse(0, "a header but no particles".into()));
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, dimension: usize) -> Result<ParticleTable, String> {
        let dir = std::env::temp_dir().join(format!("sph-particle-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("p{}.csv", text.len()));
        std::fs::write(&path, text).unwrap();
        let out = read_particle_csv(&path, dimension).map_err(|e| e.to_string());
        let _ = std::fs::remove_file(&path);
        out
    }

    #[test]
    fn reads_columns_in_any_order_with_comments() {
        let t = read(
            "# made by hand\n\nvy,x,y,vx,rho\n1,0.5,0.25,2,1000\n-1,1.5,0.75,-2,1001\n",
            2,
        )
        .unwrap();
        assert_eq!(t.x, vec![vec![0.5, 0.25], vec![1.5, 0.75]]);
        assert_eq!(t.v, Some(vec![vec![2.0, 1.0], vec![-2.0, -1.0]]));
        assert_eq!(t.rho, Some(vec![1000.0, 1001.0]));
        assert_eq!((t.p, t.lines), (None, vec![4, 5]));
    }

    #[test]
    fn refuses_bad_files_with_the_line_and_what_is_accepted() {
        for (text, dimension, says) in [
            (
                "x,y,colour\n0,0,1\n",
                2,
                vec![":1:", "unknown column `colour`", "optionally vx"],
            ),
            ("x,y,z\n0,0,0\n", 2, vec![":1:", "unknown column `z` in 2D"]),
            ("x,y,vx\n0,0,1\n", 2, vec![":1:", "lacks a column"]),
            ("x\n0\n", 2, vec![":1:", "lacks a column"]),
            ("x,y,p,rho\n0,0,1,1\n", 2, vec![":1:", "both p and rho"]),
            (
                "x,y\n0,0\n1\n",
                2,
                vec![":3:", "1 fields, the header has 2"],
            ),
            (
                "x,y\n0,zero\n",
                2,
                vec![":2:", "`zero` in column y is not a number"],
            ),
            ("x,y\n0,inf\n", 2, vec![":2:", "column y", "finite"]),
            ("x,y,rho\n0,0,-1\n", 2, vec![":2:", "positive density"]),
            ("# nothing\n", 2, vec![":0:", "no header"]),
            ("x,y\n", 2, vec![":0:", "no particles"]),
            ("x,x,y\n0,0,0\n", 2, vec![":1:", "twice"]),
        ] {
            let error = read(text, dimension).unwrap_err();
            for part in says {
                assert!(
                    error.contains(part),
                    "{text:?}: `{part}` missing from {error}"
                );
            }
        }
    }
}
