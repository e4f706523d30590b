//! Boundary kinematics (stage S1): places wall and dummy particles at `t^{n+1}` with their
//! velocity `U` and acceleration `U̇`, which enter the no-penetration condition (through `u = U`
//! in the divergence and viscous sums) and the Neumann pressure condition
//! `n·∇P = ρ (n·g − n·U̇)` (docs/theory.md §5).

use crate::math::Real;
use crate::particles::Particles;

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
                let (pos, star) = (&particles.position[b.clone()], &mut particles.position_star[b.clone()]);
                star.copy_from_slice(pos);
                let (vel, vstar) = (&particles.velocity[b.clone()], &mut particles.velocity_star[b]);
                vstar.copy_from_slice(vel);
            }
        }
    }
}
