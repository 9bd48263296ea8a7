//! Point sets for the neighbour-search suite: seeded, bounded and reproducible.

use sph_core::{Axis, Domain, Real, Vector};

/// A small, fast, seedable generator (Steele, Lea & Flood 2014), so a failing case is
/// reproduced from its printed seed alone.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }
}

/// The kind of point set, each aimed at a way a finder can go wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointSetKind {
    /// Uniform in the box.
    Uniform,
    /// A few tight clusters in a large box (empty cells, crowded cells).
    Clustered,
    /// A lattice whose spacing is exactly the radius: every axis neighbour is at `r`.
    Lattice,
    /// Uniform points, each repeated up to three times at the same position.
    Coincident,
    /// Dyadic pairs offset by (3, 4) / 64 with radius 5 / 64: exactly at `r` off-axis.
    ExactRadius,
}

/// A generated case: domain, points, radius, a second query set and per-query radii.
#[derive(Clone, Debug)]
pub struct PointSet<R: Real, const D: usize> {
    /// The domain (some axes periodic, bounded or unbounded).
    pub domain: Domain<R, D>,
    /// The indexed points.
    pub points: Vec<Vector<R, D>>,
    /// The search radius.
    pub radius: R,
    /// Another set of query points, inside the domain.
    pub queries: Vec<Vector<R, D>>,
    /// One radius in (0, radius] per indexed point, some exactly `radius`.
    pub radii: Vec<R>,
}

/// How each axis of a generated domain behaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum AxisKind {
    Unbounded,
    Bounded,
    Periodic,
}

impl<R: Real, const D: usize> PointSet<R, D> {
    /// Generates a case of `kind` with about `n` points; `axes` picks per axis (two bits
    /// each: 0 unbounded, 1 bounded, 2 or 3 periodic).
    pub fn generate(kind: PointSetKind, n: usize, axes: u8, seed: u64) -> Self {
        let mut rng = SplitMix64(seed);
        let n = n.max(1);
        let kinds: [AxisKind; D] = std::array::from_fn(|k| match (axes >> (2 * k)) & 3 {
            0 => AxisKind::Unbounded,
            1 => AxisKind::Bounded,
            _ => AxisKind::Periodic,
        });
        // Box side and radius; dyadic where distances must come out exact.
        let (side, radius, mut raw): (f64, f64, Vec<[f64; D]>) = match kind {
            PointSetKind::Uniform | PointSetKind::Coincident => {
                let per_point = 1.0 / n as f64;
                let target = 2.0 + rng.unit() * 30.0;
                let r =
                    (target * per_point / sph_core::unit_ball_volume::<D>()).powf(1.0 / D as f64);
                let pts = (0..n)
                    .map(|_| std::array::from_fn(|_| rng.unit()))
                    .collect();
                (1.0, r.min(0.5), pts)
            }
            PointSetKind::Clustered => {
                let clusters = 1 + rng.below(4) as usize;
                let centres: Vec<[f64; D]> = (0..clusters)
                    .map(|_| std::array::from_fn(|_| rng.unit()))
                    .collect();
                let spread = 0.002 + 0.05 * rng.unit();
                let pts = (0..n)
                    .map(|i| {
                        let c = centres[i % clusters];
                        std::array::from_fn(|k| {
                            let t = rng.unit() + rng.unit() + rng.unit() - 1.5;
                            (c[k] + spread * t).clamp(0.0, 0.999)
                        })
                    })
                    .collect();
                (1.0, (spread * (0.3 + rng.unit())).min(0.5), pts)
            }
            PointSetKind::Lattice => {
                let spacing = 0.5f64.powi(2 + rng.below(4) as i32);
                let per_side = ((n as f64).powf(1.0 / D as f64).round() as usize).max(2);
                let total = per_side.pow(D as u32);
                let pts = (0..total)
                    .map(|i| {
                        let mut rest = i;
                        std::array::from_fn(|_| {
                            let c = rest % per_side;
                            rest /= per_side;
                            c as f64 * spacing
                        })
                    })
                    .collect();
                (per_side as f64 * spacing, spacing, pts)
            }
            PointSetKind::ExactRadius => {
                let unit = 1.0 / 64.0;
                let pairs = n.div_ceil(2);
                let mut pts = Vec::with_capacity(2 * pairs);
                for _ in 0..pairs {
                    let base: [f64; D] = std::array::from_fn(|_| (8 + rng.below(48)) as f64 * unit);
                    let a = rng.below(D as u64) as usize;
                    let b = (a + 1) % D;
                    let (sa, sb) = (
                        if rng.below(2) == 0 { 1.0 } else { -1.0 },
                        if rng.below(2) == 0 { 1.0 } else { -1.0 },
                    );
                    let mut partner = base;
                    if D == 1 {
                        partner[0] += sa * 5.0 * unit;
                    } else {
                        partner[a] += sa * 3.0 * unit;
                        partner[b] += sb * 4.0 * unit;
                    }
                    pts.push(base);
                    pts.push(partner);
                }
                (1.0, 5.0 * unit, pts)
            }
        };
        if kind == PointSetKind::Coincident {
            let copies: Vec<[f64; D]> = raw
                .iter()
                .flat_map(|p| std::iter::repeat_n(*p, 1 + rng.below(3) as usize))
                .take(2 * n)
                .collect();
            raw = copies;
        }
        let domain = Domain::new(std::array::from_fn(|k| match kinds[k] {
            AxisKind::Unbounded => Axis::Unbounded,
            AxisKind::Bounded => Axis::Bounded {
                lower: R::zero(),
                upper: R::of(side),
            },
            AxisKind::Periodic => Axis::Periodic {
                lower: R::zero(),
                upper: R::of(side),
            },
        }))
        .expect("generated bounds are valid");
        let place = |p: &[f64; D]| -> Vector<R, D> {
            let mut v = Vector::<R, D>::from_fn(|k, _| R::of(p[k]));
            for k in 0..D {
                if kinds[k] == AxisKind::Bounded {
                    v[k] = v[k].max(R::zero()).min(R::of(side));
                }
            }
            domain.wrap(&v)
        };
        let points: Vec<Vector<R, D>> = raw.iter().map(place).collect();
        let queries: Vec<Vector<R, D>> = (0..(n / 2).max(1))
            .map(|_| {
                let p: [f64; D] = std::array::from_fn(|_| rng.unit() * side);
                place(&p)
            })
            .collect();
        let radius = R::of(radius);
        let radii = (0..points.len())
            .map(|_| {
                if rng.below(4) == 0 {
                    radius
                } else {
                    radius * R::of(0.05 + 0.95 * rng.unit())
                }
            })
            .collect();
        PointSet {
            domain,
            points,
            radius,
            queries,
            radii,
        }
    }
}
