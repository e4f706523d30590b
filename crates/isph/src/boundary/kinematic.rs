//! The kinematic wall condition on positions (docs/theory.md §5.4, eq. 5.4): fluid particles
//! that came too close to a wall face are put back in front of it.

use crate::math::{Real, Vector};
use crate::neighbors::NeighborList;
use crate::particles::Particles;
use rayon::prelude::*;

/// Closest approach of a fluid particle centre to a wall particle along its normal, in units of
/// Δx (the wall face itself is at ½).
const CLEARANCE: Real = 0.75;

/// Kinematic wall condition on positions (after stages S8–S9, docs/theory.md §5.4, eq. 5.4): a
/// fluid particle whose centre comes closer than `(CLEARANCE − ½) Δx` = 0.25 Δx to the face of a
/// wall particle `w` (the patch of half-width `Δx/2` centred `Δx/2` in front of `r_w`) is moved
/// along `n_w` until it is that far from the patch, and the part of its velocity relative to the
/// wall that points into the wall, `min(0, (u − U)·n_w)`, is removed (`u·n = U·n`). In front of
/// the patch that puts it `CLEARANCE Δx` from `r_w` along `n_w`. The faces considered are the
/// nearest one and every face whose wall particle the particle is in front of (`s > 0`); the
/// deepest of them moves it ([`Face`]).
///
/// Not the nearest face alone: at the end of a face next to a convex corner a particle can lie
/// nearest to the face it is beside (out of that face's reach) while it has crossed the corner's
/// face, and it went into the body. Not every face: the far face of a thin plate lies behind the
/// particle (`s < 0`), and its depth would throw the particle through the plate.
///
/// The distance to the patch, not to its plane: at a convex corner the corner particle's face is
/// a chamfer along the diagonal normal, and its plane passes `Δx/√2` from the two lattice fluid
/// particles beside the corner, inside the clearance, though each lies a full `Δx/2` in front of
/// the corner's faces. Measured against the plane, they were put back every step, and a body
/// stirred still water round its convex corners (and every step of a staircase) without end.
///
/// The patch, not the plane, also settles the lattice staircase (a tilted polygon edge): a fluid
/// particle has two wall particles at exactly Δx there, the one straight behind it and a sideways
/// one whose normal plane passes almost through it, but it lies beside the sideways one's patch
/// by almost `Δx/2`, out of its reach. Measured to that plane it was thrown 0.65 Δx off the
/// lattice every step in still water.
///
/// The pressure alone keeps interior particles off the walls; free-surface particles carry
/// `P = 0` and, in thin jets along a wall, nothing else stops them. Returns how many particles
/// were corrected (reported every step, so a case that relies on it shows it).
pub fn enforce_non_penetration<const D: usize>(
    particles: &mut Particles<D>,
    list: &NeighborList<D>,
    spacing: Real,
) -> usize {
    let f0 = particles.fluid().start;
    let walls = particles.walls();
    let normal = &particles.normal;
    let (boundary_pos, fluid_pos) = particles.position.split_at_mut(f0);
    let (boundary_vel, fluid_vel) = particles.velocity.split_at_mut(f0);
    let (boundary_pos, boundary_vel) = (&*boundary_pos, &*boundary_vel);
    fluid_pos
        .par_iter_mut()
        .zip(fluid_vel.par_iter_mut())
        .enumerate()
        .map(|(k, (r, u))| {
            let js = list.row(f0 + k).js();
            let faces = js
                .iter()
                .map(|&j| j as usize)
                .filter(|j| walls.contains(j))
                .map(|w| (w, Face::of(&(*r - boundary_pos[w]), &normal[w], spacing)));
            let nearest = faces
                .clone()
                .min_by(|a, b| a.1.distance_squared.total_cmp(&b.1.distance_squared));
            let Some((nearest, face)) = nearest else {
                return 0;
            };
            let (depth, w) = faces
                .filter(|(_, f)| f.in_front)
                .filter_map(|(w, f)| f.depth.map(|d| (d, w)))
                .chain(face.depth.map(|d| (d, nearest)))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((0.0, nearest));
            if depth >= 0.0 {
                return 0;
            }
            let n = normal[w];
            *r -= n * depth;
            let un = (*u - boundary_vel[w]).dot(&n);
            if un < 0.0 {
                *u -= n * un;
            }
            1
        })
        .sum()
}

/// Where a point at `d = r − r_w` [m] lies against the face of wall particle `w`: the patch of
/// half-width `Δx/2` centred `Δx/2` in front of `r_w` along its unit normal `n`. With `s = d·n` and
/// the lateral offset beyond the patch `ℓ = max(0, |d − s n| − Δx/2)`:
struct Face {
    /// `(s − Δx/2)² + ℓ²` [m²], the squared distance to the patch.
    distance_squared: Real,
    /// `s > 0`: the point is on the fluid side of `r_w`.
    in_front: bool,
    /// `s − Δx/2 − √(γ² − ℓ²)` [m] with the gap `γ = (CLEARANCE − ½) Δx`, negative inside the
    /// clearance; `None` where `ℓ ≥ γ` (the point lies beside the patch, out of its reach).
    depth: Option<Real>,
}

impl Face {
    fn of<const D: usize>(d: &Vector<D>, n: &Vector<D>, spacing: Real) -> Self {
        let s = d.dot(n);
        let half = 0.5 * spacing;
        let beside = ((d - n * s).norm() - half).max(0.0);
        let gap = (CLEARANCE - 0.5) * spacing;
        Face {
            distance_squared: (s - half).powi(2) + beside * beside,
            in_front: s > 0.0,
            depth: (beside < gap).then(|| s - half - (gap * gap - beside * beside).sqrt()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::lattice::{build, Aabb, FluidBlock, Geometry, SolidSpec};
    use crate::particles::solids::Shape;
    use crate::sph::kernel::Kernel;

    const DX: Real = 0.1;

    /// Still water 0.6 m deep over a step 0.3 m high standing on the floor of a 1 m tank against
    /// its left wall, Δx = 0.1 m: the step's top face and side meet at a convex corner (0.3, 0.3) m,
    /// whose wall particle has the diagonal normal.
    fn step() -> (Particles<2>, NeighborList<2>) {
        let geometry = Geometry {
            spacing: DX,
            tank: Aabb {
                min: Vector::<2>::new(0.0, 0.0),
                max: Vector::<2>::new(1.0, 0.8),
            },
            dummy_layers: 3,
            fluid: vec![FluidBlock {
                region: Aabb {
                    min: Vector::<2>::new(0.0, 0.0),
                    max: Vector::<2>::new(1.0, 0.6),
                },
                velocity: Vector::<2>::zeros(),
            }],
            paddle: None,
            solids: vec![SolidSpec {
                shape: Shape::Rectangle {
                    min: Vector::<2>::new(0.0, 0.0),
                    max: Vector::<2>::new(0.3, 0.3),
                },
                body: 1,
                layout: Default::default(),
            }],
        };
        let particles = build(&geometry, 1000.0);
        let kernel = Kernel::<2>::new(1.2 * DX);
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &particles.position, kernel.support());
        (particles, list)
    }

    fn fluid_at(p: &Particles<2>, at: Vector<2>) -> usize {
        p.fluid()
            .find(|&i| (p.position[i] - at).norm() < 1e-9)
            .expect("a fluid particle there")
    }

    /// The lattice is left alone, the convex corner included: its two fluid neighbours beside
    /// the corner are `Δx/√2` from the corner wall particle along its diagonal normal but a full
    /// `Δx/2` in front of the faces, where a test along the diagonal plane alone put them back
    /// every step.
    #[test]
    fn the_lattice_beside_a_convex_corner_is_not_moved() {
        let (mut p, list) = step();
        let corner = p
            .walls()
            .find(|&w| (p.position[w] - Vector::<2>::new(0.25, 0.25)).norm() < 1e-9)
            .unwrap();
        assert!((p.normal[corner] - Vector::<2>::new(1.0, 1.0).normalize()).norm() < 1e-12);
        let before = p.position.clone();
        assert_eq!(enforce_non_penetration(&mut p, &list, DX), 0);
        assert_eq!(p.position, before);
    }

    /// A particle closer than `0.25 Δx` to a face is put back `0.75 Δx` in front of the wall
    /// layer along the face's normal and loses its velocity into the wall; one that came to the
    /// corner along the diagonal (0.72 Δx from the corner particle, the corner itself at
    /// `Δx/√2`) is put back along the diagonal.
    #[test]
    fn a_particle_too_close_to_a_face_is_put_back() {
        let (mut p, list) = step();
        let side = fluid_at(&p, Vector::<2>::new(0.35, 0.15));
        p.position[side] = Vector::<2>::new(0.31, 0.15);
        p.velocity[side] = Vector::<2>::new(-0.2, 0.1);
        let diagonal = fluid_at(&p, Vector::<2>::new(0.35, 0.35));
        let inward = Vector::<2>::new(1.0, 1.0).normalize();
        p.position[diagonal] = Vector::<2>::new(0.25, 0.25) + inward * (0.72 * DX);
        assert_eq!(enforce_non_penetration(&mut p, &list, DX), 2);
        assert!((p.position[side] - Vector::<2>::new(0.325, 0.15)).norm() < 1e-12);
        assert!((p.velocity[side] - Vector::<2>::new(0.0, 0.1)).norm() < 1e-12);
        let back = p.position[diagonal] - Vector::<2>::new(0.25, 0.25);
        assert!(
            (back - inward * (CLEARANCE * DX)).norm() < 1e-12,
            "{back:?}"
        );
    }

    /// A particle that slipped into the step just below the convex corner, where the side face's
    /// patch ends: it lies nearest to the side face, but beside it (0.27 Δx beyond its end, out of
    /// its reach), while it has crossed the corner's diagonal face. The corner's face puts it
    /// back, out of the step, to the clearance of that face.
    #[test]
    fn a_particle_inside_a_convex_corner_is_put_back() {
        let (mut p, list) = step();
        let i = fluid_at(&p, Vector::<2>::new(0.35, 0.25));
        let inside = Vector::<2>::new(0.29975, 0.227);
        p.position[i] = inside;
        assert_eq!(enforce_non_penetration(&mut p, &list, DX), 1);
        let r = p.position[i];
        assert!(r.x > 0.3, "{r:?} still inside the step");
        let corner = Vector::<2>::new(0.25, 0.25);
        let n = Vector::<2>::new(1.0, 1.0).normalize();
        let face = Face::of(&(r - corner), &n, DX);
        assert!(face.depth.unwrap().abs() < 1e-12, "{:?}", face.depth);
        assert!(((r - inside).normalize() - n).norm() < 1e-12);
    }
}
