//! The particle store: struct of arrays, kinds and their index ranges, fluid re-ordering
//! and removal.

use super::surface::SurfaceMoments;
use crate::math::{Real, Vector};
use std::ops::Range;

/// What a particle is (docs/theory.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParticleKind {
    /// Fluid particle: carries the flow, PPE unknown unless on the free surface.
    Fluid,
    /// Wall particle on the solid boundary: PPE unknown with the Neumann wall condition.
    Wall,
    /// Dummy particle behind the wall: completes the kernel support; its pressure is the
    /// hydrostatic extrapolation from its wall partner.
    Dummy,
}

impl ParticleKind {
    /// Integer code written to output files (0 fluid, 1 wall, 2 dummy).
    pub fn code(self) -> i32 {
        match self {
            ParticleKind::Fluid => 0,
            ParticleKind::Wall => 1,
            ParticleKind::Dummy => 2,
        }
    }
}

/// Marker stored in [`Particles::wall_partner`] for particles that have no wall partner.
pub const NO_PARTNER: u32 = u32::MAX;

/// Struct-of-arrays particle store in `D` dimensions.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Particles<const D: usize> {
    /// Particle mass `m = ρ0 Δx^D` [kg m^(3−D)], equal for every kind.
    pub mass: Real,
    /// Stable particle identity (index at creation), kept through re-ordering.
    pub id: Vec<u64>,
    /// Position `r^n` \[m\].
    pub position: Vec<Vector<D>>,
    /// Velocity `u^n` [m s⁻¹]; for boundary particles the solid velocity `U`.
    pub velocity: Vec<Vector<D>>,
    /// Predicted position `r*` \[m\] (boundary: position at `t^{n+1}`).
    pub position_star: Vec<Vector<D>>,
    /// Predicted velocity `u*` [m s⁻¹].
    pub velocity_star: Vec<Vector<D>>,
    /// Solid acceleration `U̇` of each boundary particle [m s⁻²], indexed over `boundary()`
    /// (a fluid particle has none: 16 bytes a fluid particle saved, issue 5).
    pub acceleration: Vec<Vector<D>>,
    /// Unit wall normal pointing into the fluid [-] of each boundary particle, indexed over
    /// `boundary()` (zero for dummies).
    pub normal: Vec<Vector<D>>,
    /// For a dummy particle, the index of the wall particle on its normal line; otherwise [`NO_PARTNER`].
    pub wall_partner: Vec<u32>,
    /// Pressure `P` \[Pa\].
    pub pressure: Vec<Real>,
    /// Summation density at the predicted positions `ρ*` [kg m⁻³].
    pub density: Vec<Real>,
    /// Free-surface flag (fluid only), set every step (docs/theory.md §4).
    pub free_surface: Vec<bool>,
    /// Surface element `ΔA_w` of each wall particle [m^(D−1)]: the wall area it stands for, so
    /// that `ΔA_w n_w` is its share of the surface (Δx on a flat face, √2 Δx at a lattice corner
    /// in 2D). Indexed by wall particle (`walls()` range).
    pub area: Vec<Real>,
    /// The surface pieces behind `ΔA_w n_w` as moments about each wall particle, for the body
    /// loads, in the pose the particles were built in (unlike `normal`, not turned with the
    /// body: the loads turn them). Indexed by wall particle.
    pub surface: Vec<SurfaceMoments<D>>,
    /// Rigid body each boundary particle belongs to (0: the tank), indexed over `boundary()`.
    pub body: Vec<u16>,
    n_wall: usize,
    n_dummy: usize,
}

/// One particle to add to a [`Particles`] store.
#[derive(Clone, Copy, Debug)]
pub struct NewParticle<const D: usize> {
    /// Kind of particle.
    pub kind: ParticleKind,
    /// Position \[m\].
    pub position: Vector<D>,
    /// Velocity [m s⁻¹].
    pub velocity: Vector<D>,
    /// Wall normal into the fluid (walls only) [-].
    pub normal: Vector<D>,
    /// Index (within the wall list passed to [`Particles::new`]) of the dummy's wall partner.
    pub wall_partner: u32,
    /// Surface element of a wall particle [m^(D−1)] (0 for other kinds).
    pub area: Real,
    /// Its surface pieces as moments about it (zero for other kinds).
    pub surface: SurfaceMoments<D>,
    /// Rigid body of a boundary particle (0: the tank; ignored for fluid).
    pub body: u16,
}

impl<const D: usize> Particles<D> {
    /// Builds the store from walls, dummies and fluid, in that order. Dummy `wall_partner`
    /// values index the `walls` slice, which is placed first, so they stay valid.
    pub fn new(
        mass: Real,
        walls: &[NewParticle<D>],
        dummies: &[NewParticle<D>],
        fluid: &[NewParticle<D>],
    ) -> Self {
        let all: Vec<&NewParticle<D>> = walls.iter().chain(dummies).chain(fluid).collect();
        let n = all.len();
        Self {
            mass,
            id: (0..n as u64).collect(),
            position: all.iter().map(|p| p.position).collect(),
            velocity: all.iter().map(|p| p.velocity).collect(),
            position_star: all.iter().map(|p| p.position).collect(),
            velocity_star: all.iter().map(|p| p.velocity).collect(),
            acceleration: vec![Vector::<D>::zeros(); walls.len() + dummies.len()],
            normal: walls.iter().chain(dummies).map(|p| p.normal).collect(),
            wall_partner: all
                .iter()
                .map(|p| match p.kind {
                    ParticleKind::Dummy => p.wall_partner,
                    _ => NO_PARTNER,
                })
                .collect(),
            pressure: vec![0.0; n],
            density: vec![0.0; n],
            free_surface: vec![false; n],
            area: walls.iter().map(|w| w.area).collect(),
            surface: walls.iter().map(|w| w.surface).collect(),
            body: walls.iter().chain(dummies).map(|p| p.body).collect(),
            n_wall: walls.len(),
            n_dummy: dummies.len(),
        }
    }

    /// Total number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether the store is empty.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Index range of wall particles.
    pub fn walls(&self) -> Range<usize> {
        0..self.n_wall
    }

    /// Index range of dummy particles.
    pub fn dummies(&self) -> Range<usize> {
        self.n_wall..self.n_wall + self.n_dummy
    }

    /// Index range of boundary (wall and dummy) particles.
    pub fn boundary(&self) -> Range<usize> {
        0..self.n_wall + self.n_dummy
    }

    /// Index range of fluid particles.
    pub fn fluid(&self) -> Range<usize> {
        self.n_wall + self.n_dummy..self.len()
    }

    /// Kind of particle `i`.
    pub fn kind(&self, i: usize) -> ParticleKind {
        if i < self.n_wall {
            ParticleKind::Wall
        } else if i < self.n_wall + self.n_dummy {
            ParticleKind::Dummy
        } else {
            ParticleKind::Fluid
        }
    }

    /// Number of fluid particles flagged as free surface.
    pub fn n_free_surface(&self) -> usize {
        self.free_surface[self.fluid()]
            .iter()
            .filter(|&&s| s)
            .count()
    }

    /// Re-orders the fluid range: the fluid particle now at fluid-local index `k` moves from
    /// fluid-local index `order[k]`. `scratch` is reused between calls (no allocation once warm).
    pub fn reorder_fluid(&mut self, order: &[u32], scratch: &mut ReorderScratch) {
        let f = self.fluid();
        debug_assert_eq!(order.len(), f.len());
        let done = &mut scratch.done;
        permute(&mut self.position[f.clone()], order, done);
        permute(&mut self.velocity[f.clone()], order, done);
        permute(&mut self.position_star[f.clone()], order, done);
        permute(&mut self.velocity_star[f.clone()], order, done);
        permute(&mut self.pressure[f.clone()], order, done);
        permute(&mut self.density[f.clone()], order, done);
        permute(&mut self.free_surface[f.clone()], order, done);
        permute(&mut self.id[f], order, done);
    }
}

impl<const D: usize> Particles<D> {
    /// Removes the fluid particles whose position satisfies `remove`, keeping the order of the rest
    /// (ids stay with their particles). Returns how many were removed. Allocation-free; a rare
    /// event (particles spilling out of the domain), so it runs serially.
    pub fn remove_fluid<F: Fn(&Vector<D>) -> bool>(&mut self, remove: F) -> usize {
        let f = self.fluid();
        let mut kept = f.start;
        for i in f.clone() {
            if remove(&self.position[i]) {
                continue;
            }
            self.id[kept] = self.id[i];
            self.position[kept] = self.position[i];
            self.velocity[kept] = self.velocity[i];
            self.position_star[kept] = self.position_star[i];
            self.velocity_star[kept] = self.velocity_star[i];
            self.wall_partner[kept] = self.wall_partner[i];
            self.pressure[kept] = self.pressure[i];
            self.density[kept] = self.density[i];
            self.free_surface[kept] = self.free_surface[i];
            kept += 1;
        }
        let removed = f.end - kept;
        self.id.truncate(kept);
        self.position.truncate(kept);
        self.velocity.truncate(kept);
        self.position_star.truncate(kept);
        self.velocity_star.truncate(kept);
        self.wall_partner.truncate(kept);
        self.pressure.truncate(kept);
        self.density.truncate(kept);
        self.free_surface.truncate(kept);
        removed
    }
}

/// Reusable buffer for [`Particles::reorder_fluid`]: which places a permutation has filled.
#[derive(Clone, Debug, Default)]
pub struct ReorderScratch {
    done: Vec<bool>,
}

/// `values[k] ← values[order[k]]` for every `k`, in place: one cycle of the permutation after
/// another, with one value held aside per cycle. A copy of each field (33 bytes a fluid
/// particle over all fields) was the buffer that raised the peak memory at the first re-ordering
/// (1.05 MB at step 50 of the peer dam break at Δx = 0.01 m); `done` takes one byte.
fn permute<T: Copy>(values: &mut [T], order: &[u32], done: &mut Vec<bool>) {
    done.clear();
    done.resize(values.len(), false);
    for start in 0..values.len() {
        if done[start] {
            continue;
        }
        let first = values[start];
        let mut k = start;
        loop {
            done[k] = true;
            let from = order[k] as usize;
            if from == start {
                values[k] = first;
                break;
            }
            values[k] = values[from];
            k = from;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::testing::Lcg;

    /// The in-place permutation gives the gather `values[k] = old[order[k]]` on random
    /// permutations (Fisher–Yates) of several cycle structures, the identity and a single swap.
    #[test]
    fn permute_in_place_is_the_gather() {
        let mut rng = Lcg(7);
        let mut done = Vec::new();
        for n in [0, 1, 2, 5, 64, 1000] {
            let mut orders = vec![(0..n as u32).collect::<Vec<u32>>()];
            if n >= 2 {
                let mut swap: Vec<u32> = (0..n as u32).collect();
                swap.swap(0, n - 1);
                orders.push(swap);
            }
            for _ in 0..3 {
                let mut order: Vec<u32> = (0..n as u32).collect();
                for k in (1..n).rev() {
                    order.swap(k, rng.below(k + 1));
                }
                orders.push(order);
            }
            for order in orders {
                let old: Vec<u64> = (0..n as u64).map(|v| 1000 + 3 * v).collect();
                let mut values = old.clone();
                permute(&mut values, &order, &mut done);
                let gathered: Vec<u64> = order.iter().map(|&k| old[k as usize]).collect();
                assert_eq!(values, gathered, "n = {n}, order {order:?}");
            }
        }
    }
}
