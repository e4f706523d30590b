//! The reusable per-step buffers of a simulation.

use crate::boundary::CollisionSnapshot;
use crate::fluid::shifting::ShiftScratch;
use crate::math::{Real, Vector};
use crate::particles::ReorderScratch;
use crate::pressure::assemble::Assembly;
use crate::pressure::solve::Solver;

/// Reusable per-step buffers: after the first step, `step` allocates nothing.
#[derive(Debug, Default)]
pub(super) struct Scratch<const D: usize> {
    /// The viscous term of S2 (fluid), read again by S7's energy ledger.
    pub(super) viscous: Vec<Vector<D>>,
    /// `∇·u*` of S4, turned into the PPE source `b` in place.
    pub(super) source: Vec<Real>,
    /// The pressure gradient of S7 (fluid); after S8 the fluid's velocities copied by the
    /// collision model and by the relaxed wall approach (eq. 5.4b).
    pub(super) gradient: Vec<Vector<D>>,
    pub(super) assembly: Assembly,
    pub(super) solver: Solver,
    pub(super) order: Vec<u32>,
    pub(super) reorder: ReorderScratch,
    pub(super) shift: ShiftScratch<D>,
    pub(super) occupies: Vec<bool>,
    pub(super) eddy: Vec<Real>,
}

impl<const D: usize> Scratch<D> {
    /// Storage for the collision model's snapshot of the fluid (after S9): the buffers of the
    /// viscous term and the pressure gradient, free once S8 has used them. Sharing them keeps
    /// two fluid-sized vectors (32 B a fluid particle in 2D) off the memory budget.
    pub(super) fn collision_snapshot(&mut self) -> CollisionSnapshot<'_, D> {
        CollisionSnapshot {
            position: &mut self.viscous,
            velocity: &mut self.gradient,
        }
    }
}
