//! Wall conditions on the fluid particles: the kinematic wall condition on positions and the
//! pair collision model (docs/theory.md §5). The motion of the walls is in [`crate::bodies`].

use crate::math::{Real, Vector};
use crate::neighbors::NeighborList;
use crate::particles::Particles;
use rayon::prelude::*;

/// Closest approach of a fluid particle centre to a wall particle along its normal, in units of
/// Δx (the wall face itself is at ½).
const CLEARANCE: Real = 0.75;

/// Kinematic wall condition on positions (after stages S8–S9, docs/theory.md §5.4): a fluid
/// particle whose centre comes closer than `CLEARANCE Δx` to its nearest wall face `w` along
/// `n_w` (0.25 Δx in front of the face) is put back on that plane, and the part of its
/// velocity relative to the wall that points into the wall, `min(0, (u − U)·n_w)`, is removed
/// (`u·n = U·n`).
///
/// The nearest face, not the nearest wall particle: on a lattice staircase (a tilted polygon
/// edge) a fluid particle has two wall particles at exactly Δx, the one straight behind it and a
/// sideways one whose normal plane passes almost through it. Choosing the sideways one threw the
/// particle 0.65 Δx off the lattice every step in still water (`face_distance_squared`).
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
            let nearest = js
                .iter()
                .map(|&j| j as usize)
                .filter(|j| walls.contains(j))
                .map(|w| {
                    (
                        face_distance_squared(&(*r - boundary_pos[w]), &normal[w], spacing),
                        w,
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((_, w)) = nearest else { return 0 };
            let n = normal[w];
            let depth = (*r - boundary_pos[w]).dot(&n) - CLEARANCE * spacing;
            if depth >= 0.0 {
                return 0;
            }
            *r -= n * depth;
            let un = (*u - boundary_vel[w]).dot(&n);
            if un < 0.0 {
                *u -= n * un;
            }
            1
        })
        .sum()
}

/// Squared distance [m²] from a point at `d = r − r_w` [m] to the face of wall particle `w`: the
/// patch of half-width `Δx/2` centred `Δx/2` in front of `r_w` along its unit normal `n`,
/// `(s − Δx/2)² + max(0, |d − s n| − Δx/2)²` with `s = d·n`.
fn face_distance_squared<const D: usize>(d: &Vector<D>, n: &Vector<D>, spacing: Real) -> Real {
    let s = d.dot(n);
    let lateral = (d - n * s).norm();
    let half = 0.5 * spacing;
    (s - half).powi(2) + (lateral - half).max(0.0).powi(2)
}

/// Collision model for close fluid particle pairs (the `collision` key of the case).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Collision {
    /// No collision model.
    None,
    /// Lee et al. (2011) collision model (eq. 5.5).
    Pairwise {
        /// Collision distance as a fraction of Δx [-] (0.5).
        distance: Real,
        /// Restitution coefficient [-] (0.2).
        restitution: Real,
    },
}

impl Default for Collision {
    fn default() -> Self {
        Collision::Pairwise {
            distance: 0.5,
            restitution: 0.2,
        }
    }
}

/// Collision model for fluid particle pairs (docs/theory.md eq. 5.5; after Lee, Park, Kim,
/// Jeong & Kim 2011, *Comput. Methods Appl. Mech. Eng.* 200:1113–1125): two fluid particles
/// closer than `distance Δx` are pushed apart symmetrically to that distance and their
/// approaching normal velocity `v_n = (u_i − u_j)·n_ij < 0` is changed by `−(1 + e) v_n / 2`
/// each. The correction of particle `i` is gathered from a snapshot of the fluid's positions and
/// velocities (`scratch`, any content on entry), so the result does not depend on the order or
/// the thread count, and pairs act symmetrically (momentum is conserved). Returns the number of
/// particles corrected.
///
/// Without it, pairs of particles that drift onto each other in the fast, thin dam-break front
/// (no longer repelled: the cubic B-spline gradient vanishes at `r → 0`) set off blow-ups.
pub fn separate_close_pairs<const D: usize>(
    model: &Collision,
    particles: &mut Particles<D>,
    list: &NeighborList<D>,
    spacing: Real,
    scratch: (&mut Vec<Vector<D>>, &mut Vec<Vector<D>>),
) -> usize {
    let Collision::Pairwise {
        distance,
        restitution,
    } = *model
    else {
        return 0;
    };
    let fluid = particles.fluid();
    let f0 = fluid.start;
    let (pos0, vel0) = scratch;
    pos0.clear();
    pos0.extend_from_slice(&particles.position[fluid.clone()]);
    vel0.clear();
    vel0.extend_from_slice(&particles.velocity[fluid.clone()]);
    let (pos0, vel0) = (&*pos0, &*vel0);
    let dmin = distance * spacing;
    particles.position[fluid.clone()]
        .par_iter_mut()
        .zip(particles.velocity[fluid.clone()].par_iter_mut())
        .enumerate()
        .map(|(k, (r, u))| {
            let i = f0 + k;
            let js = list.row(i).js();
            let mut dr = Vector::<D>::zeros();
            let mut du = Vector::<D>::zeros();
            for &j in js {
                let j = j as usize;
                if !fluid.contains(&j) {
                    continue;
                }
                let r_ij = pos0[k] - pos0[j - f0];
                let dist = r_ij.norm();
                if dist >= dmin || dist == 0.0 {
                    continue;
                }
                let n = r_ij / dist;
                dr += n * (0.5 * (dmin - dist));
                let vn = (vel0[k] - vel0[j - f0]).dot(&n);
                if vn < 0.0 {
                    du -= n * (0.5 * (1.0 + restitution) * vn);
                }
            }
            *r += dr;
            *u += du;
            usize::from(dr != Vector::<D>::zeros())
        })
        .sum()
}
