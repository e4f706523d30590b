//! Boundary particles of 2D solid structures on the global lattice (fixed structures, floating
//! bodies, a sloping beach).
//!
//! A solid is a [`Shape`] in the x–z plane. Its boundary particles sit on the same lattice as the
//! fluid and the tank (cell centres `x_k = origin + (k + ½) Δx`, see [`crate::particles::lattice`]): every
//! lattice cell whose centre lies inside the shape is a candidate, and its distance `d` to the
//! nearest edge that faces the fluid (an *exposed* edge) decides its role:
//!
//! * `d < Δx`: wall particle, with the outward unit normal of the nearest exposed edge(s);
//! * `Δx ≤ d < (L + 1) Δx` (`L` dummy layers): dummy particle, paired with its nearest wall
//!   particle;
//! * otherwise: deep interior, no particle.
//!
//! For a rectangle whose faces lie on lattice lines this gives exactly one wall row and `L` dummy
//! rows on each exposed side, as for the tank walls.

use std::collections::HashMap;

use super::surface::SurfaceMoments;
use crate::math::{Real, Vector};

/// A solid shape in the x–z plane \[m\].
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// An axis-aligned rectangle `[min, max]` \[m\]. Its edges, in counter-clockwise order, are the
    /// bottom `(min.x, min.z) → (max.x, min.z)`, the right side, the top and the left side.
    Rectangle {
        /// Lower-left corner \[m\].
        min: Vector<2>,
        /// Upper-right corner \[m\].
        max: Vector<2>,
    },
    /// A simple polygon \[m\]; vertices in either orientation, the closing edge from the last
    /// vertex back to the first is implied (do not repeat the first vertex).
    Polygon {
        /// Vertices in order around the polygon \[m\].
        vertices: Vec<Vector<2>>,
    },
}

/// One edge of a shape with its outward unit normal.
#[derive(Clone, Copy, Debug)]
struct Edge {
    a: Vector<2>,
    b: Vector<2>,
    normal: Vector<2>,
}

/// 2D cross product `u × v` (z component).
fn cross(u: &Vector<2>, v: &Vector<2>) -> Real {
    u.x * v.y - u.y * v.x
}

/// Distance from `p` to the segment `a–b` [m] (`|p − a|` for a degenerate segment).
fn segment_distance(p: &Vector<2>, a: &Vector<2>, b: &Vector<2>) -> Real {
    let t = b - a;
    let len2 = t.norm_squared();
    if len2 == 0.0 {
        return (p - a).norm();
    }
    let s = ((p - a).dot(&t) / len2).clamp(0.0, 1.0);
    (p - (a + s * t)).norm()
}

/// Sign of the orientation of `(p, q, r)`: `1` counter-clockwise, `-1` clockwise, `0` collinear.
fn orientation(p: &Vector<2>, q: &Vector<2>, r: &Vector<2>) -> i32 {
    let c = cross(&(q - p), &(r - p));
    if c > 0.0 {
        1
    } else if c < 0.0 {
        -1
    } else {
        0
    }
}

/// Whether `r`, known to be collinear with `p–q`, lies within the segment's bounding box.
fn on_segment(p: &Vector<2>, q: &Vector<2>, r: &Vector<2>) -> bool {
    r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
}

/// Whether the closed segments `p1–p2` and `q1–q2` share at least one point.
fn segments_intersect(p1: &Vector<2>, p2: &Vector<2>, q1: &Vector<2>, q2: &Vector<2>) -> bool {
    let o1 = orientation(p1, p2, q1);
    let o2 = orientation(p1, p2, q2);
    let o3 = orientation(q1, q2, p1);
    let o4 = orientation(q1, q2, p2);
    // A proper crossing, or an endpoint of one segment lying on the other.
    (o1 * o2 < 0 && o3 * o4 < 0)
        || (o1 == 0 && on_segment(p1, p2, q1))
        || (o2 == 0 && on_segment(p1, p2, q2))
        || (o3 == 0 && on_segment(q1, q2, p1))
        || (o4 == 0 && on_segment(q1, q2, p2))
}

impl Shape {
    /// The vertices in the order that defines the edges (a rectangle's corners counter-clockwise
    /// from `min`) [m].
    pub fn vertices(&self) -> Vec<Vector<2>> {
        match self {
            Shape::Rectangle { min, max } => vec![
                *min,
                Vector::<2>::new(max.x, min.y),
                *max,
                Vector::<2>::new(min.x, max.y),
            ],
            Shape::Polygon { vertices } => vertices.clone(),
        }
    }

    /// Signed area (positive for counter-clockwise vertices) [m²].
    fn signed_area(&self) -> Real {
        let v = self.vertices();
        let n = v.len();
        if n < 3 {
            return 0.0;
        }
        let o = v[0];
        0.5 * (0..n)
            .map(|i| cross(&(v[i] - o), &(v[(i + 1) % n] - o)))
            .sum::<Real>()
    }

    /// Edges `v_i → v_{i+1}` in vertex order, each with its outward unit normal (orientation from
    /// the signed area, so either vertex order works). Zero-length edges get a zero normal.
    fn edges(&self) -> Vec<Edge> {
        let v = self.vertices();
        let n = v.len();
        let sign = if self.signed_area() < 0.0 { -1.0 } else { 1.0 };
        (0..n)
            .map(|i| {
                let a = v[i];
                let b = v[(i + 1) % n];
                let t = b - a;
                let len = t.norm();
                let normal = if len > 0.0 {
                    sign * Vector::<2>::new(t.y, -t.x) / len
                } else {
                    Vector::<2>::zeros()
                };
                Edge { a, b, normal }
            })
            .collect()
    }

    /// Lower and upper corners of the bounding box [m].
    fn bounding_box(&self) -> (Vector<2>, Vector<2>) {
        let v = self.vertices();
        let mut lo = Vector::<2>::repeat(Real::INFINITY);
        let mut hi = Vector::<2>::repeat(Real::NEG_INFINITY);
        for p in &v {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Whether `p` \[m\] lies inside the shape or on its boundary (a point within `10⁻¹²` times the
    /// bounding-box diagonal of a polygon edge counts as on the boundary).
    pub fn contains(&self, p: &Vector<2>) -> bool {
        match self {
            Shape::Rectangle { min, max } => {
                p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y
            }
            Shape::Polygon { vertices } => {
                let n = vertices.len();
                if n < 3 {
                    return false;
                }
                let (lo, hi) = self.bounding_box();
                let tol = 1e-12 * (hi - lo).norm();
                let mut inside = false;
                for i in 0..n {
                    let a = &vertices[i];
                    let b = &vertices[(i + 1) % n];
                    if segment_distance(p, a, b) <= tol {
                        return true;
                    }
                    if (a.y > p.y) != (b.y > p.y) {
                        let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                        if p.x < x {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// Area \[m²\].
    pub fn area(&self) -> Real {
        self.signed_area().abs()
    }

    /// Centroid (centre of area) \[m\]; for a shape that passes [`Shape::validate`] (an empty
    /// polygon panics, a degenerate one gives non-finite values).
    pub fn centroid(&self) -> Vector<2> {
        match self {
            Shape::Rectangle { min, max } => 0.5 * (min + max),
            Shape::Polygon { vertices } => {
                let n = vertices.len();
                let o = vertices[0];
                let a = self.signed_area();
                let mut s = Vector::<2>::zeros();
                for i in 0..n {
                    let p = vertices[i] - o;
                    let q = vertices[(i + 1) % n] - o;
                    s += (p + q) * cross(&p, &q);
                }
                o + s / (6.0 * a)
            }
        }
    }

    /// Polar second moment of area about `c` \[m\]: `∫ |r − c|² dA` \[m⁴\]. The moment of inertia of
    /// a uniform body of density `ρ_body` [kg m⁻³] (per unit width) about `c` is `ρ_body` times
    /// this.
    pub fn second_moment_about(&self, c: &Vector<2>) -> Real {
        match self {
            Shape::Rectangle { min, max } => {
                let (x0, x1) = (min.x - c.x, max.x - c.x);
                let (z0, z1) = (min.y - c.y, max.y - c.y);
                ((x1.powi(3) - x0.powi(3)) * (z1 - z0) + (z1.powi(3) - z0.powi(3)) * (x1 - x0))
                    / 3.0
            }
            Shape::Polygon { vertices } => {
                let n = vertices.len();
                let mut s = 0.0;
                for i in 0..n {
                    let p = vertices[i] - c;
                    let q = vertices[(i + 1) % n] - c;
                    s += cross(&p, &q)
                        * (p.x * p.x + p.x * q.x + q.x * q.x + p.y * p.y + p.y * q.y + q.y * q.y);
                }
                let sign = if self.signed_area() < 0.0 { -1.0 } else { 1.0 };
                sign * s / 12.0
            }
        }
    }

    /// Checks the shape: finite coordinates; a rectangle needs `min < max` on both axes; a
    /// polygon needs at least 3 vertices, no zero-length edge, a non-zero area and no
    /// self-intersection (no two non-adjacent edges touch, no adjacent edges fold back).
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Shape::Rectangle { min, max } => {
                if !(min.iter().chain(max.iter()).all(|x| x.is_finite())) {
                    return Err("rectangle: non-finite corner".into());
                }
                if !(min.x < max.x && min.y < max.y) {
                    return Err(format!(
                        "rectangle: min ({}, {}) must be below max ({}, {}) on both axes",
                        min.x, min.y, max.x, max.y
                    ));
                }
                Ok(())
            }
            Shape::Polygon { vertices } => {
                let n = vertices.len();
                if n < 3 {
                    return Err(format!("polygon: needs at least 3 vertices, got {n}"));
                }
                if !vertices.iter().all(|v| v.iter().all(|x| x.is_finite())) {
                    return Err("polygon: non-finite vertex".into());
                }
                let (lo, hi) = self.bounding_box();
                let scale = (hi - lo).norm();
                let edges = self.edges();
                if let Some(i) = edges.iter().position(|e| e.a == e.b) {
                    return Err(format!("polygon: edge {i} has zero length"));
                }
                if self.area() <= 1e-12 * scale * scale {
                    return Err("polygon: zero area".into());
                }
                for i in 0..n {
                    // Adjacent edges i and i + 1 share a vertex; they must not fold back.
                    let j = (i + 1) % n;
                    let (ti, tj) = (edges[i].b - edges[i].a, edges[j].b - edges[j].a);
                    if cross(&ti, &tj) == 0.0 && ti.dot(&tj) < 0.0 {
                        return Err(format!(
                            "polygon: edges {i} and {j} fold back on each other"
                        ));
                    }
                    for j in i + 2..n {
                        if i == 0 && j == n - 1 {
                            continue;
                        }
                        let (ei, ej) = (&edges[i], &edges[j]);
                        if segments_intersect(&ei.a, &ei.b, &ej.a, &ej.b) {
                            return Err(format!("polygon: edges {i} and {j} intersect"));
                        }
                    }
                }
                Ok(())
            }
        }
    }
}

/// Unsigned distance from `p` \[m\] to the nearest edge of `shape` (all edges, exposed or not) \[m\].
pub fn distance_to_boundary(shape: &Shape, p: &Vector<2>) -> Real {
    shape
        .edges()
        .iter()
        .map(|e| segment_distance(p, &e.a, &e.b))
        .fold(Real::INFINITY, Real::min)
}

/// The particle lattice: cell `k` has its centre at `origin + (k + ½) spacing`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    /// Lattice origin (the tank's inner lower corner, `tank.min`) \[m\].
    pub origin: Vector<2>,
    /// Particle spacing `Δx` \[m\].
    pub spacing: Real,
    /// Lowest cell index that may hold a particle, per axis (inclusive).
    pub lo: [i64; 2],
    /// Cell index bound per axis (exclusive).
    pub hi: [i64; 2],
}

impl Lattice {
    /// Centre of cell `cell` \[m\].
    pub fn centre(&self, cell: [i64; 2]) -> Vector<2> {
        Vector::<2>::new(
            self.origin.x + (cell[0] as Real + 0.5) * self.spacing,
            self.origin.y + (cell[1] as Real + 0.5) * self.spacing,
        )
    }
}

/// A wall particle of a solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSite {
    /// Lattice cell index.
    pub cell: [i64; 2],
    /// Position (the cell centre) \[m\].
    pub position: Vector<2>,
    /// Unit normal pointing out of the solid into the fluid [-].
    pub normal: Vector<2>,
    /// Surface element per unit width \[m\], `area · normal ≈ Δx Σ n_e` over the edges that set the
    /// normal (`Δx` on a lattice-aligned face, `√2 Δx` at its convex corners; see
    /// [`solid_particles`] for the exact length weighting).
    pub area: Real,
    /// The pieces of edge behind `area · normal`, as moments about the position (for loads).
    pub surface: SurfaceMoments<2>,
}

/// A dummy particle of a solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DummySite {
    /// Lattice cell index.
    pub cell: [i64; 2],
    /// Position (the cell centre) \[m\].
    pub position: Vector<2>,
    /// Index into [`SolidParticles::walls`] of the nearest wall particle (Euclidean; lowest index
    /// on ties).
    pub partner: usize,
}

/// The boundary particles of one solid, each list in row-major cell order (x fastest, then z).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolidParticles {
    /// Wall particles.
    pub walls: Vec<WallSite>,
    /// Dummy particles behind the walls.
    pub dummies: Vec<DummySite>,
}

/// Generates the wall and dummy particles of `shape` on `lattice`, with `dummy_layers` layers of
/// dummies behind the wall layer.
///
/// Candidate cells are those in `[lo, hi)` whose centre [`Shape::contains`]. With `d` \[m\] the
/// distance from a candidate's centre to the nearest exposed edge, it becomes a wall particle if
/// `d < Δx`, a dummy if `Δx ≤ d < (dummy_layers + 1) Δx`, and nothing otherwise.
///
/// `exposed(a, b)` tells whether the edge `a → b` \[m\] faces the fluid; an edge lying on a tank
/// wall (a beach's bottom on the floor) should return `false` and gets no wall particles. Edges
/// are passed in vertex order ([`Shape::Rectangle`] documents a rectangle's order).
///
/// Each wall particle *counts* the exposed edges within `d_min + Δx/4` of it. An edge `e` of
/// length `L_e` counted by `N_e` wall particles gives each of them the surface element
/// `w_e = L_e / N_e` \[m\] (`= Δx` on a lattice-aligned face), and a wall particle has
/// `area · normal = Σ_e w_e n_e` over the edges it counts (`n_e` the outward unit normal): a face
/// particle gets `n_e` and `Δx`, a lattice-aligned convex corner the diagonal and `√2 Δx`. Hence
/// `Σ area · normal = Σ_e L_e n_e` exactly, which vanishes for a closed body, and `Σ area` is the
/// exposed perimeter less the corner deficits, for any edge direction (also for a slope that
/// passes through cell centres, where a plain `Δx` per particle would overcount). An exposed
/// edge too short to be counted by any particle is given to the wall particle nearest to it.
/// Where the sum vanishes (the middle of a plate one cell thick) the area is 0 and the normal is
/// the nearest edge's. Each counted edge also enters the particle's `surface` moments as a piece
/// of length `w_e` centred at the particle's foot on the edge (the nearest point of the segment),
/// so that on a lattice-aligned face the pieces are the face's cells and a convex corner's two
/// pieces sit on its two faces, half a spacing from the corner.
///
/// A dummy's partner is its nearest wall particle (found by searching rings of cells of
/// increasing radius); if the solid has no wall particle at all, no dummies are made.
pub fn solid_particles(
    shape: &Shape,
    lattice: &Lattice,
    dummy_layers: usize,
    exposed: impl Fn(&Vector<2>, &Vector<2>) -> bool,
) -> SolidParticles {
    let dx = lattice.spacing;
    let edges: Vec<Edge> = shape
        .edges()
        .into_iter()
        .filter(|e| e.a != e.b && exposed(&e.a, &e.b))
        .collect();
    let mut out = SolidParticles::default();
    if edges.is_empty() {
        return out;
    }
    // Cell range covering the bounding box, clipped to the lattice box.
    let (bb_lo, bb_hi) = shape.bounding_box();
    let range = |c: usize| {
        let lo = ((bb_lo[c] - lattice.origin[c]) / dx - 0.5).floor() as i64;
        let hi = ((bb_hi[c] - lattice.origin[c]) / dx - 0.5).ceil() as i64 + 1;
        (lo.max(lattice.lo[c]), hi.min(lattice.hi[c]))
    };
    let (x_range, z_range) = (range(0), range(1));
    let max_d = (dummy_layers as Real + 1.0) * dx;
    let mut dummy_cells = Vec::new();
    let mut wall_index: HashMap<[i64; 2], usize> = HashMap::new();
    // Per wall particle: the edges it counts, and its nearest edge (lowest index on ties).
    let mut counted: Vec<(Vec<usize>, usize)> = Vec::new();
    let mut dist = vec![0.0; edges.len()];
    for kz in z_range.0..z_range.1 {
        for kx in x_range.0..x_range.1 {
            let cell = [kx, kz];
            let p = lattice.centre(cell);
            if !shape.contains(&p) {
                continue;
            }
            for (d, e) in dist.iter_mut().zip(&edges) {
                *d = segment_distance(&p, &e.a, &e.b);
            }
            let d_min = dist.iter().copied().fold(Real::INFINITY, Real::min);
            if d_min < dx {
                let near: Vec<usize> = (0..edges.len())
                    .filter(|&i| dist[i] <= d_min + 0.25 * dx)
                    .collect();
                let nearest = (0..edges.len()).find(|&i| dist[i] == d_min).unwrap_or(0);
                wall_index.insert(cell, out.walls.len());
                counted.push((near, nearest));
                out.walls.push(WallSite {
                    cell,
                    position: p,
                    normal: Vector::<2>::zeros(),
                    area: 0.0,
                    surface: SurfaceMoments::default(),
                });
            } else if d_min < max_d {
                dummy_cells.push((cell, p));
            }
        }
    }
    if out.walls.is_empty() {
        return out;
    }
    // Surface element per counting particle of each edge; an uncounted edge goes to the wall
    // particle nearest to it.
    let mut count = vec![0usize; edges.len()];
    for (near, _) in &counted {
        for &e in near {
            count[e] += 1;
        }
    }
    for (e, edge) in edges.iter().enumerate() {
        if count[e] == 0 {
            let d = |w: &WallSite| segment_distance(&w.position, &edge.a, &edge.b);
            let min = out.walls.iter().map(d).fold(Real::INFINITY, Real::min);
            let w = out.walls.iter().position(|w| d(w) == min).unwrap_or(0);
            counted[w].0.push(e);
            count[e] = 1;
        }
    }
    for (wall, (near, nearest)) in out.walls.iter_mut().zip(&counted) {
        let sum: Vector<2> = near
            .iter()
            .map(|&e| (edges[e].b - edges[e].a).norm() / count[e] as Real * edges[e].normal)
            .sum();
        for &e in near {
            let (a, b) = (edges[e].a, edges[e].b);
            let t = ((wall.position - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            wall.surface.add(
                (b - a).norm() / count[e] as Real,
                &edges[e].normal,
                &(a + (b - a) * t - wall.position),
            );
        }
        let len = sum.norm();
        wall.area = len;
        wall.normal = if len > 1e-12 * dx {
            sum / len
        } else {
            edges[*nearest].normal
        };
    }
    let max_radius = (x_range.1 - x_range.0).max(z_range.1 - z_range.0).max(1);
    for (cell, position) in dummy_cells {
        if let Some(partner) = nearest_wall(&wall_index, cell, max_radius) {
            out.dummies.push(DummySite {
                cell,
                position,
                partner,
            });
        }
    }
    out
}

/// Index of the wall cell nearest to `cell` (Euclidean, exact in integer cell units; lowest index
/// on ties), searching square rings of Chebyshev radius `1..=max_radius`.
fn nearest_wall(
    walls: &HashMap<[i64; 2], usize>,
    cell: [i64; 2],
    max_radius: i64,
) -> Option<usize> {
    let mut best: Option<(i64, usize)> = None;
    let visit = |dx: i64, dz: i64, best: &mut Option<(i64, usize)>| {
        if let Some(&w) = walls.get(&[cell[0] + dx, cell[1] + dz]) {
            let candidate = (dx * dx + dz * dz, w);
            if best.is_none_or(|b| candidate < b) {
                *best = Some(candidate);
            }
        }
    };
    for r in 1..=max_radius {
        // Every cell of ring r is at least r cells away: stop once none can beat (or tie) the best.
        if best.is_some_and(|(d2, _)| r * r > d2) {
            break;
        }
        for dx in -r..=r {
            visit(dx, -r, &mut best);
            visit(dx, r, &mut best);
        }
        for dz in -r + 1..r {
            visit(-r, dz, &mut best);
            visit(r, dz, &mut best);
        }
    }
    best.map(|(_, w)| w)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DX: Real = 0.1;

    fn v(x: Real, z: Real) -> Vector<2> {
        Vector::<2>::new(x, z)
    }

    fn lattice(dx: Real, n: [i64; 2]) -> Lattice {
        Lattice {
            origin: v(0.0, 0.0),
            spacing: dx,
            lo: [0, 0],
            hi: n,
        }
    }

    fn all_exposed(_: &Vector<2>, _: &Vector<2>) -> bool {
        true
    }

    fn sum_area_normal(s: &SolidParticles) -> Vector<2> {
        s.walls.iter().map(|w| w.area * w.normal).sum()
    }

    fn sum_area(s: &SolidParticles) -> Real {
        s.walls.iter().map(|w| w.area).sum()
    }

    /// Every dummy's partner is a wall particle within `(L + 1) √2 Δx`, and no wall particle is
    /// nearer (brute force; lowest index on ties).
    fn check_partners(s: &SolidParticles, layers: usize, dx: Real) {
        for d in &s.dummies {
            let w = &s.walls[d.partner];
            let dist = (d.position - w.position).norm();
            assert!(dist <= (layers as Real + 1.0) * 2f64.sqrt() * dx + 1e-12);
            let d2 = |w: &WallSite| (d.position - w.position).norm_squared();
            let min = s.walls.iter().map(d2).fold(Real::INFINITY, Real::min);
            let lowest = s.walls.iter().position(|w| d2(w) <= min + 1e-12).unwrap();
            assert_eq!(
                d.partner, lowest,
                "partner is not the nearest wall (lowest index)"
            );
        }
    }

    #[test]
    fn lattice_aligned_rectangle_has_one_wall_ring_and_dummy_rings() {
        let shape = Shape::Rectangle {
            min: v(0.3, 0.3),
            max: v(0.9, 0.7),
        };
        shape.validate().unwrap();
        let s = solid_particles(&shape, &lattice(DX, [20, 20]), 1, all_exposed);
        // 6 × 4 cells inside: a ring of 16 wall cells, the 4 × 2 interior are dummies.
        assert_eq!(s.walls.len(), 16);
        assert_eq!(s.dummies.len(), 8);
        let diag = 0.5f64.sqrt();
        for w in &s.walls {
            let [x, z] = [w.position.x, w.position.y];
            let left = (x - 0.35).abs() < 1e-9;
            let right = (x - 0.85).abs() < 1e-9;
            let bottom = (z - 0.35).abs() < 1e-9;
            let top = (z - 0.65).abs() < 1e-9;
            let expected = v(
                if left {
                    -1.0
                } else if right {
                    1.0
                } else {
                    0.0
                },
                if bottom {
                    -1.0
                } else if top {
                    1.0
                } else {
                    0.0
                },
            );
            assert!(
                left || right || bottom || top,
                "wall off the ring at {x}, {z}"
            );
            if (left || right) && (bottom || top) {
                assert!((w.normal - expected * diag).norm() < 1e-12, "corner normal");
                assert!((w.area - 2f64.sqrt() * DX).abs() < 1e-12);
            } else {
                assert!((w.normal - expected).norm() < 1e-12, "face normal");
                assert!((w.area - DX).abs() < 1e-12);
            }
        }
        assert!(sum_area_normal(&s).norm() < 1e-12);
        // Σ area = perimeter, less (2 − √2) Δx at each of the 4 convex corners (a corner particle
        // carries |n_1 + n_2| Δx = √2 Δx for the two edges it stands for).
        let perimeter = 2.0 * (0.6 + 0.4);
        let expected = perimeter - 4.0 * (2.0 - 2f64.sqrt()) * DX;
        assert!((sum_area(&s) - expected).abs() < 1e-12, "{}", sum_area(&s));
        check_partners(&s, 1, DX);
    }

    #[test]
    fn larger_rectangle_counts_wall_dummy_and_interior_cells() {
        // 12 × 8 cells; 2 dummy layers leave a 6 × 2 interior without particles.
        let shape = Shape::Rectangle {
            min: v(0.3, 0.3),
            max: v(1.5, 1.1),
        };
        let s = solid_particles(&shape, &lattice(DX, [30, 30]), 2, all_exposed);
        assert_eq!(s.walls.len(), 12 * 8 - 10 * 6);
        assert_eq!(s.dummies.len(), 10 * 6 - 6 * 2);
        assert!(sum_area_normal(&s).norm() < 1e-12);
        let perimeter = 2.0 * (1.2 + 0.8);
        assert!((sum_area(&s) - (perimeter - 4.0 * (2.0 - 2f64.sqrt()) * DX)).abs() < 1e-12);
        check_partners(&s, 2, DX);
        // Dummy rows sit 1 and 2 cells behind the faces: a bottom-face dummy pairs straight down.
        let d = s
            .dummies
            .iter()
            .find(|d| d.cell == [7, 5])
            .expect("dummy two rows above the bottom face");
        assert_eq!(s.walls[d.partner].cell, [7, 3]);
        // Row-major order: x fastest, then z.
        for w in s.walls.windows(2) {
            assert!((w[0].cell[1], w[0].cell[0]) < (w[1].cell[1], w[1].cell[0]));
        }
    }

    #[test]
    fn lattice_box_clips_the_candidates() {
        let shape = Shape::Rectangle {
            min: v(0.3, 0.3),
            max: v(0.9, 0.7),
        };
        let mut l = lattice(DX, [20, 20]);
        l.hi = [6, 20]; // cells with x centre ≤ 0.55 only
        let s = solid_particles(&shape, &l, 1, all_exposed);
        assert!(s.walls.iter().all(|w| w.cell[0] < 6));
        assert_eq!(s.walls.len(), 3 + 3 + 2);
    }

    #[test]
    fn rectangle_on_the_floor_has_no_bottom_wall_row() {
        let shape = Shape::Rectangle {
            min: v(0.3, 0.0),
            max: v(0.9, 0.4),
        };
        let on_floor = |a: &Vector<2>, b: &Vector<2>| !(a.y.abs() < 1e-12 && b.y.abs() < 1e-12);
        let s = solid_particles(&shape, &lattice(DX, [20, 20]), 2, on_floor);
        // Top row of 6 and the two side columns of 4 (top corners shared).
        assert_eq!(s.walls.len(), 6 + 4 + 4 - 2);
        for w in &s.walls {
            assert!(w.normal.y > -1e-12, "downward normal at {:?}", w.cell);
            if w.cell[1] == 0 {
                // Only the side columns reach the floor row, with horizontal normals.
                assert!(w.cell[0] == 3 || w.cell[0] == 8);
                assert!(w.normal.y.abs() < 1e-12);
            }
        }
        // The floor row between the side columns holds dummies, not walls.
        assert!(s.dummies.iter().any(|d| d.cell == [5, 0]));
        check_partners(&s, 2, DX);
        // Without the bottom, the normals do not close: Σ area n points up, by the bottom's length.
        assert!((sum_area_normal(&s) - v(0.0, 0.6)).norm() < 1e-12);
    }

    fn beach() -> Shape {
        // Slope 1:3 from the toe at (1, 0) up to (4, 1), standing on the floor against x = 4.
        Shape::Polygon {
            vertices: vec![v(1.0, 0.0), v(4.0, 0.0), v(4.0, 1.0)],
        }
    }

    fn beach_exposed(a: &Vector<2>, b: &Vector<2>) -> bool {
        let floor = a.y.abs() < 1e-12 && b.y.abs() < 1e-12;
        let side = (a.x - 4.0).abs() < 1e-12 && (b.x - 4.0).abs() < 1e-12;
        !floor && !side
    }

    #[test]
    fn beach_walls_follow_the_slope_only() {
        let dx = 0.05;
        let shape = beach();
        shape.validate().unwrap();
        let l = lattice(dx, [80, 30]);
        let s = solid_particles(&shape, &l, 3, beach_exposed);
        let slope_normal = v(-1.0, 3.0).normalize();
        assert!(!s.walls.is_empty());
        for w in &s.walls {
            // Every wall particle is within Δx of the slope (none along the floor or the side).
            assert!(segment_distance(&w.position, &v(1.0, 0.0), &v(4.0, 1.0)) < dx);
            if w.position.x > 1.3 && w.position.x < 3.7 {
                let angle = w.normal.dot(&slope_normal).clamp(-1.0, 1.0).acos();
                assert!(angle < 10f64.to_radians(), "normal {:?}", w.normal);
            }
        }
        // Beyond the toe (where the slope is more than Δx above it), the floor row holds no wall.
        assert!(s.walls.iter().all(|w| w.cell[1] > 0 || w.position.x < 1.3));
        // The slope passes through a cell centre every third column, so its wall band holds 78
        // particles, not L/Δx ≈ 63: length weighting still gives Σ area = L and Σ area n = L n.
        let slope_length = 10f64.sqrt();
        assert_eq!(s.walls.len(), 78);
        assert!(
            (sum_area(&s) - slope_length).abs() < 1e-12,
            "{}",
            sum_area(&s)
        );
        assert!((sum_area_normal(&s) - slope_length * slope_normal).norm() < 1e-12);
        check_partners(&s, 3, dx);
        // The reversed vertex order gives the same particles.
        let reversed = Shape::Polygon {
            vertices: vec![v(4.0, 1.0), v(4.0, 0.0), v(1.0, 0.0)],
        };
        let r = solid_particles(&reversed, &l, 3, beach_exposed);
        assert_eq!(r.walls.len(), s.walls.len());
        assert_eq!(r.dummies.len(), s.dummies.len());
        for (a, b) in r.walls.iter().zip(&s.walls) {
            assert_eq!(a.cell, b.cell);
            assert!((a.normal - b.normal).norm() < 1e-12);
        }
    }

    #[test]
    fn rotated_square_and_triangle_areas_approximate_the_perimeter() {
        let dx = 0.02;
        let l = lattice(dx, [200, 200]);
        let c = v(2.0, 2.0);
        let (s30, c30) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let square = Shape::Polygon {
            vertices: [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
                .iter()
                .map(|&(x, z)| c + v(c30 * x - s30 * z, s30 * x + c30 * z))
                .collect(),
        };
        square.validate().unwrap();
        let s = solid_particles(&square, &l, 2, all_exposed);
        assert!((sum_area(&s) - 4.0).abs() < 0.02 * 4.0, "{}", sum_area(&s));
        // Length weighting closes the normals exactly, for any edge direction.
        assert!(sum_area_normal(&s).norm() < 1e-12);
        check_partners(&s, 2, dx);
        for w in &s.walls {
            assert!((w.normal.norm() - 1.0).abs() < 1e-12);
            // The normal points out of the square (away from its centre).
            assert!(w.normal.dot(&(w.position - c)) > 0.0);
        }
        let triangle = Shape::Polygon {
            vertices: vec![v(1.0, 1.0), v(3.0, 1.2), v(1.7, 2.9)],
        };
        triangle.validate().unwrap();
        let t = solid_particles(&triangle, &l, 2, all_exposed);
        let perimeter: Real = triangle.edges().iter().map(|e| (e.b - e.a).norm()).sum();
        assert!(
            (sum_area(&t) - perimeter).abs() < 0.02 * perimeter,
            "{}",
            sum_area(&t)
        );
        assert!(sum_area_normal(&t).norm() < 1e-12);
        check_partners(&t, 2, dx);
        eprintln!(
            "square {} triangle {} of {perimeter}",
            sum_area(&s),
            sum_area(&t)
        );
        // Deterministic: the same call gives the same particles.
        assert_eq!(solid_particles(&triangle, &l, 2, all_exposed), t);
    }

    #[test]
    fn nearest_wall_searches_past_the_first_ring_and_breaks_ties_by_index() {
        // A wall on ring 3 at the diagonal (|r|² = 18) loses to one on ring 4 (|r|² = 16).
        let walls: HashMap<[i64; 2], usize> = [([13, 13], 0), ([14, 10], 1)].into();
        assert_eq!(nearest_wall(&walls, [10, 10], 20), Some(1));
        // Equal distances: the lowest index wins, whatever the visiting order.
        let walls: HashMap<[i64; 2], usize> = [([10, 12], 5), ([12, 10], 3), ([8, 10], 4)].into();
        assert_eq!(nearest_wall(&walls, [10, 10], 20), Some(3));
        // A tie across rings: (3, 4) on ring 4 and (5, 0) on ring 5, both |r|² = 25.
        let walls: HashMap<[i64; 2], usize> = [([13, 14], 7), ([15, 10], 2)].into();
        assert_eq!(nearest_wall(&walls, [10, 10], 20), Some(2));
        assert_eq!(nearest_wall(&HashMap::new(), [0, 0], 5), None);
    }

    #[test]
    fn shape_properties_match_hand_values() {
        let rect = Shape::Rectangle {
            min: v(1.0, 2.0),
            max: v(3.0, 3.0),
        };
        assert!(rect.contains(&v(2.0, 2.5)));
        assert!(rect.contains(&v(1.0, 2.0)) && rect.contains(&v(3.0, 2.7)));
        assert!(!rect.contains(&v(3.01, 2.5)) && !rect.contains(&v(2.0, 1.99)));
        assert!((rect.area() - 2.0).abs() < 1e-12);
        assert!((rect.centroid() - v(2.0, 2.5)).norm() < 1e-12);
        // b h (b² + h²) / 12 about the centroid, plus A |Δ|² about a shifted point.
        let j = 2.0 * (4.0 + 1.0) / 12.0;
        assert!((rect.second_moment_about(&v(2.0, 2.5)) - j).abs() < 1e-12);
        assert!((rect.second_moment_about(&v(0.0, 0.0)) - (j + 2.0 * (4.0 + 6.25))).abs() < 1e-12);

        // Square of side a = 2 as a clockwise polygon: a⁴/6 about its centre.
        let square = Shape::Polygon {
            vertices: vec![v(-1.0, 5.0), v(-1.0, 7.0), v(1.0, 7.0), v(1.0, 5.0)],
        };
        square.validate().unwrap();
        assert!((square.area() - 4.0).abs() < 1e-12);
        assert!((square.centroid() - v(0.0, 6.0)).norm() < 1e-12);
        assert!((square.second_moment_about(&v(0.0, 6.0)) - 16.0 / 6.0).abs() < 1e-12);
        let as_rect = Shape::Rectangle {
            min: v(-1.0, 5.0),
            max: v(1.0, 7.0),
        };
        assert!((as_rect.second_moment_about(&v(0.0, 6.0)) - 16.0 / 6.0).abs() < 1e-12);

        // Right triangle with legs 3: area 4.5, centroid (1, 1), J_c = 2 · b h³ / 36 = 4.5.
        let tri = Shape::Polygon {
            vertices: vec![v(0.0, 0.0), v(3.0, 0.0), v(0.0, 3.0)],
        };
        assert!((tri.area() - 4.5).abs() < 1e-12);
        assert!((tri.centroid() - v(1.0, 1.0)).norm() < 1e-12);
        assert!((tri.second_moment_about(&v(1.0, 1.0)) - 4.5).abs() < 1e-12);
        assert!(tri.contains(&v(1.0, 1.0)));
        assert!(tri.contains(&v(1.5, 1.5)), "on the hypotenuse");
        assert!(tri.contains(&v(0.0, 0.0)) && tri.contains(&v(2.0, 0.0)));
        assert!(!tri.contains(&v(1.6, 1.6)) && !tri.contains(&v(-0.1, 1.0)));
        assert!((distance_to_boundary(&tri, &v(1.0, 1.0)) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((distance_to_boundary(&tri, &v(4.0, 0.0)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn validate_rejects_bad_shapes() {
        // Bow-tie with a non-zero signed area: only the crossing test can catch it.
        let bow_tie = Shape::Polygon {
            vertices: vec![v(0.0, 0.0), v(2.0, 2.0), v(2.0, 0.0), v(0.0, 1.0)],
        };
        let err = bow_tie.validate().unwrap_err();
        assert!(err.contains("intersect"), "{err}");
        let two = Shape::Polygon {
            vertices: vec![v(0.0, 0.0), v(1.0, 0.0)],
        };
        assert!(two.validate().unwrap_err().contains("3 vertices"));
        let flat = Shape::Polygon {
            vertices: vec![v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)],
        };
        assert!(flat.validate().is_err());
        let repeated = Shape::Polygon {
            vertices: vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 0.0)],
        };
        assert!(repeated.validate().is_err());
        let inverted = Shape::Rectangle {
            min: v(1.0, 0.0),
            max: v(0.0, 1.0),
        };
        assert!(inverted.validate().is_err());
        // A concave (L-shaped) polygon is fine.
        let l_shape = Shape::Polygon {
            vertices: vec![
                v(0.0, 0.0),
                v(2.0, 0.0),
                v(2.0, 1.0),
                v(1.0, 1.0),
                v(1.0, 2.0),
                v(0.0, 2.0),
            ],
        };
        l_shape.validate().unwrap();
        assert!((l_shape.area() - 3.0).abs() < 1e-12);
    }
}
