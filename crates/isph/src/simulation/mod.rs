//! The simulation state and one projection step (Shao & Lo 2003; docs/theory.md §7).

mod checkpoint;
mod diagnosis;
pub mod energy;
mod method;
mod packing;
mod params;
mod report;
mod scratch;
mod stages;
pub mod timing;

use crate::bodies::{Bodies, RigidBody};
use crate::math::{sum_by, Real};
use crate::neighbors::NeighborList;
use crate::particles::Particles;
use crate::simulation::energy::EnergyLedger;
use crate::simulation::timing::{Stage, StageTimes};
use crate::sph::kernel::Kernel;
pub use checkpoint::{Checkpoint, RestoreError};
pub use diagnosis::Suspect;
pub use method::{Method, OperatorDensity, Stabilization, DEFAULT_MOMENT_GUARD};
pub use packing::{PackReport, Packing, DEFAULT_PACKING_COEFFICIENT};
pub use params::{FailurePolicy, Params, DEFAULT_REORDER_INTERVAL};
pub use report::{StepError, StepReport, BLOW_UP_SPEED_RATIO};
use scratch::Scratch;
use stages::PressureStages;
use std::time::Instant;

/// The neighbour-search skin in units of `C_CFL h`. The list is searched at `r^n` and evaluated
/// at `r*` and `r^{n+1}`; a particle moves about `C_CFL h` in a step, so the half skin,
/// `1.25 C_CFL h`, leaves a quarter for `u*` and `u^{n+1}` being faster than the `u^n` that set
/// the step. A particle that moves further anyway makes the list search again
/// ([`NeighborList::evaluate`]). Skin `0.25 h` at the default `C_CFL = 0.1` (it was `0.5 h` at any
/// `C_CFL`): the peer dam break at Δx = 0.01 m stores 19 instead of 25 pairs a particle, and at
/// 0.02 m no search was repeated in its 0.5 s (docs/theory.md §1).
const SKIN_PER_CFL: Real = 2.5;

/// A running simulation: parameters, particles and the reusable work space.
pub struct Simulation<const D: usize> {
    /// Parameters.
    pub params: Params<D>,
    /// Kernel.
    pub kernel: Kernel<D>,
    /// Particles.
    pub particles: Particles<D>,
    /// Neighbour list of the last step (pairs found at `r^n`, geometry at `r*`).
    pub neighbors: NeighborList<D>,
    /// Rigid bodies (tank, paddles, structures, floating bodies) and their motion.
    pub bodies: Bodies<D>,
    /// Simulated time \[s\].
    pub time: Real,
    /// Steps taken.
    pub steps: usize,
    /// Where the fluid's mechanical energy went, summed over the steps (docs/theory.md §7.6).
    pub energy: EnergyLedger,
    /// What the packing before the first step did (`None`: not packed).
    pub packed: Option<PackReport>,
    /// Largest `|g + ν∇²u|` of the last prediction (S2) [m s⁻²], the force limit of the next
    /// step's Δt (S0); `|g|` before the first step.
    force_bound: Real,
    /// The cell order of the fluid the next re-sort applies, when restored from a checkpoint
    /// (the grid it would otherwise be read from belongs to a step before the restart).
    restored_order: Option<Vec<u32>>,
    scratch: Scratch<D>,
    stage_times: StageTimes,
}

impl<const D: usize> Simulation<D> {
    /// A simulation at `t = 0` over `particles` (from [`crate::particles::lattice::build`]).
    pub fn new(params: Params<D>, particles: Particles<D>) -> Self {
        let kernel = Kernel::new(params.smoothing_length);
        let bodies = Bodies::new(&particles, Vec::new());
        let mut sim = Self {
            force_bound: params.gravity.norm(),
            params,
            kernel,
            particles,
            neighbors: NeighborList::default(),
            bodies,
            time: 0.0,
            steps: 0,
            energy: EnergyLedger::default(),
            packed: None,
            restored_order: None,
            scratch: Scratch::default(),
            stage_times: StageTimes::default(),
        };
        sim.refresh_neighbors();
        sim
    }

    /// Search radius `2h + skin` [m].
    fn search_radius(&self) -> Real {
        self.kernel.support()
            + SKIN_PER_CFL * self.params.time_step.cfl * self.kernel.smoothing_length()
    }

    fn refresh_neighbors(&mut self) {
        let radius = self.search_radius();
        self.neighbors
            .build(&self.kernel, &self.particles.position, radius);
    }

    /// One projection step (Shao & Lo 2003, Zhang et al. 2018; docs/theory.md §7), stages S0–S11.
    pub fn step(&mut self) -> Result<StepReport, StepError> {
        let dt_choice = self.timed(Stage::TimeStep, |s| s.select_time_step())?; // S0
        let dt = dt_choice.dt;
        let t_next = self.time + dt;
        self.timed(Stage::Bodies, |s| {
            s.bodies.place(t_next, dt, &mut s.particles)
        }); // S1
        self.timed(Stage::NeighborSearch, Self::update_neighbors);
        self.force_bound = self.timed(Stage::Predict, |s| s.predict(dt)); // S2
        self.timed(Stage::PairsDensitySurface, Self::evaluate_pairs); // S3
        let max_divergence = self.timed(Stage::Source, |s| s.evaluate_source(dt)); // S4
        self.scratch.assembly.keep_last_pressure(
            self.params.method.surface_pressure,
            &self.particles.pressure,
        );
        self.timed(Stage::Assemble, Self::assemble); // S5
        let solve = self.timed(Stage::Solve, Self::solve_pressure)?; // S6 (and S7's dummies)
        let mut pressure = PressureStages {
            max_divergence,
            solve,
        };
        let coupling = self.timed(Stage::Coupling, |s| s.couple_bodies(dt, &mut pressure))?; // S6b
        let n_gradient_fallbacks = self.timed(Stage::Correct, |s| s.correct_and_advance(dt))?; // S7, S8

        // Each stage from here on books the change of the mechanical energy it makes (energy
        // ledger), starting from the energy the stage before it left.
        let shift = self.timed(Stage::Shift, |s| s.shift_and_book(dt)); // S9
        let walls = self.timed(Stage::WallConditions, |s| {
            s.apply_wall_conditions(shift.energy)
        });
        let end = self.timed(Stage::DampReport, |s| {
            s.damp_and_report(dt, t_next, walls.energy)
        })?; // S10, S11
        Ok(StepReport {
            dt,
            dt_limit: dt_choice.limit,
            ppe_iterations: pressure.solve.info.iterations,
            ppe_residual: pressure.solve.info.residual,
            ppe_converged: pressure.solve.converged,
            n_free_surface: self.particles.n_free_surface(),
            n_gradient_fallbacks,
            n_wall_corrections: walls.value.n_wall_corrections,
            n_collisions: walls.value.n_collisions,
            max_shift: shift.value.max_shift,
            max_divergence: pressure.max_divergence,
            max_density_error: end.density_error.max,
            mean_density_error: end.density_error.mean,
            n_removed: end.n_removed,
            coupling_iterations: coupling.extra_solves,
            coupling_converged: coupling.converged,
        })
    }

    /// Wall-clock time per stage, summed over the steps since [`Simulation::reset_stage_times`]
    /// (or the start).
    pub fn stage_times(&self) -> &StageTimes {
        &self.stage_times
    }

    /// The PPE matrix of the last step (row-scaled, eq. 6.6).
    pub fn ppe_matrix(&self) -> &crate::pressure::csr::Csr {
        &self.scratch.assembly.matrix
    }

    /// AMG hierarchy setups of the PPE solver so far (0 with the Jacobi preconditioner).
    pub fn preconditioner_setups(&self) -> usize {
        self.scratch.solver.preconditioner_setups()
    }

    /// Rows and entries of each level of the PPE's smoothed-aggregation hierarchy, finest first
    /// (`None` with the other preconditioners or before the first solve).
    pub fn ppe_hierarchy(&self) -> Option<Vec<(usize, usize)>> {
        self.scratch
            .solver
            .hierarchy_shape(&self.scratch.assembly.matrix)
    }

    /// Starts the per-stage times from zero (e.g. after warm-up steps).
    pub fn reset_stage_times(&mut self) {
        self.stage_times.reset();
    }

    /// Runs `f` on the simulation and adds its wall-clock time to `stage`.
    fn timed<R>(&mut self, stage: Stage, f: impl FnOnce(&mut Self) -> R) -> R {
        let start = Instant::now();
        let result = f(self);
        self.stage_times.add(stage, start.elapsed().as_secs_f64());
        result
    }

    /// Sets the floating-body coupling (eq. 12.4).
    pub fn with_coupling(mut self, coupling: crate::bodies::Coupling) -> Self {
        self.bodies.coupling = coupling;
        self
    }

    /// Replaces the rigid bodies (the tank first; see [`Bodies::new`]).
    pub fn with_bodies(mut self, list: Vec<RigidBody<D>>) -> Self {
        self.bodies = Bodies::new(&self.particles, list);
        self
    }

    /// Mechanical energy of the fluid, kinetic plus potential [J, per metre of width in 2D].
    pub fn mechanical_energy(&self) -> Real {
        let (kinetic, potential) = self.energies();
        kinetic + potential
    }

    /// Kinetic energy `½ m Σ |u|²` and potential energy `−m Σ g·r` of the fluid [J, per metre of
    /// width in 2D].
    pub fn energies(&self) -> (Real, Real) {
        let p = &self.particles;
        let f0 = p.fluid().start;
        let n = p.fluid().len();
        let g = self.params.gravity;
        let ke = 0.5 * p.mass * sum_by(n, |k| p.velocity[f0 + k].norm_squared());
        let pe = -p.mass * sum_by(n, |k| g.dot(&p.position[f0 + k]));
        (ke, pe)
    }
}

/// A still tank 1 m × 0.6 m with water 0.4 m deep at spacing `dx` (three dummy layers, the
/// hybrid preset, Jacobi-preconditioned solves at 10⁻⁷), for the library's unit tests.
#[cfg(test)]
pub(crate) fn test_tank(dx: Real) -> (crate::particles::lattice::Geometry<2>, Params<2>) {
    use crate::fluid::time_step::TimeStepParams;
    use crate::math::Vector;
    use crate::particles::lattice::{Aabb, FluidBlock, Geometry};
    use crate::pressure::solve::SolverParams;
    let tank = Aabb {
        min: Vector::<2>::new(0.0, 0.0),
        max: Vector::<2>::new(1.0, 0.6),
    };
    let geometry = Geometry {
        spacing: dx,
        tank,
        dummy_layers: 3,
        fluid: vec![FluidBlock {
            region: Aabb {
                min: tank.min,
                max: Vector::<2>::new(1.0, 0.4),
            },
            velocity: Vector::<2>::zeros(),
        }],
        paddle: None,
        solids: Vec::new(),
        fitted_clearance: crate::particles::fitted::FITTED_FLUID_CLEARANCE,
    };
    let params = Params {
        rest_density: 1000.0,
        viscosity: 1e-6,
        gravity: Vector::<2>::new(0.0, -9.81),
        spacing: dx,
        smoothing_length: 1.2 * dx,
        method: Method::preset(crate::simulation::Stabilization::Hybrid),
        solver: SolverParams {
            rel_tol: 1e-7,
            abs_tol: 1e-9,
            max_iters: 100,
            preconditioner: crate::pressure::solve::Preconditioner::Jacobi,
        },
        on_solver_failure: FailurePolicy::Warn,
        time_step: TimeStepParams::standard(2.0),
        reorder_interval: 0,
        spill_height: 0.6,
        damping: Vec::new(),
        domain: Aabb {
            min: Vector::<2>::new(-1.0, -1.0),
            max: Vector::<2>::new(2.0, 2.0),
        },
    };
    (geometry, params)
}
