//! The simulation state and one projection step (Shao & Lo 2003; docs/theory.md §7).

use crate::absorption::DampingZone;
use crate::bodies::{Bodies, RigidBody};
use crate::boundary::{self, Collision};
use crate::energy::EnergyLedger;
use crate::free_surface::{self, FreeSurface};
use crate::kernel::Kernel;
use crate::math::{max_by, sum_by, Real, Vector};
use crate::neighbors::NeighborList;
use crate::operators::{self, Correction, DensityField, Divergence, Gradient};
use crate::particles::{ParticleKind, Particles, ReorderScratch};
use crate::pressure::assemble::{Assembly, AssemblyParams, Extrapolation, WallCondition};
use crate::pressure::projection::{ExactParams, Projection};
use crate::pressure::solve::{SolveError, SolveInfo, Solver, SolverParams};
use crate::pressure::source::Source;
use crate::setup::Aabb;
use crate::shifting::{ShiftInputs, ShiftReport, ShiftScratch, Shifting};
use crate::time_step::{TimeStepLimit, TimeStepParams};
use crate::timing::{Stage, StageTimes};
use crate::turbulence::Turbulence;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which density the Laplacian and the corrector use (docs/theory.md §7; they must agree).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorDensity {
    /// The rest density `ρ0` (default).
    #[default]
    Rest,
    /// The summation density `ρ*` at the predicted positions (Shao & Lo 2003).
    Predicted,
}

/// What to do when the PPE solve does not reach its tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailurePolicy {
    /// Report it in the step report and go on with the last iterate.
    #[default]
    Warn,
    /// Stop the run with [`StepError::PressureNotConverged`].
    Stop,
}

/// Method choices (the `[method]` table of the case).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Method {
    /// PPE source term.
    pub source: Source,
    /// How the PPE couples divergence and gradient (approximate, or exact with eq. 6.7).
    pub projection: Projection,
    /// Pressure-gradient discretisation of the corrector.
    pub gradient: Gradient,
    /// Velocity-divergence discretisation of the source term.
    pub divergence: Divergence,
    /// Near-singular guard `ε_M` of the corrected gradient [-] (1e-2).
    pub moment_guard: Real,
    /// Free-surface detection rule.
    pub free_surface: FreeSurface,
    /// Wall-row formulation of the PPE.
    pub wall: WallCondition,
    /// Form of the wall rows that extrapolate from the fluid (waterline and fallback rows).
    pub wall_extrapolation: Extrapolation,
    /// Density used by the Laplacian and the corrector.
    pub density: OperatorDensity,
    /// Particle shifting.
    pub shifting: Shifting,
    /// Turbulence closure (eddy viscosity).
    pub turbulence: Turbulence,
    /// Collision model for close fluid pairs.
    pub collision: Collision,
}

/// Physical and numerical parameters of a simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Params<const D: usize> {
    /// Rest density `ρ0` [kg m⁻³].
    pub rest_density: Real,
    /// Kinematic viscosity `ν` [m² s⁻¹].
    pub viscosity: Real,
    /// Gravity `g` [m s⁻²].
    pub gravity: Vector<D>,
    /// Particle spacing `Δx` \[m\].
    pub spacing: Real,
    /// Smoothing length `h` \[m\].
    pub smoothing_length: Real,
    /// Method choices.
    pub method: Method,
    /// PPE solver settings.
    pub solver: SolverParams,
    /// Policy when the PPE solve fails to converge.
    pub on_solver_failure: FailurePolicy,
    /// Time-step selection.
    pub time_step: TimeStepParams,
    /// Re-order fluid particles by cell every this many steps (0: never).
    pub reorder_interval: usize,
    /// A fluid particle outside this box stops the run \[m\], unless it left above
    /// `spill_height`.
    pub domain: Aabb<D>,
    /// Top of the tank walls \[m\]: a fluid particle that leaves `domain` above this height has
    /// spilled over a wall and is removed from the simulation (counted in
    /// [`StepReport::n_removed`]); DualSPHysics likewise excludes particles that leave its domain.
    pub spill_height: Real,
    /// Damping zones for wave absorption (stage S10).
    pub damping: Vec<DampingZone>,
}

/// What one step did (stage S11 diagnostics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Time step taken \[s\].
    pub dt: Real,
    /// The limit that selected it.
    pub dt_limit: TimeStepLimit,
    /// PPE iterations.
    pub ppe_iterations: usize,
    /// Final relative PPE residual (of the row-scaled system) [-].
    pub ppe_residual: Real,
    /// Whether the PPE solve met its tolerance.
    pub ppe_converged: bool,
    /// Fluid particles flagged as free surface.
    pub n_free_surface: usize,
    /// Fluid particles whose corrected gradient fell back to the standard form.
    pub n_gradient_fallbacks: usize,
    /// Fluid particles separated by the collision model (eq. 5.5).
    pub n_collisions: usize,
    /// Largest particle shift of the step \[m\].
    pub max_shift: Real,
    /// Fluid particles moved back from a wall by the kinematic wall condition (eq. 5.4).
    pub n_wall_corrections: usize,
    /// Largest `|∇·u*|` over interior fluid particles [s⁻¹].
    pub max_divergence: Real,
    /// Largest `|ρ*/ρ0 − 1|` over interior fluid particles [-].
    pub max_density_error: Real,
    /// Mean `ρ*/ρ0 − 1` over interior fluid particles [-] (negative: expanded).
    pub mean_density_error: Real,
    /// Fluid particles removed this step because they spilled over a wall.
    pub n_removed: usize,
    /// Pressure solves of the floating-body coupling beyond the first (eq. 12.4).
    pub coupling_iterations: usize,
    /// Whether the floating-body coupling converged (true without floating bodies).
    pub coupling_converged: bool,
}

/// Why a step failed. The state is left as it was at the failure, for diagnosis.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StepError {
    /// The PPE solve failed and the policy is [`FailurePolicy::Stop`] (or it broke down).
    #[error("at t = {time:.6} s: PPE {source}")]
    PressureNotConverged {
        /// Time at the start of the failed step \[s\].
        time: Real,
        /// The solver's report.
        source: SolveError,
    },
    /// A fluid particle left the domain box or got a non-finite position.
    #[error("at t = {time:.6} s: fluid particle {id} left the domain at {position:?} (domain {min:?} to {max:?}); the flow has blown up or leaked through a wall")]
    ParticleLeftDomain {
        /// Time at the end of the failed step \[s\].
        time: Real,
        /// Stable particle id.
        id: u64,
        /// Its position \[m\].
        position: Vec<Real>,
        /// Lower corner of the domain \[m\].
        min: Vec<Real>,
        /// Upper corner of the domain \[m\].
        max: Vec<Real>,
    },
    /// A particle became faster than [`BLOW_UP_SPEED_RATIO`] times the velocity scale.
    #[error("at t = {time:.6} s: a particle moves at {speed:.3e} m/s, above the blow-up limit of {limit:.3} m/s (50 u_ref); the flow has blown up")]
    BlowUp {
        /// Time at the start of the failed step \[s\].
        time: Real,
        /// Fastest particle speed [m/s].
        speed: Real,
        /// The limit [m/s].
        limit: Real,
    },
}

/// Fastest particle speed, as a multiple of the velocity scale `u_ref` (`2 √(g H)` by default),
/// that a step accepts: free-surface flows stay below a few `u_ref` (a dam-break front runs at
/// about `u_ref`),
/// so a speed this high means the flow has blown up, and the Δt it would force (below
/// `10⁻³` of the start-up step) would stall the run instead of stopping it.
pub const BLOW_UP_SPEED_RATIO: Real = 50.0;

/// Reusable per-step buffers: after the first step, `step` allocates nothing.
#[derive(Debug, Default)]
struct Scratch<const D: usize> {
    /// The viscous term of S2 (fluid); after S7 with `gradient` the collision model's snapshot.
    viscous: Vec<Vector<D>>,
    /// `∇·u*` of S4, turned into the PPE source `b` in place.
    source: Vec<Real>,
    /// Largest `|∇·u*|` over interior fluid particles, from S4 [s⁻¹].
    max_divergence: Real,
    /// The pressure gradient of S7 (fluid).
    gradient: Vec<Vector<D>>,
    assembly: Assembly,
    solver: Solver,
    order: Vec<u32>,
    reorder: ReorderScratch,
    shift: ShiftScratch<D>,
    occupies: Vec<bool>,
    eddy: Vec<Real>,
}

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
    f_max: Real,
    scratch: Scratch<D>,
    stage_times: StageTimes,
}

impl<const D: usize> Simulation<D> {
    /// A simulation at `t = 0` over `particles` (from [`crate::setup::build`]).
    pub fn new(params: Params<D>, particles: Particles<D>) -> Self {
        let kernel = Kernel::new(params.smoothing_length);
        let bodies = Bodies::new(&particles, Vec::new());
        let mut sim = Self {
            f_max: params.gravity.norm(),
            params,
            kernel,
            particles,
            neighbors: NeighborList::default(),
            bodies,
            time: 0.0,
            steps: 0,
            energy: EnergyLedger::default(),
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
        self.timed(Stage::Predict, |s| s.predict(dt)); // S2
        self.timed(Stage::PairsDensitySurface, Self::evaluate_pairs); // S3
        self.timed(Stage::Source, |s| s.evaluate_source(dt)); // S4
        self.timed(Stage::Assemble, Self::assemble); // S5
        let mut ppe = self.timed(Stage::Solve, Self::solve_pressure)?; // S6 (and S7's dummies)
        let coupling = self.timed(Stage::Coupling, |s| s.couple_bodies(dt, &mut ppe))?; // S6b
        let n_gradient_fallbacks = self.timed(Stage::Correct, |s| s.correct_and_advance(dt))?; // S7, S8

        // The mechanical energy after S8, then after each later stage that acts (energy ledger).
        let (shift, energy) = self.timed(Stage::Shift, |s| {
            let e = s.mechanical_energy();
            if s.params.method.shifting == Shifting::None {
                return (ShiftReport::default(), e);
            }
            let report = s.shift(dt);
            (report, s.tally(e, |l| &mut l.shifting))
        }); // S9
        let (n_collisions, n_wall_corrections, energy) =
            self.timed(Stage::WallConditions, |s| s.apply_wall_conditions(energy));
        let (n_removed, max_divergence, (max_density_error, mean_density_error)) =
            self.timed(Stage::DampReport, |s| s.damp_and_report(dt, t_next, energy))?; // S10, S11
        Ok(StepReport {
            dt,
            dt_limit: dt_choice.limit,
            ppe_iterations: ppe.0.iterations,
            ppe_residual: ppe.0.residual,
            ppe_converged: ppe.1,
            n_free_surface: self.particles.n_free_surface(),
            n_gradient_fallbacks,
            n_wall_corrections,
            n_collisions,
            max_shift: shift.max_shift,
            max_divergence,
            max_density_error,
            mean_density_error,
            n_removed,
            coupling_iterations: coupling.0,
            coupling_converged: coupling.1,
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

    /// Fluid re-ordering when due, then the pairs within `2h + skin` at `r^n`.
    fn update_neighbors(&mut self) {
        self.reorder_if_due();
        self.refresh_neighbors();
    }

    /// S3: pair geometry at `r*`, the summation density and the free-surface flags.
    fn evaluate_pairs(&mut self) {
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position_star);
        self.sum_density();
        self.detect_free_surface();
    }

    /// The collision model (eq. 5.5), then the kinematic wall condition (eq. 5.4), each booked
    /// in the energy ledger from the mechanical energy `e` before them \[J\]. Returns the particles
    /// each corrected and the energy after them.
    fn apply_wall_conditions(&mut self, e: Real) -> (usize, usize, Real) {
        if self.params.method.collision == Collision::None {
            let n_wall_corrections = self.enforce_non_penetration();
            return (0, n_wall_corrections, self.tally(e, |l| &mut l.wall));
        }
        let n_collisions = boundary::separate_close_pairs(
            &self.params.method.collision,
            &mut self.particles,
            &self.neighbors,
            self.params.spacing,
            // Free after S2 and S7: the snapshot of the collision model.
            (&mut self.scratch.viscous, &mut self.scratch.gradient),
        );
        let e = self.tally(e, |l| &mut l.collision);
        let n_wall_corrections = self.enforce_non_penetration();
        (
            n_collisions,
            n_wall_corrections,
            self.tally(e, |l| &mut l.wall),
        )
    }

    /// The kinematic wall condition on positions (eq. 5.4); returns the particles corrected.
    fn enforce_non_penetration(&mut self) -> usize {
        boundary::enforce_non_penetration(&mut self.particles, &self.neighbors, self.params.spacing)
    }

    /// S10 damping zones, then S11: the clock moves to `t_next`, spilled particles are removed,
    /// and the incompressibility errors are measured; the zones and the removal are booked in
    /// the energy ledger from the mechanical energy `e` before them \[J\]. Returns the removed
    /// count, the largest `|∇·u*|` and the largest and mean `ρ*/ρ0 − 1`.
    fn damp_and_report(
        &mut self,
        dt: Real,
        t_next: Real,
        e: Real,
    ) -> Result<(usize, Real, (Real, Real)), StepError> {
        let e = if self.params.damping.is_empty() {
            e
        } else {
            self.damp(dt);
            self.tally(e, |l| &mut l.damping)
        };
        self.time = t_next;
        self.steps += 1;
        let n_removed = self.remove_spilled()?;
        if n_removed > 0 {
            self.tally(e, |l| &mut l.removed);
        }
        let density_error = self.density_error();
        Ok((n_removed, self.scratch.max_divergence, density_error))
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

    /// S6b: the body loads of the pressure just solved, and for floating bodies the
    /// sub-iterations of eq. 12.4: the acceleration from the load is relaxed (Aitken), `U` and
    /// `U̇` of the body particles are rewritten, and the source, the rows and the solve are
    /// repeated until the acceleration stops changing. Returns the extra solves and whether it
    /// converged; the PPE report of the last solve replaces `ppe`.
    fn couple_bodies(
        &mut self,
        dt: Real,
        ppe: &mut (SolveInfo, bool),
    ) -> Result<(usize, bool), StepError> {
        let (rho0, g, dx) = (
            self.params.rest_density,
            self.params.gravity,
            self.params.spacing,
        );
        let mut extra = 0;
        loop {
            self.bodies
                .measure_loads(&self.particles, &self.scratch.assembly.wet, rho0, g, dx);
            if !self.bodies.has_floating() || self.bodies.relax_floating(g, dt, &mut self.particles)
            {
                return Ok((extra, true));
            }
            if extra == self.bodies.coupling.max_iterations {
                return Ok((extra, false));
            }
            self.evaluate_source(dt);
            self.assemble();
            let again = self.solve_pressure()?;
            ppe.0.iterations += again.0.iterations;
            ppe.0.residual = again.0.residual;
            ppe.1 &= again.1;
            extra += 1;
        }
    }

    /// S10: the damping zone relaxes fluid velocities (eq. 12.5).
    fn damp(&mut self, dt: Real) {
        for zone in &self.params.damping {
            let f = self.particles.fluid();
            zone.apply(
                dt,
                &self.particles.position[f.clone()],
                &mut self.particles.velocity[f],
            );
        }
    }

    /// The blow-up guard's speed, [`BLOW_UP_SPEED_RATIO`] `u_ref` [m/s].
    fn blow_up_speed(&self) -> Real {
        BLOW_UP_SPEED_RATIO * self.params.time_step.velocity_scale
    }

    /// S0: `Δt` from the CFL, viscous and force limits (eq. 8.1), with `u^n`.
    /// S0, with the blow-up guard: a speed above [`BLOW_UP_SPEED_RATIO`] `u_ref` stops the run.
    fn select_time_step(&self) -> Result<crate::time_step::TimeStep, StepError> {
        let u_max = fastest(&self.particles.velocity);
        let limit = self.blow_up_speed();
        if u_max > limit {
            return Err(StepError::BlowUp {
                time: self.time,
                speed: u_max,
                limit,
            });
        }
        Ok(self.params.time_step.select(
            self.kernel.smoothing_length(),
            u_max,
            self.params.viscosity,
            self.f_max,
            self.params.gravity.norm(),
        ))
    }

    fn reorder_if_due(&mut self) {
        let every = self.params.reorder_interval;
        if every == 0 || self.steps == 0 || self.steps % every != 0 {
            return;
        }
        let fluid = self.particles.fluid();
        self.neighbors.cell_order(fluid, &mut self.scratch.order);
        self.particles
            .reorder_fluid(&self.scratch.order, &mut self.scratch.reorder);
        self.scratch.solver.invalidate_preconditioner();
    }

    /// S2: `u* = u^n + Δt (g + ν∇²u^n)`, `r* = r^n + Δt u*` for fluid particles (eq. 7.1).
    fn predict(&mut self, dt: Real) {
        let correction = self.correction();
        let fluid = self.particles.fluid();
        let p = &mut self.particles;
        let s = &mut self.scratch;
        s.viscous.resize(fluid.len(), Vector::<D>::zeros());
        let rho0 = self.params.rest_density;
        s.eddy.resize(p.len(), 0.0);
        self.params.method.turbulence.eddy_viscosity(
            &self.neighbors,
            &p.velocity,
            self.params.spacing,
            correction,
            fluid.clone(),
            &mut s.eddy[fluid.clone()],
        );
        let (nu0, eddy) = (self.params.viscosity, &s.eddy);
        operators::viscous(
            &self.neighbors,
            &self.kernel,
            p.mass,
            DensityField::Rest(rho0),
            |i| nu0 + eddy[i],
            &p.velocity,
            fluid.clone(),
            &mut s.viscous,
        );
        let g = self.params.gravity;
        let visc = &s.viscous;
        self.f_max = max_by(visc.len(), |k| (g + visc[k]).norm());
        let f0 = fluid.start;
        let (pos, vel) = (&p.position, &p.velocity);
        p.velocity_star[fluid.clone()]
            .par_iter_mut()
            .zip(p.position_star[fluid].par_iter_mut())
            .enumerate()
            .for_each(|(k, (u_star, r_star))| {
                *u_star = vel[f0 + k] + (g + visc[k]) * dt;
                *r_star = pos[f0 + k] + *u_star * dt;
            });
    }

    /// S3: summation density `ρ*` of every particle at `r*` (eq. 3.1).
    fn sum_density(&mut self) {
        let n = self.particles.len();
        operators::density_summation(
            &self.neighbors,
            &self.kernel,
            self.particles.mass,
            0..n,
            &mut self.particles.density,
        );
    }

    /// S3: free-surface flags (eq. 4.1–4.2) of the fluid particles, and of the wall particles:
    /// a wall particle near the waterline has a truncated support like a surface particle, and
    /// its PPE row is then the hydrostatic extrapolation rather than a one-sided Neumann row.
    fn detect_free_surface(&mut self) {
        let p = &mut self.particles;
        for rows in [p.walls(), p.fluid()] {
            free_surface::detect(
                &self.params.method.free_surface,
                &self.neighbors,
                &self.kernel,
                self.params.rest_density,
                &p.density,
                rows.clone(),
                &mut p.free_surface[rows],
            );
        }
    }

    fn correction(&self) -> Correction {
        Correction::new(
            self.params.method.moment_guard,
            self.kernel.smoothing_length(),
        )
    }

    fn operator_density(&self) -> DensityField<'_> {
        density_field(
            self.params.method.density,
            self.params.rest_density,
            &self.particles.density,
        )
    }

    /// S4: `∇·u*` at `r*` (eq. 3.2), its largest value over the interior fluid for the report,
    /// and the mixed source `b` (eq. 6.1) in its place.
    fn evaluate_source(&mut self, dt: Real) {
        let n = self.particles.len();
        let mut div = std::mem::take(&mut self.scratch.source);
        div.resize(n, 0.0);
        operators::divergence(
            &self.neighbors,
            self.particles.mass,
            self.operator_density(),
            &self.particles.velocity_star,
            0..n,
            &mut div,
        );
        let exact = self.params.method.projection.is_exact();
        if self.params.method.divergence == Divergence::Corrected && !exact {
            let fluid = self.particles.fluid();
            operators::corrected_divergence(
                &self.neighbors,
                &self.particles.velocity_star,
                self.correction(),
                fluid.clone(),
                &mut div[fluid],
            );
        }
        let p = &self.particles;
        let fluid = p.fluid();
        self.scratch.max_divergence = max_by(fluid.len(), |k| {
            let i = fluid.start + k;
            if p.free_surface[i] {
                0.0
            } else {
                div[i].abs()
            }
        });
        let time_unit = self.kernel.smoothing_length() / self.params.time_step.velocity_scale;
        // The exact projection's boundary rows impose `D u^{n+1} = 0` (eq. 6.7): their source
        // is the divergence part alone.
        let rows = if exact { fluid } else { 0..n };
        if exact {
            div[p.boundary()].par_iter_mut().for_each(|b| *b /= dt);
        }
        self.params.method.source.evaluate(
            dt,
            time_unit,
            self.params.rest_density,
            &p.density[rows.clone()],
            &mut div[rows],
        );
        self.scratch.source = div;
    }

    /// S5: PPE rows by particle kind (eq. 6.2–6.5), or the rows of the exact projection
    /// (eq. 6.7).
    fn assemble(&mut self) {
        if let Projection::Exact { laplacian_weight } = self.params.method.projection {
            let params = ExactParams {
                laplacian_weight,
                eta2: (0.1 * self.kernel.smoothing_length()).powi(2),
            };
            let mut assembly = std::mem::take(&mut self.scratch.assembly);
            assembly.assemble_exact(
                params,
                &self.neighbors,
                &self.particles,
                self.operator_density(),
                &self.scratch.source,
            );
            self.scratch.assembly = assembly;
            return;
        }
        let params = AssemblyParams {
            rest_density: self.params.rest_density,
            gravity: self.params.gravity,
            wall: self.params.method.wall,
            extrapolation: self.params.method.wall_extrapolation,
            correction: self.correction(),
        };
        let mut assembly = std::mem::take(&mut self.scratch.assembly);
        assembly.assemble(
            &params,
            &self.kernel,
            &self.neighbors,
            &self.particles,
            self.operator_density(),
            &self.scratch.source,
        );
        self.scratch.assembly = assembly;
    }

    /// S6: BiCGSTAB solve warm-started from `P^n`; applies the failure policy.
    fn solve_pressure(&mut self) -> Result<(SolveInfo, bool), StepError> {
        let s = &mut self.scratch;
        let solved = s.solver.solve(
            std::mem::take(&mut s.assembly.matrix),
            &s.assembly.rhs,
            &mut self.particles.pressure,
            &self.params.solver,
        );
        s.assembly.matrix = solved.matrix;
        match solved.outcome {
            Ok(info) => Ok((info, true)),
            Err(
                SolveError::NotConverged {
                    iterations,
                    residual,
                    ..
                }
                | SolveError::Breakdown {
                    iterations,
                    residual,
                    ..
                },
            ) if self.params.on_solver_failure == FailurePolicy::Warn => Ok((
                SolveInfo {
                    iterations,
                    residual,
                },
                false,
            )),
            Err(source) => Err(StepError::PressureNotConverged {
                time: self.time,
                source,
            }),
        }
    }

    /// S7–S8: `u^{n+1} = u* − (Δt/ρ) ∇P^{n+1}` at `r*` (eq. 7.2), then the centred update
    /// `r^{n+1} = r^n + Δt (u^n + u^{n+1})/2` (eq. 7.3). Boundary particles take their `t^{n+1}`
    /// pose. Returns the number of gradient fallbacks.
    ///
    /// # Errors
    /// [`StepError::BlowUp`] when a corrected velocity is above [`BLOW_UP_SPEED_RATIO`] `u_ref`
    /// or not finite: checked here, before the shifting and the wall stages search neighbours
    /// around positions that a failed solve may have thrown anywhere.
    fn correct_and_advance(&mut self, dt: Real) -> Result<usize, StepError> {
        let limit = self.blow_up_speed();
        let correction = self.correction();
        let fluid = self.particles.fluid();
        let mass = self.particles.mass;
        let s = &mut self.scratch;
        s.gradient.resize(fluid.len(), Vector::<D>::zeros());
        let (choice, rho0) = (self.params.method.density, self.params.rest_density);
        let density = density_field(choice, rho0, &self.particles.density);
        let gradient = if self.params.method.projection.is_exact() {
            Gradient::StandardSph
        } else {
            self.params.method.gradient
        };
        let fallbacks = operators::gradient(
            gradient,
            correction,
            &self.neighbors,
            &self.particles.pressure,
            mass,
            density,
            fluid.clone(),
            &mut s.gradient,
        );
        let p = &mut self.particles;
        let f0 = fluid.start;
        let grad = &s.gradient;
        let u_star = &p.velocity_star;
        let density = density_field(choice, rho0, &p.density);
        let (visc, vel) = (&s.viscous, &p.velocity);
        let mean_velocity = |k: usize| {
            let u_new = u_star[f0 + k] - grad[k] * (dt / density.at(f0 + k));
            (vel[f0 + k] + u_new) * 0.5
        };
        self.energy.viscous += mass * dt * sum_by(fluid.len(), |k| visc[k].dot(&mean_velocity(k)));
        self.energy.pressure -= mass
            * dt
            * sum_by(fluid.len(), |k| {
                grad[k].dot(&mean_velocity(k)) / density.at(f0 + k)
            });
        p.velocity[fluid.clone()]
            .par_iter_mut()
            .zip(p.position[fluid].par_iter_mut())
            .enumerate()
            .for_each(|(k, (u, r))| {
                let i = f0 + k;
                let u_new = u_star[i] - grad[k] * (dt / density.at(i));
                *r += (*u + u_new) * (0.5 * dt);
                *u = u_new;
            });
        let speed = fastest(&p.velocity[p.fluid()]);
        if speed > limit {
            return Err(StepError::BlowUp {
                time: self.time,
                speed,
                limit,
            });
        }
        self.bodies.advance(dt, p);
        Ok(fallbacks)
    }

    /// S9: particle shifting at `r^{n+1}` with the Taylor correction of `u` (eq. 7.6–7.9).
    /// The caller skips it when shifting is off.
    fn shift(&mut self, dt: Real) -> ShiftReport {
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position);
        let correction = self.correction();
        let p = &mut self.particles;
        let occupies = &mut self.scratch.occupies;
        occupies.resize(p.len(), true);
        occupies.par_iter_mut().enumerate().for_each(|(i, o)| {
            *o = match p.kind(i) {
                ParticleKind::Fluid => true,
                ParticleKind::Wall => !p.free_surface[i],
                ParticleKind::Dummy => !p.free_surface[p.wall_partner[i] as usize],
            };
        });
        let inputs = ShiftInputs {
            list: &self.neighbors,
            kernel: &self.kernel,
            spacing: self.params.spacing,
            volume: p.mass / self.params.rest_density,
            fluid: p.fluid(),
            free_surface: &p.free_surface,
            occupies: &self.scratch.occupies,
            correction,
            dt,
        };
        self.params.method.shifting.apply(
            &inputs,
            &mut p.position,
            &mut p.velocity,
            &mut p.pressure,
            &mut self.scratch.shift,
        )
    }

    /// Removes the fluid particles that left the domain over the top of the walls; any other
    /// particle outside the domain (or with a non-finite position) is a failure.
    fn remove_spilled(&mut self) -> Result<usize, StepError> {
        let p = &self.particles;
        let d = &self.params.domain;
        let spill = self.params.spill_height;
        let outside = |r: &Vector<D>| !d.contains(r);
        let bad = p.fluid().into_par_iter().find_first(|&i| {
            let r = &p.position[i];
            !(0..D).all(|c| r[c].is_finite()) || (outside(r) && r[D - 1] <= spill)
        });
        match bad {
            None => {
                if p.fluid().into_par_iter().any(|i| outside(&p.position[i])) {
                    Ok(self.particles.remove_fluid(outside))
                } else {
                    Ok(0)
                }
            }
            Some(i) => Err(StepError::ParticleLeftDomain {
                time: self.time,
                id: p.id[i],
                position: p.position[i].iter().copied().collect(),
                min: d.min.iter().copied().collect(),
                max: d.max.iter().copied().collect(),
            }),
        }
    }

    /// Largest `|ρ*/ρ0 − 1|` and mean `ρ*/ρ0 − 1` [-] over the interior fluid particles
    /// (not flagged free surface) of this step: the mean tells a drift of the density (a
    /// compressed or expanded fluid) from the scatter of single particles.
    fn density_error(&self) -> (Real, Real) {
        let p = &self.particles;
        let f0 = p.fluid().start;
        let rho0 = self.params.rest_density;
        let n = p.fluid().len();
        let interior = |k: usize| !p.free_surface[f0 + k];
        let error = |k: usize| p.density[f0 + k] / rho0 - 1.0;
        let max = max_by(n, |k| if interior(k) { error(k).abs() } else { 0.0 });
        let count = sum_by(n, |k| if interior(k) { 1.0 } else { 0.0 });
        let sum = sum_by(n, |k| if interior(k) { error(k) } else { 0.0 });
        (max, if count > 0.0 { sum / count } else { 0.0 })
    }

    /// Mechanical energy of the fluid, kinetic plus potential [J, per metre of width in 2D].
    pub fn mechanical_energy(&self) -> Real {
        let (kinetic, potential) = self.energies();
        kinetic + potential
    }

    /// Books the change of the mechanical energy since `before` [J] to a ledger entry; returns
    /// the energy now.
    fn tally(&mut self, before: Real, entry: fn(&mut EnergyLedger) -> &mut Real) -> Real {
        let now = self.mechanical_energy();
        *entry(&mut self.energy) += now - before;
        now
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

/// The operator density of a method choice: `ρ0` or the summation density `ρ*` [kg m⁻³].
fn density_field(
    choice: OperatorDensity,
    rest_density: Real,
    predicted: &[Real],
) -> DensityField<'_> {
    match choice {
        OperatorDensity::Rest => DensityField::Rest(rest_density),
        OperatorDensity::Predicted => DensityField::Predicted(predicted),
    }
}

/// The largest of the speeds `|u|` [m/s], a NaN counting as infinite (`f64::max` would drop it),
/// so that the blow-up guards see a velocity that is not a number.
fn fastest<const D: usize>(velocity: &[Vector<D>]) -> Real {
    max_by(velocity.len(), |i| {
        let speed = velocity[i].norm();
        if speed.is_nan() {
            Real::INFINITY
        } else {
            speed
        }
    })
}

/// A still tank 1 m × 0.6 m with water 0.4 m deep at spacing `dx` (three dummy layers, the
/// hybrid preset, Jacobi-preconditioned solves at 10⁻⁷), for the library's unit tests.
#[cfg(test)]
pub(crate) fn test_tank(dx: Real) -> (crate::setup::Geometry<2>, Params<2>) {
    use crate::setup::{FluidBlock, Geometry};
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
    };
    let params = Params {
        rest_density: 1000.0,
        viscosity: 1e-6,
        gravity: Vector::<2>::new(0.0, -9.81),
        spacing: dx,
        smoothing_length: 1.2 * dx,
        method: Method::preset(crate::stabilization::Stabilization::Hybrid),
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
