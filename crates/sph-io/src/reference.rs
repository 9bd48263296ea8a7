//! Published reference data as CSV tables: `#` lines naming the source and conventions,
//! one line of column names, then rows of numbers.

use std::path::Path;

use crate::Error;

/// A reference table: the `#` header lines, the column names and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceTable {
    /// Where it came from (a path), for messages.
    pub origin: String,
    /// The `#` lines (source and conventions).
    pub header: Vec<String>,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of numbers, as many as there are columns.
    pub rows: Vec<Vec<f64>>,
}

impl ReferenceTable {
    /// Reads and parses the table at `path`.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses table text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, Error> {
        let bad = |line: usize, reason: String| Error::Table {
            origin: format!("{origin}:{line}"),
            reason,
        };
        let mut header = Vec::new();
        let mut columns: Vec<String> = Vec::new();
        let mut rows = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if let Some(h) = line.strip_prefix('#') {
                header.push(h.trim().to_string());
            } else if columns.is_empty() {
                columns = line.split(',').map(|c| c.trim().to_string()).collect();
            } else {
                let row = line
                    .split(',')
                    .map(|c| c.trim().parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| bad(k + 1, e.to_string()))?;
                if row.len() != columns.len() {
                    return Err(bad(
                        k + 1,
                        format!("{} values for {} columns", row.len(), columns.len()),
                    ));
                }
                rows.push(row);
            }
        }
        if columns.is_empty() {
            return Err(bad(0, "no column names".into()));
        }
        Ok(ReferenceTable {
            origin: origin.to_owned(),
            header,
            columns,
            rows,
        })
    }

    fn error(&self, reason: String) -> Error {
        Error::Table {
            origin: self.origin.clone(),
            reason,
        }
    }

    /// The index of a column.
    pub fn column(&self, name: &str) -> Result<usize, Error> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| self.error(format!("no column {name} in {:?}", self.columns)))
    }

    /// The values of column `name`, row by row.
    pub fn values(&self, name: &str) -> Result<Vec<f64>, Error> {
        let c = self.column(name)?;
        Ok(self.rows.iter().map(|r| r[c]).collect())
    }

    /// Linear interpolation of column `y` against column `x` (ascending) at `at`.
    pub fn interpolate(&self, x: &str, y: &str, at: f64) -> Result<f64, Error> {
        let (cx, cy) = (self.column(x)?, self.column(y)?);
        for w in self.rows.windows(2) {
            let (x0, x1) = (w[0][cx], w[1][cx]);
            if (x0..=x1).contains(&at) {
                let s = if x1 > x0 { (at - x0) / (x1 - x0) } else { 0.0 };
                return Ok(w[0][cy] + s * (w[1][cy] - w[0][cy]));
            }
        }
        Err(self.error(format!("{at} outside the table's {x} range")))
    }

    /// Quadratic (three-point Lagrange) interpolation of column `y` against column `x`
    /// (ascending) at `at`, through the row pair that brackets `at` and the neighbour nearer
    /// to it. Exact for a parabola, where linear interpolation between rows `dx` apart is
    /// low by `|y''| dx^2 / 8` midway (0.03 % of `u_max` for the Poiseuille table at 40
    /// rows, the size of the effects that test resolves).
    pub fn interpolate_quadratic(&self, x: &str, y: &str, at: f64) -> Result<f64, Error> {
        let (cx, cy) = (self.column(x)?, self.column(y)?);
        let n = self.rows.len();
        if n < 3 {
            return Err(self.error(format!("{n} rows: quadratic interpolation needs 3")));
        }
        let k = (0..n - 1)
            .find(|&k| (self.rows[k][cx]..=self.rows[k + 1][cx]).contains(&at))
            .ok_or_else(|| self.error(format!("{at} outside the table's {x} range")))?;
        let mid = |k: usize| 0.5 * (self.rows[k][cx] + self.rows[k + 1][cx]);
        let first = if k == 0 {
            0
        } else if k + 2 == n || at < mid(k) {
            k - 1
        } else {
            k
        };
        let rows = &self.rows[first..first + 3];
        let mut value = 0.0;
        for (a, row_a) in rows.iter().enumerate() {
            let mut weight = 1.0;
            for (b, row_b) in rows.iter().enumerate() {
                if a != b {
                    weight *= (at - row_b[cx]) / (row_a[cx] - row_b[cx]);
                }
            }
            value += weight * row_a[cy];
        }
        Ok(value)
    }

    /// The settled surface height `H' / H` of a column that starts at rest density with depth
    /// `H` and keeps its mass: `rho0 H = int_0^H' rho(d) dd`, `rho(d) / rho0` the table's
    /// column `rho` at depth `d` below the surface (the column `y` holds `y / H = 1 - d / H`),
    /// integrated by the trapezoidal rule on the table's rows and solved by bisection on
    /// `[0.9, 1]`. A compressible column sinks by about `g H / (2 c0^2)` of its depth.
    pub fn settled_surface(&self, y: &str, rho: &str) -> Result<f64, Error> {
        let (cy, cr) = (self.column(y)?, self.column(rho)?);
        // (depth / H, rho / rho0), depth ascending.
        let mut rows: Vec<(f64, f64)> = self.rows.iter().map(|r| (1.0 - r[cy], r[cr])).collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mass = |depth: f64| -> f64 {
            let mut m = 0.0;
            for w in rows.windows(2) {
                let (d0, r0) = w[0];
                let (d1, r1) = w[1];
                if d0 >= depth {
                    break;
                }
                let top = d1.min(depth);
                let r_top = r0 + (r1 - r0) * (top - d0) / (d1 - d0);
                m += 0.5 * (r0 + r_top) * (top - d0);
            }
            m
        };
        let (mut lo, mut hi) = (0.9, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if mass(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(0.5 * (lo + hi))
    }
}

#[cfg(test)]
mod tests {
    use super::ReferenceTable;

    #[test]
    fn a_column_denser_with_depth_settles_below_its_initial_height() {
        // rho / rho0 = 1 + 0.01 d: the mass H' + 0.005 H'^2 = 1 gives H' = 0.995037...
        let mut text = String::from("y,rho\n");
        for k in 0..=20 {
            let y = 0.05 * k as f64;
            text += &format!("{y},{}\n", 1.0 + 0.01 * (1.0 - y));
        }
        let table = ReferenceTable::parse(&text, "linear").unwrap();
        let settled = table.settled_surface("y", "rho").unwrap();
        let exact = (-1.0 + (1.0_f64 + 0.02).sqrt()) / 0.01;
        assert!((settled - exact).abs() < 1e-12, "{settled} against {exact}");
        assert!(table.settled_surface("y", "p").is_err());
    }

    fn parabola() -> ReferenceTable {
        let mut text = String::from("# u = y (1 - y)\ny,u\n");
        for k in 0..=10 {
            let y = 0.1 * k as f64;
            text += &format!("{y},{}\n", y * (1.0 - y));
        }
        ReferenceTable::parse(&text, "parabola").unwrap()
    }

    #[test]
    fn quadratic_interpolation_is_exact_for_a_parabola() {
        let table = parabola();
        assert_eq!(table.header, vec!["u = y (1 - y)".to_string()]);
        for at in [0.0, 0.03, 0.05, 0.149, 0.151, 0.55, 0.95, 0.999, 1.0] {
            let exact = at * (1.0 - at);
            let q = table.interpolate_quadratic("y", "u", at).unwrap();
            assert!((q - exact).abs() < 1e-14, "at {at}: {q} against {exact}");
        }
        // Midway between rows 0.1 apart the chord is low by |u''| dy^2 / 8 = 2.5e-3.
        let linear = table.interpolate("y", "u", 0.55).unwrap();
        assert!((0.55 * 0.45 - linear - 2.5e-3).abs() < 1e-12, "{linear}");
        let e = table.interpolate_quadratic("y", "u", 1.01).unwrap_err();
        assert!(e.to_string().contains("outside"), "{e}");
    }

    #[test]
    fn malformed_tables_are_errors_that_name_the_line() {
        for (text, says) in [
            ("a,b\n1,2\n3\n", "t:3: 1 values for 2 columns"),
            ("a,b\n1,x\n", "t:2: invalid float"),
            ("# only a header\n", "no column names"),
        ] {
            let e = ReferenceTable::parse(text, "t").unwrap_err();
            assert!(e.to_string().contains(says), "{text:?}: {e}");
        }
    }
}
