//! Wall geometry: where boundary particles go.

use sph_core::{Error, Real, Vector};

/// An axis-aligned tank `[lower, upper]` with the fluid inside and walls on every face.
///
/// Fluid particles of spacing `dx` are expected at `lower + (i + 1/2) dx`, so each wall lies
/// `dx / 2` from the first fluid layer, as in Adami, Hu & Adams (2012).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallBox<R: Real, const D: usize> {
    lower: Vector<R, D>,
    upper: Vector<R, D>,
}

impl<R: Real, const D: usize> WallBox<R, D> {
    /// The tank between `lower` and `upper` (finite, `lower < upper` on every axis).
    pub fn new(lower: Vector<R, D>, upper: Vector<R, D>) -> Result<Self, Error> {
        for k in 0..D {
            if !(lower[k].finite() && upper[k].finite() && lower[k] < upper[k]) {
                return Err(Error::InvalidDomain {
                    axis: k,
                    lower: lower[k].to_f64(),
                    upper: upper[k].to_f64(),
                });
            }
        }
        Ok(WallBox { lower, upper })
    }

    /// The lower corner.
    pub fn lower(&self) -> Vector<R, D> {
        self.lower
    }

    /// The upper corner.
    pub fn upper(&self) -> Vector<R, D> {
        self.upper
    }

    /// Boundary-particle positions on the lattice `lower + (i + 1/2) dx` outside the tank,
    /// up to `thickness` beyond every face (corners filled as squares), so a fluid particle
    /// at the wall finds a full kernel support: pass the kernel's support radius.
    pub fn layers(&self, dx: R, thickness: R) -> Result<Vec<Vector<R, D>>, Error> {
        for (name, v) in [("particle spacing", dx), ("wall thickness", thickness)] {
            if !(v.finite() && v > R::zero()) {
                return Err(Error::InvalidParameter {
                    name,
                    value: v.to_f64(),
                });
            }
        }
        let layers = (thickness / dx).ceil().to_f64() as i64;
        let cells: [i64; D] =
            std::array::from_fn(|k| ((self.upper[k] - self.lower[k]) / dx).round().to_f64() as i64);
        let half = R::of(0.5);
        let mut out = Vec::new();
        let mut index = [-layers; D];
        'outer: loop {
            let inside = (0..D).all(|k| index[k] >= 0 && index[k] < cells[k]);
            if !inside {
                out.push(Vector::<R, D>::from_fn(|k, _| {
                    self.lower[k] + (R::of(index[k] as f64) + half) * dx
                }));
            }
            for k in 0..D {
                index[k] += 1;
                if index[k] < cells[k] + layers {
                    continue 'outer;
                }
                index[k] = -layers;
            }
            break;
        }
        Ok(out)
    }
}
