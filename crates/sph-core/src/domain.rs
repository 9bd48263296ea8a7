use serde::{Deserialize, Serialize};

use crate::{Error, Field, Real, Vector, assert_supported_dim};

/// The extent of the domain along one axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis<R> {
    /// No bounds: points may lie anywhere along this axis.
    Unbounded,
    /// Points must satisfy `lower <= x <= upper`.
    Bounded {
        /// Lower bound.
        lower: R,
        /// Upper bound.
        upper: R,
    },
    /// The axis wraps with period `upper - lower`; points must satisfy `lower <= x < upper`
    /// and distances use the minimum image.
    Periodic {
        /// Lower bound.
        lower: R,
        /// Upper bound (identified with `lower`).
        upper: R,
    },
}

/// The simulation domain: one [`Axis`] per dimension.
///
/// Every neighbour finder measures distance through [`Domain::separation`], so the
/// minimum-image convention and its rounding are the same in all of them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    into = "DomainRepr<R>",
    try_from = "DomainRepr<R>",
    bound = "R: Real + Serialize + for<'a> Deserialize<'a>"
)]
pub struct Domain<R: Real, const D: usize> {
    axes: [Axis<R>; D],
}

/// Serde form of a domain: a list of axes, checked against `D` on the way in.
#[derive(Serialize, Deserialize)]
struct DomainRepr<R> {
    axes: Vec<Axis<R>>,
}

impl<R: Real, const D: usize> From<Domain<R, D>> for DomainRepr<R> {
    fn from(domain: Domain<R, D>) -> Self {
        DomainRepr {
            axes: domain.axes.to_vec(),
        }
    }
}

impl<R: Real, const D: usize> TryFrom<DomainRepr<R>> for Domain<R, D> {
    type Error = Error;

    fn try_from(repr: DomainRepr<R>) -> Result<Self, Error> {
        let axes: [Axis<R>; D] =
            repr.axes
                .try_into()
                .map_err(|axes: Vec<Axis<R>>| Error::LengthMismatch {
                    field: Field::Position,
                    expected: D,
                    found: axes.len(),
                })?;
        Domain::new(axes)
    }
}

impl<R: Real, const D: usize> Default for Domain<R, D> {
    fn default() -> Self {
        Self::unbounded()
    }
}

impl<R: Real, const D: usize> Domain<R, D> {
    /// A domain with no bounds along any axis.
    pub fn unbounded() -> Self {
        assert_supported_dim::<D>();
        Domain {
            axes: [Axis::Unbounded; D],
        }
    }

    /// A domain from one axis description per dimension.
    ///
    /// Bounds must be finite with `lower < upper`.
    pub fn new(axes: [Axis<R>; D]) -> Result<Self, Error> {
        assert_supported_dim::<D>();
        for (axis, a) in axes.iter().enumerate() {
            if let Axis::Bounded { lower, upper } | Axis::Periodic { lower, upper } = *a
                && !(lower.finite() && upper.finite() && lower < upper)
            {
                return Err(Error::InvalidDomain {
                    axis,
                    lower: lower.to_f64(),
                    upper: upper.to_f64(),
                });
            }
        }
        Ok(Domain { axes })
    }

    /// A box `[lower, upper]` with walls (bounded, not periodic) on every axis.
    pub fn bounded(lower: Vector<R, D>, upper: Vector<R, D>) -> Result<Self, Error> {
        Self::new(std::array::from_fn(|k| Axis::Bounded {
            lower: lower[k],
            upper: upper[k],
        }))
    }

    /// A box `[lower, upper)` that is periodic on every axis.
    pub fn periodic(lower: Vector<R, D>, upper: Vector<R, D>) -> Result<Self, Error> {
        Self::new(std::array::from_fn(|k| Axis::Periodic {
            lower: lower[k],
            upper: upper[k],
        }))
    }

    /// The axis descriptions.
    pub fn axes(&self) -> &[Axis<R>; D] {
        &self.axes
    }

    /// The period `upper - lower` of a periodic axis, `None` otherwise.
    #[inline]
    pub fn period(&self, axis: usize) -> Option<R> {
        match self.axes[axis] {
            Axis::Periodic { lower, upper } => Some(upper - lower),
            _ => None,
        }
    }

    /// Whether any axis is periodic.
    pub fn has_periodic_axis(&self) -> bool {
        self.axes.iter().any(|a| matches!(a, Axis::Periodic { .. }))
    }

    /// The separation `x_i - x_j`, taking the minimum image along periodic axes.
    ///
    /// For points inside the domain each periodic component lies in `[-L/2, L/2]`.
    #[inline(always)]
    pub fn separation(&self, xi: &Vector<R, D>, xj: &Vector<R, D>) -> Vector<R, D> {
        Vector::<R, D>::from_fn(|k, _| self.separation_component(k, xi[k], xj[k]))
    }

    /// Component `k` of [`Domain::separation`]: `a - b`, shifted by one period towards 0
    /// on a periodic axis when it exceeds half the period. Finders that store coordinates
    /// axis by axis call this to get the same bits as [`Domain::separation`].
    #[inline(always)]
    pub fn separation_component(&self, k: usize, a: R, b: R) -> R {
        let d = a - b;
        if let Axis::Periodic { lower, upper } = self.axes[k] {
            let period = upper - lower;
            let half = period * R::of(0.5);
            if d > half {
                return d - period;
            } else if d < -half {
                return d + period;
            }
        }
        d
    }

    /// Maps a point back into `[lower, upper)` along periodic axes (other axes unchanged).
    pub fn wrap(&self, x: &Vector<R, D>) -> Vector<R, D> {
        let mut y = *x;
        for k in 0..D {
            if let Axis::Periodic { lower, upper } = self.axes[k] {
                let period = upper - lower;
                let turns = ((y[k] - lower) / period).floor();
                y[k] -= period * turns;
                // Rounding can land exactly on the upper bound, which is the lower one.
                if y[k] >= upper || y[k] < lower {
                    y[k] = lower;
                }
            }
        }
        y
    }

    /// Checks that every point is finite and inside the domain.
    pub fn check_points(&self, points: &[Vector<R, D>], field: Field) -> Result<(), Error> {
        for (index, x) in points.iter().enumerate() {
            for k in 0..D {
                let value = x[k];
                if !value.finite() {
                    return Err(Error::NonFinite {
                        field,
                        index,
                        component: k,
                        value: value.to_f64(),
                    });
                }
                let outside = match self.axes[k] {
                    Axis::Unbounded => None,
                    Axis::Bounded { lower, upper } => {
                        (value < lower || value > upper).then_some((lower, upper))
                    }
                    Axis::Periodic { lower, upper } => {
                        (value < lower || value >= upper).then_some((lower, upper))
                    }
                };
                if let Some((lower, upper)) = outside {
                    return Err(Error::OutsideDomain {
                        index,
                        axis: k,
                        value: value.to_f64(),
                        lower: lower.to_f64(),
                        upper: upper.to_f64(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks that a search radius is positive, finite and at most half of every period.
    pub fn check_radius(&self, radius: R) -> Result<(), Error> {
        if !(radius.finite() && radius > R::zero()) {
            return Err(Error::InvalidParameter {
                name: "search radius",
                value: radius.to_f64(),
            });
        }
        for axis in 0..D {
            if let Some(period) = self.period(axis)
                && radius > period * R::of(0.5)
            {
                return Err(Error::RadiusExceedsHalfPeriod {
                    axis,
                    radius: radius.to_f64(),
                    period: period.to_f64(),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_image_wraps_periodic_axes_only() {
        let d = Domain::<f64, 2>::new([
            Axis::Periodic {
                lower: 0.0,
                upper: 1.0,
            },
            Axis::Bounded {
                lower: 0.0,
                upper: 1.0,
            },
        ])
        .unwrap();
        let s = d.separation(
            &Vector::<f64, 2>::new(0.95, 0.9),
            &Vector::<f64, 2>::new(0.05, 0.1),
        );
        assert!((s[0] + 0.1).abs() < 1e-12, "periodic component {}", s[0]);
        assert!((s[1] - 0.8).abs() < 1e-12, "bounded component {}", s[1]);
    }

    #[test]
    fn wrap_lands_in_half_open_interval() {
        let d = Domain::<f64, 1>::periodic(Vector::<f64, 1>::new(-1.0), Vector::<f64, 1>::new(1.0))
            .unwrap();
        for x in [-3.5, -1.0, 1.0, 2.999, 7.25] {
            let y = d.wrap(&Vector::<f64, 1>::new(x))[0];
            assert!((-1.0..1.0).contains(&y), "wrap({x}) = {y}");
        }
    }

    #[test]
    fn bad_domains_and_points_are_errors() {
        assert!(matches!(
            Domain::<f64, 1>::bounded(Vector::<f64, 1>::new(1.0), Vector::<f64, 1>::new(0.0)),
            Err(Error::InvalidDomain { axis: 0, .. })
        ));
        let d = Domain::<f64, 1>::periodic(Vector::<f64, 1>::new(0.0), Vector::<f64, 1>::new(1.0))
            .unwrap();
        assert!(matches!(
            d.check_points(&[Vector::<f64, 1>::new(1.0)], Field::Position),
            Err(Error::OutsideDomain {
                index: 0,
                axis: 0,
                ..
            })
        ));
        assert!(matches!(
            d.check_radius(0.6),
            Err(Error::RadiusExceedsHalfPeriod { axis: 0, .. })
        ));
        assert!(d.check_radius(0.5).is_ok());
    }

    #[test]
    fn serde_round_trip_checks_dimension() {
        let d =
            Domain::<f64, 2>::bounded(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(2.0, 1.0))
                .unwrap();
        let json = serde_json::to_string(&d).unwrap();
        let back: Domain<f64, 2> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, d);
        assert!(serde_json::from_str::<Domain<f64, 3>>(&json).is_err());
    }
}
