//! The stages S0–S11 of one projection step (docs/theory.md §7), as methods of
//! [`Simulation`]; [`Simulation::step`] runs them in order.

use super::{FailurePolicy, OperatorDensity, Simulation, StepError, BLOW_UP_SPEED_RATIO};
use crate::boundary::{self, Collision};
use crate::fluid::free_surface::{self, SurfaceSuction};
use crate::fluid::shifting::{ShiftInputs, ShiftReport, Shifting};
use crate::math::{max_by, sum_by, Real, Vector};
use crate::pressure::assemble::AssemblyParams;
use crate::pressure::projection::{ExactParams, Projection};
use crate::pressure::solve::{SolveError, SolveInfo};
use crate::pressure::source::TimeUnits;
use crate::simulation::energy::EnergyLedger;
use crate::sph::operators::{self, Correction, DensityField, Divergence, Gradient};
use rayon::prelude::*;

/// The outcome of a PPE solve (S6) under the failure policy.
pub(super) struct PressureSolve {
    /// Iterations and final relative residual.
    pub(super) info: SolveInfo,
    /// Whether the solve met its tolerance.
    pub(super) converged: bool,
}

impl PressureSolve {
    /// Adds a repeated solve: iterations summed, the residual of the last, converged if both were.
    fn absorb(&mut self, again: PressureSolve) {
        self.info.iterations += again.info.iterations;
        self.info.residual = again.info.residual;
        self.converged &= again.converged;
    }
}

/// What the pressure stages S4–S6 report; the floating-body coupling (S6b) repeats them and
/// updates it.
pub(super) struct PressureStages {
    /// Largest `|∇·u*|` over interior fluid particles, from the last S4 [s⁻¹].
    pub(super) max_divergence: Real,
    /// The solves: iterations summed, residual and convergence of the last.
    pub(super) solve: PressureSolve,
}

/// What the floating-body coupling (S6b) did.
pub(super) struct CouplingOutcome {
    /// Pressure solves beyond the first.
    pub(super) extra_solves: usize,
    /// Whether the body accelerations converged (true without floating bodies).
    pub(super) converged: bool,
}

/// What a stage after S8 produced, with the fluid's mechanical energy after it \[J\]: the
/// energy from which the next stage's change is booked in the ledger.
pub(super) struct Booked<T> {
    /// The stage's result.
    pub(super) value: T,
    /// Mechanical energy after the stage \[J\].
    pub(super) energy: Real,
}

/// Fluid particles the wall conditions corrected.
pub(super) struct WallCorrections {
    /// Separated by the collision model (eq. 5.5).
    pub(super) n_collisions: usize,
    /// Moved back from a wall by the kinematic condition (eq. 5.4).
    pub(super) n_wall_corrections: usize,
}

/// The density error of the interior fluid particles [-].
pub(super) struct DensityError {
    /// Largest `|ρ*/ρ0 − 1|`.
    pub(super) max: Real,
    /// Mean `ρ*/ρ0 − 1` (negative: expanded).
    pub(super) mean: Real,
}

/// What the last stages (S10, S11) report.
pub(super) struct StepEnd {
    /// Fluid particles removed because they spilled over a wall.
    pub(super) n_removed: usize,
    /// The density error after the step.
    pub(super) density_error: DensityError,
}

impl<const D: usize> Simulation<D> {
    /// S0: `Δt` from the CFL, viscous and force limits (eq. 8.1), with `u^n`.
    /// S0, with the blow-up guard: a speed above [`BLOW_UP_SPEED_RATIO`] `u_ref` stops the run.
    pub(super) fn select_time_step(&self) -> Result<crate::fluid::time_step::TimeStep, StepError> {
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
            self.force_bound,
            self.params.gravity.norm(),
        ))
    }

    /// The blow-up guard's speed, [`BLOW_UP_SPEED_RATIO`] `u_ref` [m/s].
    pub(super) fn blow_up_speed(&self) -> Real {
        BLOW_UP_SPEED_RATIO * self.params.time_step.velocity_scale
    }

    /// Fluid re-ordering when due, then the pairs within `2h + skin` at `r^n`.
    pub(super) fn update_neighbors(&mut self) {
        self.reorder_if_due();
        self.refresh_neighbors();
    }

    pub(super) fn reorder_if_due(&mut self) {
        let every = self.params.reorder_interval;
        if every == 0 || self.steps == 0 || self.steps % every != 0 {
            return;
        }
        match self.restored_order.take() {
            Some(order) => self.scratch.order = order,
            None => {
                let fluid = self.particles.fluid();
                self.neighbors.cell_order(fluid, &mut self.scratch.order);
            }
        }
        self.particles
            .reorder_fluid(&self.scratch.order, &mut self.scratch.reorder);
        self.scratch.solver.invalidate_preconditioner();
    }

    /// S2: `u* = u^n + Δt (g + ν∇²u^n)`, `r* = r^n + Δt u*` for fluid particles (eq. 7.1).
    /// Returns the largest `|g + ν∇²u^n|` over the fluid [m s⁻²], the next step's force limit.
    pub(super) fn predict(&mut self, dt: Real) -> Real {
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
        let force_bound = max_by(visc.len(), |k| (g + visc[k]).norm());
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
        force_bound
    }

    /// S3: pair geometry at `r*`, the summation density and the free-surface flags.
    pub(super) fn evaluate_pairs(&mut self) {
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position_star);
        self.sum_density();
        self.detect_free_surface();
    }

    /// S3: summation density `ρ*` of every particle at `r*` (eq. 3.1).
    pub(super) fn sum_density(&mut self) {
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
    pub(super) fn detect_free_surface(&mut self) {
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

    /// S4: `∇·u*` at `r*` (eq. 3.2) and the mixed source `b` (eq. 6.1) in its place. Returns
    /// the largest `|∇·u*|` over the interior fluid [s⁻¹], for the report.
    pub(super) fn evaluate_source(&mut self, dt: Real) -> Real {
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
        let max_divergence = max_by(fluid.len(), |k| {
            let i = fluid.start + k;
            if p.free_surface[i] {
                0.0
            } else {
                div[i].abs()
            }
        });
        let units = TimeUnits::new(
            self.kernel.smoothing_length(),
            self.params.time_step.velocity_scale,
            self.params.gravity.norm(),
        );
        // The exact projection's boundary rows impose `D u^{n+1} = 0` (eq. 6.7): their source
        // is the divergence part alone.
        let rows = if exact { fluid } else { 0..n };
        if exact {
            div[p.boundary()].par_iter_mut().for_each(|b| *b /= dt);
        }
        self.params.method.source.evaluate(
            dt,
            units,
            self.params.rest_density,
            &p.density[rows.clone()],
            &mut div[rows],
        );
        self.scratch.source = div;
        max_divergence
    }

    /// S5: PPE rows by particle kind (eq. 6.2–6.5), or the rows of the exact projection
    /// (eq. 6.7).
    pub(super) fn assemble(&mut self) {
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
            surface: self.params.method.surface_pressure,
            spacing: self.params.spacing,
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

    /// S6: the PPE solve, and with the suction released (eq. 4.3) the repeats of S5–S6 while
    /// it flags cut-support particles of negative pressure: iterations summed, residual of the
    /// last solve, converged if every solve was.
    pub(super) fn solve_pressure(&mut self) -> Result<PressureSolve, StepError> {
        let mut solve = self.solve_once()?;
        let SurfaceSuction::Released { passes } = self.params.method.surface_suction else {
            return Ok(solve);
        };
        for _ in 0..passes {
            let p = &mut self.particles;
            let fluid = p.fluid();
            let released = free_surface::release_suction(
                &self.neighbors,
                &self.kernel,
                &p.pressure,
                fluid.clone(),
                &mut p.free_surface[fluid],
            );
            if released == 0 {
                break;
            }
            self.assemble();
            solve.absorb(self.solve_once()?);
        }
        Ok(solve)
    }

    /// One BiCGSTAB solve warm-started from the pressure in place; applies the failure policy.
    fn solve_once(&mut self) -> Result<PressureSolve, StepError> {
        let s = &mut self.scratch;
        let solved = s.solver.solve(
            std::mem::take(&mut s.assembly.matrix),
            &s.assembly.rhs,
            &mut self.particles.pressure,
            &self.params.solver,
        );
        s.assembly.matrix = solved.matrix;
        match solved.outcome {
            Ok(info) => Ok(PressureSolve {
                info,
                converged: true,
            }),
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
            ) if self.params.on_solver_failure == FailurePolicy::Warn => Ok(PressureSolve {
                info: SolveInfo {
                    iterations,
                    residual,
                },
                converged: false,
            }),
            Err(source) => Err(StepError::PressureNotConverged {
                time: self.time,
                source,
            }),
        }
    }

    /// S6b: the body loads of the pressure just solved, and for floating bodies the
    /// sub-iterations of eq. 12.4: the acceleration from the load is relaxed (Aitken), `U` and
    /// `U̇` of the body particles are rewritten, and the source, the rows and the solve are
    /// repeated until the acceleration stops changing. Each repeat adds its iterations to
    /// `pressure` and replaces its residual, convergence and largest divergence.
    pub(super) fn couple_bodies(
        &mut self,
        dt: Real,
        pressure: &mut PressureStages,
    ) -> Result<CouplingOutcome, StepError> {
        let (rho0, g) = (self.params.rest_density, self.params.gravity);
        let mut extra = 0;
        loop {
            self.bodies
                .measure_loads(&self.particles, &self.scratch.assembly.wet, rho0, g);
            if !self.bodies.has_floating() || self.bodies.relax_floating(g, dt, &mut self.particles)
            {
                return Ok(CouplingOutcome {
                    extra_solves: extra,
                    converged: true,
                });
            }
            if extra == self.bodies.coupling.max_iterations {
                return Ok(CouplingOutcome {
                    extra_solves: extra,
                    converged: false,
                });
            }
            pressure.max_divergence = self.evaluate_source(dt);
            self.assemble();
            pressure.solve.absorb(self.solve_pressure()?);
            extra += 1;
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
    pub(super) fn correct_and_advance(&mut self, dt: Real) -> Result<usize, StepError> {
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
    pub(super) fn shift(&mut self, dt: Real) -> ShiftReport {
        let shifting = self.params.method.shifting;
        self.shift_with(&shifting, dt)
    }

    /// S9 with the shifting scheme `shifting` (the case's, or the packing's, docs/theory.md
    /// §12.1, eq. 12.1d).
    pub(super) fn shift_with(&mut self, shifting: &Shifting, dt: Real) -> ShiftReport {
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position);
        let correction = self.correction();
        let p = &mut self.particles;
        let occupies = &mut self.scratch.occupies;
        occupies.resize(p.len(), true);
        occupies
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, o)| *o = boundary::occupies(p, i));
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
        shifting.apply(
            &inputs,
            &mut p.position,
            &mut p.velocity,
            &mut p.pressure,
            &mut self.scratch.shift,
        )
    }

    /// S9 with its booking: the mechanical energy after S8, the shifting (skipped when it is
    /// off) and the change it makes, booked to the ledger.
    pub(super) fn shift_and_book(&mut self, dt: Real) -> Booked<ShiftReport> {
        let energy = self.mechanical_energy();
        if self.params.method.shifting == Shifting::None {
            return Booked {
                value: ShiftReport::default(),
                energy,
            };
        }
        let value = self.shift(dt);
        Booked {
            value,
            energy: self.tally(energy, |l| &mut l.shifting),
        }
    }

    /// The collision model (eq. 5.5), then the kinematic wall condition (eq. 5.4), each booked
    /// in the energy ledger from the mechanical energy `e` before them \[J\].
    pub(super) fn apply_wall_conditions(&mut self, e: Real) -> Booked<WallCorrections> {
        if self.params.method.collision == Collision::None {
            let n_wall_corrections = self.enforce_non_penetration();
            return Booked {
                value: WallCorrections {
                    n_collisions: 0,
                    n_wall_corrections,
                },
                energy: self.tally(e, |l| &mut l.wall),
            };
        }
        let n_collisions = boundary::separate_close_pairs(
            &self.params.method.collision,
            &mut self.particles,
            &self.neighbors,
            self.params.spacing,
            self.scratch.collision_snapshot(),
        );
        let e = self.tally(e, |l| &mut l.collision);
        let n_wall_corrections = self.enforce_non_penetration();
        Booked {
            value: WallCorrections {
                n_collisions,
                n_wall_corrections,
            },
            energy: self.tally(e, |l| &mut l.wall),
        }
    }

    /// The kinematic wall condition on positions (eq. 5.4); returns the particles corrected.
    pub(super) fn enforce_non_penetration(&mut self) -> usize {
        let crossing = self.kernel.smoothing_length() / self.params.time_step.velocity_scale;
        boundary::enforce_non_penetration(
            &mut self.particles,
            &self.neighbors,
            self.params.spacing,
            self.params.method.wall_approach.relaxation_time(crossing),
            &mut self.scratch.gradient,
        )
    }

    /// S10 damping zones, then S11: the clock moves to `t_next`, spilled particles are removed,
    /// and the incompressibility errors are measured; the zones and the removal are booked in
    /// the energy ledger from the mechanical energy `e` before them \[J\].
    pub(super) fn damp_and_report(
        &mut self,
        dt: Real,
        t_next: Real,
        e: Real,
    ) -> Result<StepEnd, StepError> {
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
        Ok(StepEnd {
            n_removed,
            density_error: self.density_error(),
        })
    }

    /// S10: the damping zone relaxes fluid velocities (eq. 12.5).
    pub(super) fn damp(&mut self, dt: Real) {
        for zone in &self.params.damping {
            let f = self.particles.fluid();
            zone.apply(
                dt,
                &self.particles.position[f.clone()],
                &mut self.particles.velocity[f],
            );
        }
    }

    /// Removes the fluid particles that left the domain over the top of the walls; any other
    /// particle outside the domain (or with a non-finite position) is a failure.
    pub(super) fn remove_spilled(&mut self) -> Result<usize, StepError> {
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
    pub(super) fn density_error(&self) -> DensityError {
        let p = &self.particles;
        let f0 = p.fluid().start;
        let rho0 = self.params.rest_density;
        let n = p.fluid().len();
        let interior = |k: usize| !p.free_surface[f0 + k];
        let error = |k: usize| p.density[f0 + k] / rho0 - 1.0;
        let max = max_by(n, |k| if interior(k) { error(k).abs() } else { 0.0 });
        let count = sum_by(n, |k| if interior(k) { 1.0 } else { 0.0 });
        let sum = sum_by(n, |k| if interior(k) { error(k) } else { 0.0 });
        DensityError {
            max,
            mean: if count > 0.0 { sum / count } else { 0.0 },
        }
    }

    /// Books the change of the mechanical energy since `before` [J] to a ledger entry; returns
    /// the energy now.
    pub(super) fn tally(
        &mut self,
        before: Real,
        entry: fn(&mut EnergyLedger) -> &mut Real,
    ) -> Real {
        let now = self.mechanical_energy();
        *entry(&mut self.energy) += now - before;
        now
    }

    pub(super) fn correction(&self) -> Correction {
        Correction::new(
            self.params.method.moment_guard,
            self.kernel.smoothing_length(),
        )
    }

    pub(super) fn operator_density(&self) -> DensityField<'_> {
        density_field(
            self.params.method.density,
            self.params.rest_density,
            &self.particles.density,
        )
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
