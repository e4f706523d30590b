//! The state a run continues from: what [`Simulation::checkpoint`] takes and
//! [`Simulation::restore`] puts back (docs/theory.md §7.7).
//!
//! A simulation's next steps depend on its scene (which the restarted run builds again from
//! the same case) and on this state: the particles of every kind in their current order, the
//! time and step count, the force limit of the next Δt, the energy ledger, each body's
//! dynamic state, and two things derived from earlier steps: the AMG hierarchy of the PPE
//! solver (kept over several solves) and the cell grid the next fluid re-sort reads. A
//! checkpoint is taken only where neither is needed again: after a step that the next one
//! follows with a re-sort, which drops the hierarchy, and with the re-sort's cell order saved.
//! The neighbour list is searched again at the start of every step, so nothing else of an
//! earlier step is read; a restored run then repeats the uninterrupted one bit for bit.

use super::Simulation;
use crate::bodies::BodyState;
use crate::math::Real;
use crate::particles::Particles;
use crate::simulation::energy::EnergyLedger;

/// A simulation's state at the end of a step (see the module documentation). Serialisable;
/// the file format is the caller's.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint<const D: usize> {
    /// Simulated time \[s\].
    pub time: Real,
    /// Steps taken.
    pub steps: usize,
    force_bound: Real,
    energy: EnergyLedger,
    particles: Particles<D>,
    bodies: Vec<BodyState<D>>,
    /// The fluid order the next step's re-sort applies (empty when the next step does not
    /// re-sort).
    fluid_order: Vec<u32>,
}

/// Why a checkpoint does not fit a simulation.
#[derive(Debug, thiserror::Error)]
#[error("the checkpoint does not fit this case: {0}")]
pub struct RestoreError(String);

impl<const D: usize> Simulation<D> {
    /// Whether the state after the last step can be checkpointed: at the start, where the
    /// next step re-sorts the fluid (every `reorder_interval` steps), or at any step when
    /// re-sorting is off.
    pub fn at_restart_point(&self) -> bool {
        let every = self.params.reorder_interval;
        every == 0 || self.steps % every == 0
    }

    /// The state after the last step, or `None` away from a restart point
    /// ([`Simulation::at_restart_point`]). With re-sorting off (`reorder_interval = 0`) there
    /// is no step that drops the AMG hierarchy anyway, so this drops it: the run goes on as
    /// its restart will, at the cost of one hierarchy setup.
    pub fn checkpoint(&mut self) -> Option<Checkpoint<D>> {
        if !self.at_restart_point() {
            return None;
        }
        let mut fluid_order = Vec::new();
        if self.params.reorder_interval == 0 {
            self.scratch.solver.invalidate_preconditioner();
        } else if self.steps > 0 {
            self.neighbors
                .cell_order(self.particles.fluid(), &mut fluid_order);
        }
        Some(Checkpoint {
            time: self.time,
            steps: self.steps,
            force_bound: self.force_bound,
            energy: self.energy,
            particles: self.particles.clone(),
            bodies: self.bodies.dynamic_states(),
            fluid_order,
        })
    }

    /// Continues from `checkpoint`, taken from a simulation of the same scene: its next step
    /// is the one the checkpointed simulation took next. Errors, changing nothing, when the
    /// boundary particles, the particle mass or the bodies differ from this simulation's.
    pub fn restore(&mut self, checkpoint: Checkpoint<D>) -> Result<(), RestoreError> {
        let (saved, here) = (&checkpoint.particles, &self.particles);
        if saved.walls() != here.walls() || saved.boundary() != here.boundary() {
            return Err(RestoreError(format!(
                "{} wall and {} dummy particles saved, the case has {} and {}",
                saved.walls().len(),
                saved.boundary().len() - saved.walls().len(),
                here.walls().len(),
                here.boundary().len() - here.walls().len()
            )));
        }
        if saved.mass.to_bits() != here.mass.to_bits() {
            return Err(RestoreError(format!(
                "particle mass {} saved, the case has {}",
                saved.mass, here.mass
            )));
        }
        if checkpoint.fluid_order.len() != saved.fluid().len() && !checkpoint.fluid_order.is_empty()
        {
            return Err(RestoreError(format!(
                "a re-sort order of {} particles saved with {} fluid particles",
                checkpoint.fluid_order.len(),
                saved.fluid().len()
            )));
        }
        self.bodies
            .restore_dynamic_states(&checkpoint.bodies)
            .map_err(RestoreError)?;
        self.time = checkpoint.time;
        self.steps = checkpoint.steps;
        self.force_bound = checkpoint.force_bound;
        self.energy = checkpoint.energy;
        self.particles = checkpoint.particles;
        self.restored_order =
            (!checkpoint.fluid_order.is_empty()).then_some(checkpoint.fluid_order);
        self.scratch.solver.invalidate_preconditioner();
        self.refresh_neighbors();
        Ok(())
    }
}
