//! Boundary particles of a convex 2D solid laid along its edges (a structure's
//! `layout = "fitted"`), instead of on the lattice cells of [`super::solids::solid_particles`].
//!
//! Layer `k` (`0` the wall layer, `1..=L` the dummies) lies on the inward offset of the polygon at
//! depth `δ_k = (k + ½) Δx`: the polygon clipped by the half-planes `n_e·(r − a_e) ≤ −δ_k` of all
//! its edges `e` (outward normal `n_e`, first vertex `a_e`), which is the exact offset of a convex
//! polygon. A layer of perimeter `P_k` carries `N_k = max(1, round(P_k/Δx))` particles at the arc
//! spacing `P_k/N_k`, the first at the layer's first vertex. On a rectangle whose faces lie on
//! lattice lines this is the lattice layout (one wall ring half a spacing inside the faces, the
//! dummy rings behind it); on a tilted or curved edge the wall particles lie on a line parallel to
//! the edge, half a spacing inside it, instead of on a staircase of cells.
//!
//! Wall particle `w` stands for the stretch of the wall layer half way to its neighbours on either
//! side, each piece with the normal `n_e` of the edge whose offset it lies on. An edge is longer
//! than its offset by what the offset loses at the polygon's corners (`δ_0 tan(φ/2)` at a corner
//! that turns by `φ`); that length goes, with `n_e`, to the wall particle nearest the end of the
//! offset. Hence `Σ_w A_w n_w = Σ_e L_e n_e` (zero for a closed body) and `Σ_w A_w` is the
//! perimeter less the corner deficits, as for the lattice layout; on the lattice-aligned rectangle
//! a face particle gets `Δx` and a corner particle `√2 Δx` along the diagonal.
//!
//! Each piece also enters the particle's [`SurfaceMoments`] with its centre on the edge itself
//! (the offset piece moved `δ_0` outward; a corner deficit at the middle of the stretch it
//! covers), so that the loads integrate a linear pressure exactly over the polygon's edges.
//!
//! A dummy's partner is its nearest wall particle.

use super::solids::{DummySite, Lattice, Shape, SolidParticles, WallSite};
use super::surface::SurfaceMoments;
use crate::math::{Real, Vector};
use serde::{Deserialize, Serialize};

/// How a structure's boundary particles are laid out (the `layout` key of a structure).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// On the lattice cells inside the shape (default; exact for faces on lattice lines, a
    /// staircase on tilted or curved edges): [`super::solids::solid_particles`].
    #[default]
    Lattice,
    /// Along the edges of a convex polygon, layer by layer on its inward offsets ([`fitted_particles`]).
    Fitted,
}

/// Fluid lattice cells closer than this many spacings to a fitted solid's edges (outside it) are
/// left empty: the nearest fluid particle is then at least `0.75 Δx` from the wall layer, the
/// clearance the kinematic wall condition keeps (docs/theory.md §5.4).
pub const FITTED_FLUID_CLEARANCE: Real = 0.25;

/// A vertex of an offset polygon, with the index of the original edge on whose offset the edge
/// leaving it lies.
#[derive(Clone, Copy, Debug)]
struct Vertex {
    at: Vector<2>,
    edge: usize,
}

/// A convex polygon's vertices counter-clockwise, and its edges' outward unit normals.
struct Convex {
    vertices: Vec<Vector<2>>,
    normals: Vec<Vector<2>>,
}

impl Convex {
    /// `None` unless `shape` is a convex polygon or a rectangle (collinear vertices allowed).
    fn new(shape: &Shape) -> Option<Self> {
        let mut vertices = match shape {
            Shape::Rectangle { min, max } => vec![
                *min,
                Vector::<2>::new(max.x, min.y),
                *max,
                Vector::<2>::new(min.x, max.y),
            ],
            Shape::Polygon { vertices } => vertices.clone(),
        };
        let n = vertices.len();
        let cross = |u: Vector<2>, v: Vector<2>| u.x * v.y - u.y * v.x;
        let area: Real = (0..n)
            .map(|i| cross(vertices[i], vertices[(i + 1) % n]))
            .sum();
        if area < 0.0 {
            vertices.reverse();
        }
        let turn = |i: usize| {
            let (a, b, c) = (vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]);
            cross(b - a, c - b)
        };
        if n < 3 || (0..n).any(|i| turn(i) < 0.0) {
            return None;
        }
        let normals = (0..n)
            .map(|i| {
                let t = vertices[(i + 1) % n] - vertices[i];
                Vector::<2>::new(t.y, -t.x) / t.norm()
            })
            .collect();
        Some(Self { vertices, normals })
    }

    /// The inward offset at depth `depth` \[m\] (empty if the polygon is thinner than twice that).
    fn offset(&self, depth: Real) -> Vec<Vertex> {
        let mut poly: Vec<Vertex> = self
            .vertices
            .iter()
            .enumerate()
            .map(|(edge, &at)| Vertex { at, edge })
            .collect();
        let mut next = Vec::with_capacity(poly.len() + 2);
        for (e, (a, n)) in self.vertices.iter().zip(&self.normals).enumerate() {
            let side = |p: &Vector<2>| n.dot(&(p - a)) + depth;
            next.clear();
            for k in 0..poly.len() {
                let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
                let (sp, sq) = (side(&p.at), side(&q.at));
                let crossing = || p.at + (q.at - p.at) * (sp / (sp - sq));
                match (sp <= 0.0, sq <= 0.0) {
                    (true, true) => next.push(p),
                    (true, false) => {
                        next.push(p);
                        next.push(Vertex {
                            at: crossing(),
                            edge: e,
                        });
                    }
                    (false, true) => next.push(Vertex {
                        at: crossing(),
                        edge: p.edge,
                    }),
                    (false, false) => {}
                }
            }
            std::mem::swap(&mut poly, &mut next);
            if poly.is_empty() {
                return poly;
            }
        }
        // Drop the vertices that start a zero-length edge (a corner clipped to a point).
        let tol = 1e-9 * depth.max(Real::MIN_POSITIVE);
        let mut k = 0;
        while k < poly.len() && poly.len() > 1 {
            let q = poly[(k + 1) % poly.len()].at;
            if (q - poly[k].at).norm() <= tol {
                poly.remove(k);
            } else {
                k += 1;
            }
        }
        poly
    }
}

/// Points at arc spacing `P/N` round the closed polygon `poly`, from its first vertex, with the
/// arc length of each point and the perimeter `P`.
fn spaced_points(poly: &[Vertex], spacing: Real) -> (Vec<(Vector<2>, Real)>, Real) {
    let n = poly.len();
    let lengths: Vec<Real> = (0..n)
        .map(|k| (poly[(k + 1) % n].at - poly[k].at).norm())
        .collect();
    let perimeter: Real = lengths.iter().sum();
    let count = ((perimeter / spacing).round() as usize).max(1);
    let ds = perimeter / count as Real;
    let mut out = Vec::with_capacity(count);
    let (mut k, mut start) = (0, 0.0);
    for j in 0..count {
        let s = j as Real * ds;
        while k + 1 < n && s > start + lengths[k] {
            start += lengths[k];
            k += 1;
        }
        let t = if lengths[k] > 0.0 {
            ((s - start) / lengths[k]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, b) = (poly[k].at, poly[(k + 1) % n].at);
        out.push((a + (b - a) * t, s));
    }
    (out, perimeter)
}

/// Index of the point of `points` nearest to `p` (lowest index on ties).
fn nearest(points: &[WallSite], p: &Vector<2>) -> usize {
    let mut best = (Real::INFINITY, 0);
    for (i, w) in points.iter().enumerate() {
        let d = (w.position - p).norm_squared();
        if d < best.0 {
            best = (d, i);
        }
    }
    best.1
}

/// Generates the wall and dummy particles of the convex polygon (or rectangle) `shape` along its
/// edges, with `dummy_layers` layers of dummies (see the module documentation). Every edge is
/// taken as exposed to the fluid. `Err` if the shape is not convex, or thinner than one spacing
/// (no wall layer fits inside it).
pub fn fitted_particles(
    shape: &Shape,
    lattice: &Lattice,
    dummy_layers: usize,
) -> Result<SolidParticles, String> {
    let dx = lattice.spacing;
    let convex = Convex::new(shape).ok_or("the fitted layout needs a convex polygon")?;
    let cell_of = |p: &Vector<2>| {
        let k = |c: usize| ((p[c] - lattice.origin[c]) / dx).floor() as i64;
        [k(0), k(1)]
    };
    let depth0 = 0.5 * dx;
    let wall_layer = convex.offset(depth0);
    if wall_layer.len() < 2 {
        return Err(format!(
            "the fitted layout needs a body at least one spacing ({dx} m) thick"
        ));
    }
    let (points, perimeter) = spaced_points(&wall_layer, dx);
    let mut out = SolidParticles {
        walls: points
            .iter()
            .map(|&(position, _)| WallSite {
                cell: cell_of(&position),
                position,
                normal: Vector::<2>::zeros(),
                area: 0.0,
                surface: SurfaceMoments::default(),
            })
            .collect(),
        dummies: Vec::new(),
    };
    // Surface-element vectors: each wall particle's stretch of the wall layer, piece by piece,
    // and the pieces' moments about the particle (centred on the edge, `δ_0` outward).
    let mut element = vec![Vector::<2>::zeros(); points.len()];
    let mut moments = vec![SurfaceMoments::<2>::default(); points.len()];
    let ds = perimeter / points.len() as Real;
    let n = wall_layer.len();
    let mut start = 0.0;
    let mut covered = vec![(Real::INFINITY, Real::NEG_INFINITY); convex.vertices.len()];
    for k in 0..n {
        let (a, b) = (wall_layer[k].at, wall_layer[(k + 1) % n].at);
        let len = (b - a).norm();
        let e = wall_layer[k].edge;
        let normal = convex.normals[e];
        for (j, &(_, s)) in points.iter().enumerate() {
            for shift in [-perimeter, 0.0, perimeter] {
                let lo = (s - 0.5 * ds + shift).max(start);
                let hi = (s + 0.5 * ds + shift).min(start + len);
                if hi > lo {
                    element[j] += normal * (hi - lo);
                    let centre = a + (b - a) * ((0.5 * (lo + hi) - start) / len) + normal * depth0;
                    moments[j].add(hi - lo, &normal, &(centre - out.walls[j].position));
                }
            }
        }
        // Where along edge `e` (from its first vertex) this offset piece lies.
        let origin = convex.vertices[e];
        let tangent = Vector::<2>::new(-normal.y, normal.x);
        let (ta, tb) = ((a - origin).dot(&tangent), (b - origin).dot(&tangent));
        covered[e] = (covered[e].0.min(ta.min(tb)), covered[e].1.max(ta.max(tb)));
        start += len;
    }
    // What each edge loses to the offset at its ends goes to the wall particle nearest there.
    let m = convex.vertices.len();
    for (e, &(t0, t1)) in covered.iter().enumerate() {
        let (a, b) = (convex.vertices[e], convex.vertices[(e + 1) % m]);
        let normal = convex.normals[e];
        let length = (b - a).norm();
        let tangent = (b - a) / length;
        let inward = -normal * depth0;
        let mut give = |w: usize, lost: Real, centre: Vector<2>| {
            element[w] += normal * lost;
            moments[w].add(lost, &normal, &(centre - out.walls[w].position));
        };
        if t0 > t1 {
            let w = nearest(&out.walls, &(0.5 * (a + b) + inward));
            give(w, length, 0.5 * (a + b));
            continue;
        }
        for (lost, at, mid) in [(t0, t0, 0.5 * t0), (length - t1, t1, 0.5 * (t1 + length))] {
            if lost > 0.0 {
                let w = nearest(&out.walls, &(a + tangent * at + inward));
                give(w, lost, a + tangent * mid);
            }
        }
    }
    for ((wall, v), m) in out.walls.iter_mut().zip(&element).zip(&moments) {
        let len = v.norm();
        wall.area = len;
        wall.normal = if len > 1e-12 * dx { v / len } else { *v };
        wall.surface = *m;
    }
    for layer in 1..=dummy_layers {
        let poly = convex.offset((layer as Real + 0.5) * dx);
        if poly.is_empty() {
            break;
        }
        let points = if poly.len() < 2 {
            vec![(poly[0].at, 0.0)]
        } else {
            spaced_points(&poly, dx).0
        };
        for (position, _) in points {
            out.dummies.push(DummySite {
                cell: cell_of(&position),
                position,
                partner: nearest(&out.walls, &position),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::solids::solid_particles;
    use super::*;

    fn lattice(dx: Real) -> Lattice {
        Lattice {
            origin: Vector::<2>::zeros(),
            spacing: dx,
            lo: [0, 0],
            hi: [100, 100],
        }
    }

    /// On a rectangle with faces on lattice lines the fitted layout is the lattice layout: the
    /// same wall and dummy positions, normals and surface elements.
    #[test]
    fn lattice_aligned_rectangle_is_the_lattice_layout() {
        let dx = 0.1;
        let shape = Shape::Rectangle {
            min: Vector::<2>::new(1.0, 1.0),
            max: Vector::<2>::new(2.2, 1.8),
        };
        let lat = solid_particles(&shape, &lattice(dx), 2, |_, _| true);
        let fit = fitted_particles(&shape, &lattice(dx), 2).unwrap();
        assert_eq!(lat.walls.len(), fit.walls.len());
        assert_eq!(lat.dummies.len(), fit.dummies.len());
        for w in &lat.walls {
            let f = fit
                .walls
                .iter()
                .find(|f| (f.position - w.position).norm() < 1e-9)
                .unwrap_or_else(|| panic!("no fitted wall at {:?}", w.position));
            assert!(
                (f.normal - w.normal).norm() < 1e-9,
                "{:?} {:?}",
                f.normal,
                w.normal
            );
            assert!((f.area - w.area).abs() < 1e-9, "{} {}", f.area, w.area);
        }
        for d in &lat.dummies {
            assert!(fit
                .dummies
                .iter()
                .any(|f| (f.position - d.position).norm() < 1e-9));
        }
    }

    /// A heeled rectangle and a rounded-bilge section: the wall particles lie half a spacing
    /// inside the edges, evenly spaced, and the surface elements close (`Σ A n = 0`) and add up
    /// to the perimeter less the corner deficits.
    #[test]
    fn tilted_and_curved_sections_are_fitted() {
        let dx = 0.01;
        let (c, s) = (0.1_f64.cos(), 0.1_f64.sin());
        let turn = |x: Real, z: Real| Vector::<2>::new(0.5 + c * x - s * z, 0.5 + s * x + c * z);
        let heeled = Shape::Polygon {
            vertices: vec![
                turn(-0.15, -0.1),
                turn(0.15, -0.1),
                turn(0.15, 0.1),
                turn(-0.15, 0.1),
            ],
        };
        let mut bilge = vec![Vector::<2>::new(0.3, 0.556)];
        for (cx, from) in [(0.3512, 0.5), (0.6488, 0.75)] {
            for k in 0..8 {
                let a = std::f64::consts::PI * (2.0 * from + 0.5 * k as Real / 7.0);
                bilge.push(Vector::<2>::new(
                    cx + 0.0512 * a.cos(),
                    0.3512 + 0.0512 * a.sin(),
                ));
            }
        }
        bilge.push(Vector::<2>::new(0.7, 0.556));
        let bilge = Shape::Polygon { vertices: bilge };
        for shape in [heeled, bilge] {
            let fit = fitted_particles(&shape, &lattice(dx), 2).unwrap();
            let depth = |p: &Vector<2>| super::super::solids::distance_to_boundary(&shape, p);
            for w in &fit.walls {
                assert!((depth(&w.position) - 0.5 * dx).abs() < 1e-9);
            }
            let closure: Vector<2> = fit.walls.iter().map(|w| w.normal * w.area).sum();
            assert!(closure.norm() < 1e-12, "{closure:?}");
            let gaps: Vec<Real> = fit
                .walls
                .iter()
                .zip(fit.walls.iter().cycle().skip(1))
                .map(|(a, b)| (b.position - a.position).norm())
                .collect();
            // Shorter only where a chord cuts a corner (at worst Δx/√2 across a right angle).
            assert!(
                gaps.iter().all(|&g| g > 0.65 * dx && g < 1.05 * dx),
                "{gaps:?}"
            );
            assert!(!fit.dummies.is_empty());
        }
    }

    #[test]
    fn refuses_concave_and_thin_shapes() {
        let l = Shape::Polygon {
            vertices: [
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 0.5],
                [0.5, 0.5],
                [0.5, 1.0],
                [0.0, 1.0],
            ]
            .iter()
            .map(|v| Vector::<2>::new(v[0], v[1]))
            .collect(),
        };
        assert!(fitted_particles(&l, &lattice(0.1), 2).is_err());
        let thin = Shape::Rectangle {
            min: Vector::<2>::new(0.0, 0.0),
            max: Vector::<2>::new(1.0, 0.05),
        };
        assert!(fitted_particles(&thin, &lattice(0.1), 2).is_err());
    }
}
