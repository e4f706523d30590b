//! Boundary kinematics (stage S1): places wall and dummy particles at `t^{n+1}` with their
//! velocity `U` and acceleration `U̇`, which enter the no-penetration condition (through `u = U`
//! in the divergence and viscous sums) and the Neumann pressure condition
//! `n·∇P = ρ (n·g − n·U̇)` (docs/theory.md §5).

use crate::math::Real;
use crate::neighbors::NeighborList;
use crate::particles::Particles;
use rayon::prelude::*;

/// Prescribed motion of the boundary particles.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum BoundaryMotion {
    /// Fixed walls: `U = U̇ = 0` at all times.
    #[default]
    Fixed,
}

impl BoundaryMotion {
    /// Sets the predicted positions, velocities and accelerations of every boundary particle for
    /// the time `t_next` [s]. For fixed walls the pose is unchanged and `U = U̇ = 0`.
    pub fn place<const D: usize>(&self, _t_next: Real, particles: &mut Particles<D>) {
        match self {
            BoundaryMotion::Fixed => {
                let b = particles.boundary();
                let (pos, star) = (
                    &particles.position[b.clone()],
                    &mut particles.position_star[b.clone()],
                );
                star.copy_from_slice(pos);
                let (vel, vstar) = (
                    &particles.velocity[b.clone()],
                    &mut particles.velocity_star[b],
                );
                vstar.copy_from_slice(vel);
            }
        }
    }
}

/// Closest approach of a fluid particle centre to a wall particle along its normal, in units of
/// Δx (the wall face itself is at ½).
const CLEARANCE: Real = 0.75;

/// Kinematic wall condition on positions (after stages S8–S9, docs/theory.md §5.4): a fluid
/// particle whose centre comes closer than `CLEARANCE Δx` to its nearest wall particle `w` along
/// `n_w` (0.25 Δx in front of the wall face) is put back on that plane, and the part of its
/// velocity relative to the wall that points into the wall, `min(0, (u − U)·n_w)`, is removed
/// (`u·n = U·n`).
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
            let (js, _) = list.row(f0 + k);
            let nearest = js
                .iter()
                .map(|&j| j as usize)
                .filter(|j| walls.contains(j))
                .map(|w| ((*r - boundary_pos[w]).norm_squared(), w))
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
