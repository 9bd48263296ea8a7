//! Numbers as people read them in messages and summaries.

use std::fmt;

/// An `f64` displayed in its shortest round-trip form, in scientific notation outside
/// `1e-4 <= |v| < 1e6`: `1e300`, not its 301 digits; `0.0025` and `2.5e-7` as written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&a) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Short;

    #[test]
    fn extreme_values_are_written_in_scientific_notation() {
        assert_eq!(Short(1e300).to_string(), "1e300");
        assert_eq!(Short(-2.5e-7).to_string(), "-2.5e-7");
        assert_eq!(Short(1.2).to_string(), "1.2");
        assert_eq!(Short(0.0025).to_string(), "0.0025");
        assert_eq!(Short(123456.5).to_string(), "123456.5");
        assert_eq!(Short(1e6).to_string(), "1e6");
        assert_eq!(Short(0.0).to_string(), "0");
        assert_eq!(Short(f64::NAN).to_string(), "NaN");
        // Round trip: the short form reads back to the same bits.
        for v in [1e300, 3.0e-310, 0.1 + 0.2, 6.02214076e23] {
            assert_eq!(Short(v).to_string().parse::<f64>().unwrap(), v);
        }
    }
}
