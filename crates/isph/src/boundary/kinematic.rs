//! The kinematic wall condition on positions (docs/theory.md §5.4, eq. 5.4): fluid particles
//! that came too close to a wall face are put back in front of it.

use crate::math::{Real, Vector};
use crate::neighbors::NeighborList;
use crate::particles::Particles;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Closest approach of a fluid particle centre to a wall particle along its normal, in units of
/// Δx (the wall face itself is at ½).
const CLEARANCE: Real = 0.75;

/// How a fluid particle's approach to a wall face ends (the `wall_approach` key of the case;
/// docs/theory.md §5.4, eq. 5.4b).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WallApproach {
    /// In the step it reaches the clearance (default): eq. 5.4 puts the particle back and
    /// removes its whole velocity into the wall at once.
    #[default]
    Stopped,
    /// Over a relaxation time, for the particle's own velocity: a particle at distance `d ≥ 0`
    /// from the clearance that approaches the face (`(u − U)·n < 0`) and whose velocity towards
    /// it beyond its fluid neighbours' kernel mean `ū` would take it across within `τ` has that
    /// part cut to `d/τ`,
    /// `(u − ū)·n ← max((u − ū)·n, −d/τ)` (eq. 5.4b), with `τ = c_τ h/u_ref` as the density
    /// term's relaxation time (eq. 6.1b). The flow's part, `(ū − U)·n`, is left to the
    /// pressure and to eq. 5.4, which still puts back what crosses the clearance.
    Relaxed {
        /// `c_τ`, the relaxation time in units of `h/u_ref` [-] (0.447, the density term's).
        time: Real,
    },
}

impl WallApproach {
    /// The relaxation time `τ` \[s\] for the crossing time `h/u_ref` \[s\], `None` when the
    /// approach is stopped.
    pub fn relaxation_time(&self, crossing: Real) -> Option<Real> {
        match *self {
            WallApproach::Stopped => None,
            WallApproach::Relaxed { time } => Some(time * crossing),
        }
    }
}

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
/// The distance to the patch, not to its plane, and at a lattice corner to the corner's two
/// faces ([`faces_of`]), not to its chamfer: the corner particle's normal is the diagonal, and the
/// diagonal plane passes `Δx/√2` from the two lattice fluid particles beside a convex corner,
/// inside the clearance, though each lies a full `Δx/2` in front of the corner's faces. Measured
/// against the plane, they were put back every step, and a body stirred still water round its
/// convex corners (and every step of a staircase) without end.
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
///
/// With a relaxation time `relaxation` \[s\] ([`WallApproach::Relaxed`]), a particle outside
/// the clearance of its deepest face, at distance `d` from it, that approaches the face and whose
/// own velocity towards it, `(u − ū)·n` with `ū = Σ_j W_ij u_j / Σ_j W_ij` over its fluid neighbours, exceeds
/// `d/relaxation` is slowed to that (eq. 5.4b; a particle without fluid neighbours has `ū = U`);
/// it is not counted. `ū` is taken from a copy of the fluid's velocities made first in
/// `velocity_snapshot` (fluid order, any content on entry), so the result does not depend on the
/// thread count. Stopped at once instead, a particle's momentum into the wall, `m (u − U)·n`, is
/// removed in one step: the next solve answers the jump of its velocity against its neighbours'
/// with a pressure pulse of order `ρ0 |(u − U)·n| h/Δt` round it, and the body's load with a
/// one-sample spike that grows as the step shrinks.
pub fn enforce_non_penetration<const D: usize>(
    particles: &mut Particles<D>,
    list: &NeighborList<D>,
    spacing: Real,
    relaxation: Option<Real>,
    velocity_snapshot: &mut Vec<Vector<D>>,
) -> usize {
    let fluid = particles.fluid();
    let f0 = fluid.start;
    velocity_snapshot.clear();
    if relaxation.is_some() {
        velocity_snapshot.extend_from_slice(&particles.velocity[fluid.clone()]);
    }
    let neighbours = &*velocity_snapshot;
    let walls = particles.walls();
    let (normal, area) = (&particles.normal, &particles.area);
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
                .flat_map(|w| {
                    let d = *r - boundary_pos[w];
                    faces_of(&normal[w], area[w], spacing)
                        .into_iter()
                        .flatten()
                        .map(move |(n, corner)| (w, n, Face::of(&d, &n, spacing, corner)))
                });
            let nearest = faces
                .clone()
                .min_by(|a, b| a.2.distance_squared.total_cmp(&b.2.distance_squared));
            let Some((nearest, nearest_n, face)) = nearest else {
                return 0;
            };
            let (depth, w, n) = faces
                .filter(|(_, _, f)| f.in_front)
                .filter_map(|(w, n, f)| f.depth.map(|d| (d, w, n)))
                .chain(face.depth.map(|d| (d, nearest, nearest_n)))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((0.0, nearest, nearest_n));
            let un = (*u - boundary_vel[w]).dot(&n);
            if depth >= 0.0 {
                if let Some(tau) = relaxation.filter(|_| un < 0.0) {
                    let (weight, sum) = list
                        .row(f0 + k)
                        .iter()
                        .filter(|(j, _)| fluid.contains(j))
                        .fold((0.0, Vector::<D>::zeros()), |(s, v), (j, g)| {
                            (s + g.w(), v + neighbours[j - f0] * g.w())
                        });
                    let mean = if weight > 0.0 {
                        sum / weight
                    } else {
                        boundary_vel[w]
                    };
                    let own = (*u - mean).dot(&n);
                    if own * tau < -depth {
                        *u -= n * (own + depth / tau);
                    }
                }
                return 0;
            }
            *r -= n * depth;
            if un < 0.0 {
                *u -= n * un;
            }
            1
        })
        .sum()
}

/// The faces of a wall particle of unit normal `n` and surface element `area` [m^(D−1)], each as
/// its outward normal and whether it is one face of a corner: the particle's own patch, or, for a
/// lattice corner in 2D (`area = √2 Δx`, a `Δx` on each of two perpendicular faces, `n` their
/// diagonal), those two faces, `n` turned by ±45°.
///
/// Not the corner's chamfer: its patch (the diagonal, `Δx` wide, centred `Δx/2` out along `n`)
/// sticks out of the body's faces by up to `0.21 Δx` at its ends, so a particle passing a convex
/// corner half a clearance below its face was put back by `0.12 Δx` in one step (the jump of the
/// chamfer's reach at `ℓ = γ`), which compressed its neighbours and gave the body's load a
/// one-sample spike through the density term of the source (eq. 6.1).
fn faces_of<const D: usize>(
    n: &Vector<D>,
    area: Real,
    spacing: Real,
) -> [Option<(Vector<D>, bool)>; 2] {
    let corner = D == 2 && (area - std::f64::consts::SQRT_2 * spacing).abs() < 1e-6 * spacing;
    if !corner {
        return [Some((*n, false)), None];
    }
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let (mut a, mut b) = (*n, *n);
    a[0] = h * (n[0] - n[1]);
    a[1] = h * (n[0] + n[1]);
    b[0] = h * (n[0] + n[1]);
    b[1] = h * (n[1] - n[0]);
    [Some((a, true)), Some((b, true))]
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
    /// clearance; `None` where `ℓ ≥ γ` (the point lies beside the patch, out of its reach), and
    /// for a corner's face also where `ℓ > 0` behind the patch's plane (`s < Δx/2`): beside the
    /// convex end of a corner's face and behind it lies the other face's side of the corner,
    /// outside the body (the inner end meets the next wall particle's patch, which reaches it).
    depth: Option<Real>,
}

impl Face {
    fn of<const D: usize>(d: &Vector<D>, n: &Vector<D>, spacing: Real, corner: bool) -> Self {
        let s = d.dot(n);
        let half = 0.5 * spacing;
        let beside = ((d - n * s).norm() - half).max(0.0);
        let gap = (CLEARANCE - 0.5) * spacing;
        let reach = beside < gap && !(corner && beside > 0.0 && s < half);
        Face {
            distance_squared: (s - half).powi(2) + beside * beside,
            in_front: s > 0.0,
            depth: reach.then(|| s - half - (gap * gap - beside * beside).sqrt()),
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
            fitted_clearance: crate::particles::fitted::FITTED_FLUID_CLEARANCE,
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
        assert_eq!(
            enforce_non_penetration(&mut p, &list, DX, None, &mut Vec::new()),
            0
        );
        assert_eq!(p.position, before);
    }

    /// A particle closer than `0.25 Δx` to a face is put back `0.75 Δx` in front of the wall
    /// layer along the face's normal and loses its velocity into the wall; one that came to the
    /// convex corner along the diagonal (0.72 Δx from the corner particle, 0.013 Δx from the
    /// corner itself) is put back along one of the corner's faces, `0.25 Δx` from the corner.
    #[test]
    fn a_particle_too_close_to_a_face_is_put_back() {
        let (mut p, list) = step();
        let side = fluid_at(&p, Vector::<2>::new(0.35, 0.15));
        p.position[side] = Vector::<2>::new(0.31, 0.15);
        p.velocity[side] = Vector::<2>::new(-0.2, 0.1);
        let diagonal = fluid_at(&p, Vector::<2>::new(0.35, 0.35));
        let inward = Vector::<2>::new(1.0, 1.0).normalize();
        let start = Vector::<2>::new(0.25, 0.25) + inward * (0.72 * DX);
        p.position[diagonal] = start;
        assert_eq!(
            enforce_non_penetration(&mut p, &list, DX, None, &mut Vec::new()),
            2
        );
        assert!((p.position[side] - Vector::<2>::new(0.325, 0.15)).norm() < 1e-12);
        assert!((p.velocity[side] - Vector::<2>::new(0.0, 0.1)).norm() < 1e-12);
        let moved = p.position[diagonal] - start;
        let along_a_face = moved.x.abs() < 1e-12 || moved.y.abs() < 1e-12;
        assert!(along_a_face && moved.min() >= 0.0, "{moved:?}");
        let from_corner = (p.position[diagonal] - Vector::<2>::new(0.3, 0.3)).norm();
        assert!((from_corner - 0.25 * DX).abs() < 1e-12, "{from_corner}");
    }

    /// Relaxed (eq. 5.4b, `τ` = 0.01 s), in still water: a particle on the lattice beside the
    /// step's side face, `0.25 Δx` = 0.025 m from the clearance, approaching at 5 m/s alone (it
    /// would cross within `τ`) is slowed to `d/τ` = 2.5 m/s and keeps its speed along the face;
    /// approaching at 1 m/s (0.01 m within `τ`) or leaving, it keeps its velocity; nothing is
    /// moved or counted. Stopped, the fast one is left alone until it reaches the clearance. When
    /// all the water approaches the face at 5 m/s, the velocity is the flow's, not the
    /// particle's own, and it is left to the pressure.
    #[test]
    fn a_particles_own_fast_approach_to_a_face_is_slowed_over_the_relaxation_time() {
        let beside = Vector::<2>::new(0.35, 0.15);
        let relaxed = |u: Vector<2>| {
            let (mut p, list) = step();
            let i = fluid_at(&p, beside);
            p.velocity[i] = u;
            let (position, velocity) = (p.position.clone(), p.velocity.clone());
            assert_eq!(
                enforce_non_penetration(&mut p, &list, DX, None, &mut Vec::new()),
                0
            );
            assert_eq!((&p.position, &p.velocity), (&position, &velocity));
            let n = enforce_non_penetration(&mut p, &list, DX, Some(0.01), &mut Vec::new());
            assert_eq!((n, &p.position), (0, &position));
            for j in (0..p.len()).filter(|&j| j != i) {
                assert_eq!(p.velocity[j], velocity[j], "particle {j}");
            }
            p.velocity[i]
        };
        let fast = relaxed(Vector::<2>::new(-5.0, 0.3));
        assert!(
            (fast - Vector::<2>::new(-2.5, 0.3)).norm() < 1e-12,
            "{fast:?}"
        );
        for u in [Vector::<2>::new(-1.0, 0.3), Vector::<2>::new(5.0, 0.3)] {
            assert_eq!(relaxed(u), u);
        }
        let (mut p, list) = step();
        let flow = Vector::<2>::new(-5.0, 0.0);
        p.fluid().for_each(|j| p.velocity[j] = flow);
        enforce_non_penetration(&mut p, &list, DX, Some(0.01), &mut Vec::new());
        assert_eq!(p.velocity[fluid_at(&p, beside)], flow);
    }

    /// A particle passing over the convex corner, `0.33 Δx` above the top face and `0.725 Δx`
    /// in from the side face's line (the spike of record 0045 at the fixed box's lower corner,
    /// mirrored): it is clear of the top face by more than the clearance, and it is left alone.
    /// The corner's chamfer reached it (`ℓ` = 0.246 Δx < γ, behind the chamfer's plane) and put
    /// it back by 0.12 Δx along the diagonal in one step.
    #[test]
    fn a_particle_passing_a_convex_corner_is_not_moved() {
        let (mut p, list) = step();
        let i = fluid_at(&p, Vector::<2>::new(0.35, 0.35));
        let passing = Vector::<2>::new(0.2275, 0.333);
        p.position[i] = passing;
        assert_eq!(
            enforce_non_penetration(&mut p, &list, DX, None, &mut Vec::new()),
            0
        );
        assert_eq!(p.position[i], passing);
        let chamfer = Face::of(
            &(passing - Vector::<2>::new(0.25, 0.25)),
            &Vector::<2>::new(1.0, 1.0).normalize(),
            DX,
            false,
        );
        assert!(chamfer.depth.unwrap() < -0.1 * DX, "{:?}", chamfer.depth);
    }

    /// A particle that slipped into the step just below the convex corner, where the side face's
    /// regular patch ends (0.27 Δx beyond its end, out of its reach): the corner particle's side
    /// face lies straight in front of it and puts it back, out of the step, to the clearance of
    /// that face.
    #[test]
    fn a_particle_inside_a_convex_corner_is_put_back() {
        let (mut p, list) = step();
        let i = fluid_at(&p, Vector::<2>::new(0.35, 0.25));
        let inside = Vector::<2>::new(0.29975, 0.227);
        p.position[i] = inside;
        assert_eq!(
            enforce_non_penetration(&mut p, &list, DX, None, &mut Vec::new()),
            1
        );
        let r = p.position[i];
        assert!((r - Vector::<2>::new(0.325, 0.227)).norm() < 1e-12, "{r:?}");
    }
}
