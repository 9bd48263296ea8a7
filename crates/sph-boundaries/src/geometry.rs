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
    /// Bit `k` set: axis `k` has no walls (a periodic or open axis).
    open: u32,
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
        Ok(WallBox {
            lower,
            upper,
            open: 0,
        })
    }

    /// The same box without walls on the faces of `axis` (a periodic channel's stream
    /// direction): layers and planes are made for the other axes only, and along `axis`
    /// the layers span `[lower, upper)`.
    pub fn open(mut self, axis: usize) -> Result<Self, Error> {
        if axis >= D {
            return Err(Error::InvalidParameter {
                name: "open wall-box axis",
                value: axis as f64,
            });
        }
        self.open |= 1 << axis;
        Ok(self)
    }

    fn is_open(&self, axis: usize) -> bool {
        self.open & (1 << axis) != 0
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
        let first: [i64; D] = std::array::from_fn(|k| if self.is_open(k) { 0 } else { -layers });
        let last: [i64; D] =
            std::array::from_fn(|k| cells[k] + if self.is_open(k) { 0 } else { layers });
        let mut index = first;
        'outer: loop {
            let inside = (0..D).all(|k| index[k] >= 0 && index[k] < cells[k]);
            if !inside {
                out.push(Vector::<R, D>::from_fn(|k, _| {
                    self.lower[k] + (R::of(index[k] as f64) + half) * dx
                }));
            }
            for k in 0..D {
                index[k] += 1;
                if index[k] < last[k] {
                    continue 'outer;
                }
                index[k] = first[k];
            }
            break;
        }
        Ok(out)
    }
}

/// A planar wall: a point on it and the unit normal pointing out of the fluid (into the
/// wall). The fluid side is `(x - point) . normal < 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane<R: Real, const D: usize> {
    point: Vector<R, D>,
    normal: Vector<R, D>,
    /// For a wall segment, its end points: the plane then only covers the points whose
    /// foot lies between them.
    segment: Option<[Vector<R, D>; 2]>,
}

impl<R: Real, const D: usize> Plane<R, D> {
    /// The plane through `point` with outward normal `normal` (any non-zero length; it is
    /// normalised).
    pub fn new(point: Vector<R, D>, normal: Vector<R, D>) -> Result<Self, Error> {
        let length = normal.norm();
        if !(length.finite() && length > R::zero()) || point.iter().any(|c| !c.finite()) {
            return Err(Error::InvalidParameter {
                name: "wall plane normal length",
                value: length.to_f64(),
            });
        }
        Ok(Plane {
            point,
            normal: normal / length,
            segment: None,
        })
    }

    /// Whether the foot of the perpendicular from `x` lies on the wall (always, for an
    /// unbounded plane; between the end points, for a segment).
    #[inline]
    pub fn covers(&self, x: &Vector<R, D>) -> bool {
        match &self.segment {
            None => true,
            Some([a, b]) => {
                let t = b - a;
                let along = (x - a).dot(&t);
                along >= R::zero() && along <= t.norm_squared()
            }
        }
    }

    /// A point on the plane.
    pub fn point(&self) -> Vector<R, D> {
        self.point
    }

    /// The unit normal out of the fluid.
    pub fn normal(&self) -> Vector<R, D> {
        self.normal
    }

    /// The distance of `x` from the plane, positive on the fluid side.
    #[inline]
    pub fn depth(&self, x: &Vector<R, D>) -> R {
        -(x - self.point).dot(&self.normal)
    }

    /// The mirror image of `x` across the plane.
    #[inline]
    pub fn reflect_point(&self, x: &Vector<R, D>) -> Vector<R, D> {
        x + self.normal * (self.depth(x) + self.depth(x))
    }

    /// The mirror image of a vector (a velocity): its normal component reversed.
    #[inline]
    pub fn reflect_vector(&self, v: &Vector<R, D>) -> Vector<R, D> {
        v - self.normal * (v.dot(&self.normal) * R::of(2.0))
    }
}

impl<R: Real, const D: usize> WallBox<R, D> {
    /// The faces of the box (`2 D`, less those of open axes) as planes with normals out of the fluid, in the order
    /// lower face of axis 0, upper face of axis 0, lower face of axis 1, ...
    pub fn planes(&self) -> Vec<Plane<R, D>> {
        let mut out = Vec::with_capacity(2 * D);
        for k in (0..D).filter(|&k| !self.is_open(k)) {
            let e = Vector::<R, D>::from_fn(|i, _| if i == k { R::one() } else { R::zero() });
            out.push(Plane {
                point: self.lower,
                normal: -e,
                segment: None,
            });
            out.push(Plane {
                point: self.upper,
                normal: e,
                segment: None,
            });
        }
        out
    }
}

/// A wall surface cut into flat simplex elements (segments in 2D, triangles in 3D), with
/// quadrature points on each: the unit normal out of the fluid and the weight (length or
/// area) each point stands for. The boundary integral sums over the points and evaluates
/// the kernel's volume fraction with the elements' exact subtended angles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceQuadrature<R: Real, const D: usize> {
    /// Point positions.
    pub x: Vec<Vector<R, D>>,
    /// Unit normals out of the fluid, per point.
    pub normal: Vec<Vector<R, D>>,
    /// Weights: the length (2D) or area (3D) each point represents.
    pub weight: Vec<R>,
    /// The element each point lies on; the points of an element are contiguous.
    pub element_of: Vec<u32>,
    /// The elements' vertices (segment end points, triangle corners).
    pub elements: Vec<[Vector<R, D>; D]>,
}

impl<R: Real, const D: usize> SurfaceQuadrature<R, D> {
    /// The number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The total measure (length or area) of the surfaces.
    pub fn measure(&self) -> R {
        self.weight.iter().fold(R::zero(), |a, &w| a + w)
    }

    /// Appends another set of elements and points.
    pub fn extend(&mut self, other: SurfaceQuadrature<R, D>) {
        let offset = self.elements.len() as u32;
        self.x.extend(other.x);
        self.normal.extend(other.normal);
        self.weight.extend(other.weight);
        self.element_of
            .extend(other.element_of.iter().map(|e| e + offset));
        self.elements.extend(other.elements);
    }

    /// Adds one element with its points (`(x, weight)`), all with normal `normal`.
    fn push_element(
        &mut self,
        vertices: [Vector<R, D>; D],
        normal: Vector<R, D>,
        points: impl IntoIterator<Item = (Vector<R, D>, R)>,
    ) {
        let e = self.elements.len() as u32;
        self.elements.push(vertices);
        for (x, w) in points {
            self.x.push(x);
            self.normal.push(normal);
            self.weight.push(w);
            self.element_of.push(e);
        }
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]` for 1 to 4 points.
fn gauss_legendre(order: usize) -> Result<&'static [(f64, f64)], Error> {
    const G1: [(f64, f64); 1] = [(0.0, 2.0)];
    const G2: [(f64, f64); 2] = [
        (-0.577_350_269_189_625_8, 1.0),
        (0.577_350_269_189_625_8, 1.0),
    ];
    const G3: [(f64, f64); 3] = [
        (-0.774_596_669_241_483_4, 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        (0.774_596_669_241_483_4, 5.0 / 9.0),
    ];
    const G4: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ];
    match order {
        1 => Ok(&G1),
        2 => Ok(&G2),
        3 => Ok(&G3),
        4 => Ok(&G4),
        _ => Err(Error::ParameterOutOfRange {
            name: "Gauss-Legendre order",
            value: order as f64,
            expected: "1, 2, 3 or 4",
        }),
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), Error> {
    if !(value.is_finite() && value > 0.0) {
        return Err(Error::InvalidParameter { name, value });
    }
    Ok(())
}

impl<R: Real, const D: usize> WallBox<R, D> {
    /// Quadrature on the walled faces: each face cut into cells no longer than `element`
    /// along each of its axes; in 2D a cell is a segment carrying an `order`-point
    /// Gauss-Legendre rule, in 3D a square split into two triangles carrying the 3-point
    /// rule of Strang & Fix (exact for quadratics; `order` must then be 3). Normals point
    /// out of the fluid.
    pub fn surface_quadrature(
        &self,
        element: R,
        order: usize,
    ) -> Result<SurfaceQuadrature<R, D>, Error> {
        check_positive("wall element length", element.to_f64())?;
        let rule = gauss_legendre(order)?;
        if D == 3 && order != 3 {
            return Err(Error::ParameterOutOfRange {
                name: "quadrature order on 3D walls",
                value: order as f64,
                expected: "3 (the 3-point triangle rule of Strang & Fix)",
            });
        }
        let mut out = SurfaceQuadrature::default();
        for plane in self.planes() {
            let k = (0..D)
                .find(|&k| plane.normal()[k] != R::zero())
                .unwrap_or(0);
            let tangential: Vec<usize> = (0..D).filter(|&j| j != k).collect();
            let cells: Vec<usize> = tangential
                .iter()
                .map(|&j| {
                    ((self.upper[j] - self.lower[j]) / element)
                        .ceil()
                        .to_f64()
                        .max(1.0) as usize
                })
                .collect();
            let sizes: Vec<R> = tangential
                .iter()
                .zip(&cells)
                .map(|(&j, &n)| (self.upper[j] - self.lower[j]) / R::of(n as f64))
                .collect();
            let total: usize = cells.iter().product();
            for flat in 0..total {
                // The cell's lower corner on the face.
                let mut rest = flat;
                let mut corner = plane.point();
                for (a, &j) in tangential.iter().enumerate() {
                    let cell = rest % cells[a];
                    rest /= cells[a];
                    corner[j] = self.lower[j] + sizes[a] * R::of(cell as f64);
                }
                let along = |a: usize, t: R| -> Vector<R, D> {
                    let mut v = Vector::<R, D>::zeros();
                    v[tangential[a]] = sizes[a] * t;
                    v
                };
                if D == 2 {
                    let vertices = std::array::from_fn(|v| corner + along(0, R::of(v as f64)));
                    let half = sizes[0] * R::of(0.5);
                    out.push_element(
                        vertices,
                        plane.normal(),
                        rule.iter().map(|&(xi, wi)| {
                            (corner + along(0, R::of(0.5 * (1.0 + xi))), half * R::of(wi))
                        }),
                    );
                } else {
                    let (e0, e1) = (along(0, R::one()), along(1, R::one()));
                    let area = sizes[0] * sizes[1] * R::of(0.5);
                    for triangle in [
                        [corner, corner + e0, corner + e1],
                        [corner + e0 + e1, corner + e1, corner + e0],
                    ] {
                        let vertices = std::array::from_fn(|v| triangle[v]);
                        let points =
                            [(4.0, 1.0, 1.0), (1.0, 4.0, 1.0), (1.0, 1.0, 4.0)].map(|(a, b, c)| {
                                let x = (triangle[0] * R::of(a)
                                    + triangle[1] * R::of(b)
                                    + triangle[2] * R::of(c))
                                    / R::of(6.0);
                                (x, area / R::of(3.0))
                            });
                        out.push_element(vertices, plane.normal(), points);
                    }
                }
            }
        }
        Ok(out)
    }
}

/// A 2D wall polyline with the fluid on its left (walking from one vertex to the next),
/// so its normals `(t_y, -t_x)` point out of the fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline<R: Real> {
    vertices: Vec<Vector<R, 2>>,
}

impl<R: Real> Polyline<R> {
    /// The open polyline through `vertices` (at least two, consecutive ones distinct).
    pub fn new(vertices: Vec<Vector<R, 2>>) -> Result<Self, Error> {
        if vertices.len() < 2 {
            return Err(Error::InvalidParameter {
                name: "polyline vertex count (at least 2)",
                value: vertices.len() as f64,
            });
        }
        for (index, pair) in vertices.windows(2).enumerate() {
            let length = (pair[1] - pair[0]).norm();
            if !(length.finite() && length > R::zero()) {
                return Err(Error::InvalidParameter {
                    name: "polyline segment length",
                    value: if length.finite() {
                        index as f64
                    } else {
                        length.to_f64()
                    },
                });
            }
        }
        Ok(Polyline { vertices })
    }

    /// The vertices.
    pub fn vertices(&self) -> &[Vector<R, 2>] {
        &self.vertices
    }

    /// The segments' supporting lines as unbounded planes (a point and the normal out of
    /// the fluid), one per segment: what mirrored ghosts need where every corner's fluid
    /// angle is below 180 degrees (a tank), since an image across an extended wall then
    /// still lands behind the walls.
    pub fn planes(&self) -> Vec<Plane<R, 2>> {
        self.vertices
            .windows(2)
            .map(|s| {
                let t = (s[1] - s[0]).normalize();
                Plane {
                    point: s[0],
                    normal: Vector::<R, 2>::new(t[1], -t[0]),
                    segment: None,
                }
            })
            .collect()
    }

    /// The segments as bounded planes: each covers only the points whose foot lies on the
    /// segment. For walls with a corner whose fluid angle exceeds 180 degrees (a step),
    /// where an image across an extended wall would land in the fluid.
    pub fn segment_planes(&self) -> Vec<Plane<R, 2>> {
        self.planes()
            .into_iter()
            .zip(self.vertices.windows(2))
            .map(|(plane, s)| Plane {
                segment: Some([s[0], s[1]]),
                ..plane
            })
            .collect()
    }

    /// Quadrature points: each segment cut into elements no longer than `element`, an
    /// `order`-point Gauss-Legendre rule on each.
    pub fn surface_quadrature(
        &self,
        element: R,
        order: usize,
    ) -> Result<SurfaceQuadrature<R, 2>, Error> {
        check_positive("wall element length", element.to_f64())?;
        let rule = gauss_legendre(order)?;
        let mut out = SurfaceQuadrature::default();
        for (s, plane) in self.vertices.windows(2).zip(self.planes()) {
            let length = (s[1] - s[0]).norm();
            let cells = (length / element).ceil().to_f64().max(1.0) as usize;
            let size = length / R::of(cells as f64);
            let t = (s[1] - s[0]) / length;
            for cell in 0..cells {
                let start = s[0] + t * (size * R::of(cell as f64));
                out.push_element(
                    [start, start + t * size],
                    plane.normal(),
                    rule.iter().map(|&(xi, wi)| {
                        (
                            start + t * (size * R::of(0.5 * (1.0 + xi))),
                            size * R::of(0.5 * wi),
                        )
                    }),
                );
            }
        }
        Ok(out)
    }

    /// Wall-particle positions for fixed ghosts: the points of the lattice
    /// `origin + (i + 1/2) dx` (the fluid's lattice) that lie behind the walls, within
    /// `thickness` of the polyline (pass the kernel's support radius), corners included.
    /// "Behind" is judged at the nearest point of the polyline, by the segment normal there
    /// or, at a vertex, by the sum of the two segments' normals.
    pub fn layers(
        &self,
        origin: Vector<R, 2>,
        dx: R,
        thickness: R,
    ) -> Result<Vec<Vector<R, 2>>, Error> {
        check_positive("particle spacing", dx.to_f64())?;
        check_positive("wall thickness", thickness.to_f64())?;
        let planes = self.planes();
        let (mut lo, mut hi) = (self.vertices[0], self.vertices[0]);
        for v in &self.vertices {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let first = |k: usize| (((lo[k] - thickness - origin[k]) / dx).floor()).to_f64() as i64;
        let last = |k: usize| (((hi[k] + thickness - origin[k]) / dx).ceil()).to_f64() as i64;
        let mut out = Vec::new();
        for j in first(1)..=last(1) {
            for i in first(0)..=last(0) {
                let x = origin
                    + Vector::<R, 2>::new(
                        (R::of(i as f64) + R::of(0.5)) * dx,
                        (R::of(j as f64) + R::of(0.5)) * dx,
                    );
                if let Some((distance, outward)) = self.nearest(&x, &planes)
                    && distance < thickness
                    && outward
                {
                    out.push(x);
                }
            }
        }
        Ok(out)
    }

    /// The distance from `x` to the polyline and whether `x` lies on the wall side there.
    fn nearest(&self, x: &Vector<R, 2>, planes: &[Plane<R, 2>]) -> Option<(R, bool)> {
        let mut best: Option<(R, bool)> = None;
        let segments = self.vertices.len() - 1;
        for (k, (s, plane)) in self.vertices.windows(2).zip(planes).enumerate() {
            let t = s[1] - s[0];
            let length_sq = t.norm_squared();
            let along = ((x - s[0]).dot(&t) / length_sq)
                .max(R::zero())
                .min(R::one());
            let foot = s[0] + t * along;
            let distance = (x - foot).norm();
            // At a shared vertex, judge by both segments' normals.
            let normal = if along <= R::zero() && k > 0 {
                plane.normal() + planes[k - 1].normal()
            } else if along >= R::one() && k + 1 < segments {
                plane.normal() + planes[k + 1].normal()
            } else {
                plane.normal()
            };
            let outward = (x - foot).dot(&normal) > R::zero();
            if best.is_none_or(|(d, _)| distance < d) {
                best = Some((distance, outward));
            }
        }
        best
    }
}

/// An in-memory triangle mesh of 3D walls. Each triangle's corners are ordered so that the
/// right-hand normal `(b - a) x (c - a)` points out of the fluid (into the wall), i.e. they
/// run clockwise when seen from the fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh<R: Real> {
    vertices: Vec<Vector<R, 3>>,
    triangles: Vec<[u32; 3]>,
}

impl<R: Real> TriangleMesh<R> {
    /// The mesh of `triangles` (indices into `vertices`); every index in range, every
    /// triangle of non-zero area.
    pub fn new(vertices: Vec<Vector<R, 3>>, triangles: Vec<[u32; 3]>) -> Result<Self, Error> {
        for (t, corners) in triangles.iter().enumerate() {
            if let Some(&bad) = corners.iter().find(|&&k| k as usize >= vertices.len()) {
                return Err(Error::InvalidParameter {
                    name: "triangle vertex index",
                    value: bad as f64,
                });
            }
            let [a, b, c] = corners.map(|k| vertices[k as usize]);
            let area = cross(&(b - a), &(c - a)).norm();
            if !(area.finite() && area > R::zero()) {
                return Err(Error::InvalidParameter {
                    name: "area of triangle (index as value)",
                    value: t as f64,
                });
            }
        }
        Ok(TriangleMesh {
            vertices,
            triangles,
        })
    }

    /// The vertices.
    pub fn vertices(&self) -> &[Vector<R, 3>] {
        &self.vertices
    }

    /// The triangles (vertex indices).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    fn corners(&self, t: usize) -> [Vector<R, 3>; 3] {
        self.triangles[t].map(|k| self.vertices[k as usize])
    }

    /// The unit normal of triangle `t`, out of the fluid.
    pub fn normal(&self, t: usize) -> Vector<R, 3> {
        let [a, b, c] = self.corners(t);
        cross(&(b - a), &(c - a)).normalize()
    }

    /// The mesh's distinct planes (unbounded), for mirrored ghosts: coplanar triangles with
    /// the same outward normal (the two halves of a box face) give one plane, so a particle
    /// near that face gets one ghost, not one per triangle. Unbounded planes mirror correctly
    /// only for convex fluid regions.
    pub fn planes(&self) -> Vec<Plane<R, 3>> {
        let tolerance = R::of(1e-9);
        let scale = self
            .vertices
            .iter()
            .map(|v| v.norm())
            .fold(R::one(), R::max);
        let mut planes: Vec<Plane<R, 3>> = Vec::new();
        for t in 0..self.triangles.len() {
            let (point, normal) = (self.corners(t)[0], self.normal(t));
            let known = planes.iter().any(|p| {
                p.normal.dot(&normal) > R::one() - tolerance
                    && p.normal.dot(&(point - p.point)).abs() <= tolerance * scale
            });
            if !known {
                planes.push(Plane {
                    point,
                    normal,
                    segment: None,
                });
            }
        }
        planes
    }

    /// Quadrature: each triangle cut into `m^2` similar triangles, `m` the smallest whole
    /// number making their longest edge at most `element`, each with the 3-point rule of
    /// Strang & Fix (exact for quadratics).
    pub fn surface_quadrature(&self, element: R) -> Result<SurfaceQuadrature<R, 3>, Error> {
        check_positive("wall element length", element.to_f64())?;
        let mut out = SurfaceQuadrature::default();
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let normal = self.normal(t);
            let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
            let m = (longest / element).ceil().to_f64().max(1.0) as usize;
            let inv = R::one() / R::of(m as f64);
            let at = |i: usize, j: usize| {
                a + (b - a) * (R::of(i as f64) * inv) + (c - a) * (R::of(j as f64) * inv)
            };
            let mut push = |p: [Vector<R, 3>; 3]| {
                let area = cross(&(p[1] - p[0]), &(p[2] - p[0])).norm() * R::of(0.5);
                let points =
                    [(4.0, 1.0, 1.0), (1.0, 4.0, 1.0), (1.0, 1.0, 4.0)].map(|(u, v, w)| {
                        let x = (p[0] * R::of(u) + p[1] * R::of(v) + p[2] * R::of(w)) / R::of(6.0);
                        (x, area / R::of(3.0))
                    });
                out.push_element(p, normal, points);
            };
            for i in 0..m {
                for j in 0..m - i {
                    push([at(i, j), at(i + 1, j), at(i, j + 1)]);
                    if i + j + 1 < m {
                        push([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
                    }
                }
            }
        }
        Ok(out)
    }
}

fn cross<R: Real>(u: &Vector<R, 3>, v: &Vector<R, 3>) -> Vector<R, 3> {
    Vector::<R, 3>::new(
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrature_orders_out_of_range_are_errors_that_name_the_allowed_values() {
        let cube = WallBox::new(Vector::<f64, 3>::zeros(), Vector::<f64, 3>::repeat(1.0)).unwrap();
        let message = cube.surface_quadrature(0.1, 2).unwrap_err().to_string();
        assert_eq!(
            message,
            "quadrature order on 3D walls must be 3 (the 3-point triangle rule of Strang & Fix), got 2"
        );
        let square =
            WallBox::new(Vector::<f64, 2>::zeros(), Vector::<f64, 2>::repeat(1.0)).unwrap();
        let message = square.surface_quadrature(0.1, 5).unwrap_err().to_string();
        assert_eq!(message, "Gauss-Legendre order must be 1, 2, 3 or 4, got 5");
        assert!(square.surface_quadrature(0.1, 4).is_ok());
    }
}
