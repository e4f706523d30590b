//! The boundary conditions at walls, one place for each: the wall rows of the PPE
//! ([`wall_rows`]: the wall model [`WallCondition`] and the row forms it uses), the kinematic
//! wall condition on positions ([`enforce_non_penetration`], and how an approach ends,
//! [`WallApproach`]), the pair collision model
//! ([`separate_close_pairs`]) and which boundary particles count as occupied space for the
//! shifting ([`occupies`]) (docs/theory.md §5, §6.3). The wall and dummy particles are laid by
//! [`crate::particles::lattice`] and [`crate::particles::solids`], and the walls move with their
//! rigid body ([`crate::bodies`]).

mod collision;
mod kinematic;
pub mod wall_rows;

pub use collision::{separate_close_pairs, Collision, CollisionSnapshot};
pub use kinematic::{enforce_non_penetration, WallApproach};
pub use wall_rows::{Extrapolation, WallCondition};

use crate::particles::{ParticleKind, Particles};

/// Whether particle `i` counts as occupied space for the shifting's concentration (stage S9):
/// every fluid particle, a wall particle unless it is flagged free-surface (a wall at or above
/// the waterline), and a dummy particle when its wall partner counts.
pub fn occupies<const D: usize>(particles: &Particles<D>, i: usize) -> bool {
    match particles.kind(i) {
        ParticleKind::Fluid => true,
        ParticleKind::Wall => !particles.free_surface[i],
        ParticleKind::Dummy => !particles.free_surface[particles.wall_partner[i] as usize],
    }
}
