//! Which particles a failed step points at, and what usually causes each failure.

use super::{Simulation, StepError};
use crate::math::{Real, Vector};
use crate::particles::ParticleKind;
use crate::pressure::solve::SolveError;

/// A particle named in a failure's diagnosis.
#[derive(Clone, Debug, PartialEq)]
pub struct Suspect<const D: usize> {
    /// Index in the particle store (for flags in output files).
    pub index: usize,
    /// Stable particle id.
    pub id: u64,
    /// Its kind.
    pub kind: ParticleKind,
    /// Position `r` \[m\].
    pub position: Vector<D>,
    /// Velocity `u` [m s⁻¹].
    pub velocity: Vector<D>,
    /// Pressure `P` \[Pa\].
    pub pressure: Real,
    /// Why it is named (`"fastest"`, `"left the domain"`, `"non-finite"`, `"largest |P|"`).
    pub reason: &'static str,
    /// The rigid body of the nearest boundary particle (its index in `Bodies::list`) and the
    /// distance to that particle \[m\].
    pub nearest_body: Option<(usize, Real)>,
}

impl<const D: usize> Simulation<D> {
    /// Up to `n` particles that `error` points at, most telling first: the particle that left
    /// the domain, then particles with non-finite values, then the fastest fluid particles
    /// (a blow-up, a particle leaving) or those of largest `|P|` (a failed pressure solve).
    pub fn suspects(&self, error: &StepError, n: usize) -> Vec<Suspect<D>> {
        let p = &self.particles;
        let mut picked: Vec<(usize, &'static str)> = Vec::new();
        let add = |i: usize, why: &'static str, picked: &mut Vec<(usize, &'static str)>| {
            if picked.len() < n && !picked.iter().any(|&(j, _)| j == i) {
                picked.push((i, why));
            }
        };
        if let StepError::ParticleLeftDomain { id, .. } = error {
            if let Some(i) = p.id.iter().position(|x| x == id) {
                add(i, "left the domain", &mut picked);
            }
        }
        let finite = |i: usize| {
            p.position[i].iter().all(|x| x.is_finite())
                && p.velocity[i].iter().all(|x| x.is_finite())
                && p.pressure[i].is_finite()
        };
        for i in 0..p.len() {
            if !finite(i) {
                add(i, "non-finite", &mut picked);
            }
        }
        let mut order: Vec<usize> = p.fluid().filter(|&i| finite(i)).collect();
        let by_pressure = matches!(error, StepError::PressureNotConverged { .. });
        let key = |i: usize| {
            if by_pressure {
                p.pressure[i].abs()
            } else {
                p.velocity[i].norm()
            }
        };
        order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
        let why = if by_pressure {
            "largest |P|"
        } else {
            "fastest"
        };
        for i in order {
            if picked.len() >= n {
                break;
            }
            add(i, why, &mut picked);
        }
        picked
            .into_iter()
            .map(|(i, reason)| Suspect {
                index: i,
                id: p.id[i],
                kind: p.kind(i),
                position: p.position[i],
                velocity: p.velocity[i],
                pressure: p.pressure[i],
                reason,
                nearest_body: self.nearest_body(&p.position[i]),
            })
            .collect()
    }

    /// The body of the boundary particle nearest to `r`, and its distance \[m\].
    fn nearest_body(&self, r: &Vector<D>) -> Option<(usize, Real)> {
        let p = &self.particles;
        p.boundary()
            .map(|j| (j, (p.position[j] - r).norm()))
            .filter(|(_, d)| d.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(j, d)| (usize::from(p.body[j]), d))
    }
}

impl StepError {
    /// What usually causes this failure, and the case settings to look at.
    pub fn likely_causes(&self) -> &'static str {
        match self {
            StepError::BlowUp { .. } => {
                "a particle far faster than the flow's velocity scale: a time step too long for \
                 the flow (lower time.cfl), a wall or body moving through the water faster than \
                 it can follow (the wavemaker's stroke and period, a motion table), water squeezed \
                 into a gap narrower than 2 particle spacings, or a pressure spike in a \
                 near-singular row at a body corner (docs/theory.md §6.5); if the flow is really \
                 this fast, raise time.velocity_scale"
            }
            StepError::ParticleLeftDomain { .. } => {
                "a fluid particle went through a wall or out of the domain: a wall thinner than \
                 the kernel support (give structures at least 2 particle spacings), a wall or \
                 body moving faster than the water can follow, a time step too long (lower \
                 time.cfl), or water splashing higher than the tank's margin (raise tank.max)"
            }
            StepError::PressureNotConverged { source, .. } => match source {
                SolveError::NonFinite { .. } => {
                    "the pressure equation has a non-finite entry: a particle with a non-finite \
                     position or velocity, or an isolated particle whose row is empty; look at \
                     the particles named and at the step before in diagnostics.csv"
                }
                _ => {
                    "the pressure solve did not reach its tolerance: a near-singular row (an \
                     isolated splash particle, a body corner), or too few iterations; raise \
                     solver.max_iters, loosen solver.rel_tol, or set solver.on_failure = \
                     \"warn\" to go on with the last iterate"
                }
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::lattice::build;

    /// The still tank of [`crate::simulation::test_tank`] at Δx = 0.05 m, one step taken, with
    /// `spoil` applied to its fluid particle `k` (of those in the middle of the water).
    fn spoiled(spoil: impl Fn(&mut crate::particles::Particles<2>, usize)) -> (Simulation<2>, u64) {
        let (geometry, params) = crate::simulation::test_tank(0.05);
        let mut sim = Simulation::new(params, build(&geometry, 1000.0));
        sim.step().expect("the still tank steps");
        let p = &mut sim.particles;
        let middle = Vector::<2>::new(0.5, 0.2);
        let i = p
            .fluid()
            .min_by(|&a, &b| {
                (p.position[a] - middle)
                    .norm()
                    .total_cmp(&(p.position[b] - middle).norm())
            })
            .expect("fluid");
        let id = p.id[i];
        spoil(p, i);
        (sim, id)
    }

    /// A velocity that is not a number stops the next step at its blow-up guard (a NaN speed
    /// counts as infinite) before anything is computed from it, and the particle is named first.
    #[test]
    fn a_non_finite_velocity_is_a_blow_up_naming_the_particle() {
        let (mut sim, id) = spoiled(|p, i| p.velocity[i][0] = Real::NAN);
        let e = sim.step().expect_err("a NaN velocity must stop the step");
        assert!(
            matches!(e, StepError::BlowUp { speed, .. } if speed == Real::INFINITY),
            "{e}"
        );
        let named = sim.suspects(&e, 3);
        assert_eq!((named[0].id, named[0].reason), (id, "non-finite"));
    }

    /// A pressure that is not a number (the warm start of the next solve) makes the solve fail
    /// as non-finite, and the particle is named first.
    #[test]
    fn a_non_finite_pressure_stops_the_solve_naming_the_particle() {
        let (mut sim, id) = spoiled(|p, i| p.pressure[i] = Real::NAN);
        sim.params.on_solver_failure = crate::simulation::FailurePolicy::Stop;
        let e = sim.step().expect_err("a NaN pressure must stop the step");
        assert!(
            matches!(
                e,
                StepError::PressureNotConverged {
                    source: SolveError::NonFinite { .. },
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.likely_causes().contains("non-finite"));
        let named = sim.suspects(&e, 3);
        assert_eq!(named[0].reason, "non-finite", "{named:?}");
        assert!(named.iter().any(|s| s.id == id), "{named:?}");
    }

    /// A fluid particle below the top of the walls and outside the domain has gone through a
    /// wall: the step fails naming it, instead of removing it as spilled water.
    #[test]
    fn a_particle_through_a_wall_is_named() {
        let (mut sim, id) = spoiled(|p, i| p.position[i] = Vector::<2>::new(-1.5, 0.2));
        let e = sim
            .step()
            .expect_err("a particle outside the domain must stop the step");
        assert!(
            matches!(&e, StepError::ParticleLeftDomain { id: got, .. } if *got == id),
            "{e}"
        );
        let named = sim.suspects(&e, 3);
        assert_eq!((named[0].id, named[0].reason), (id, "left the domain"));
        let (body, _) = named[0].nearest_body.expect("the tank is near");
        assert_eq!(body, 0, "the nearest body is the tank");
    }

    /// A position that is not a number stops the step as a particle that left the domain.
    #[test]
    fn a_non_finite_position_is_named() {
        let (mut sim, id) = spoiled(|p, i| p.position[i][1] = Real::NAN);
        let e = sim.step().expect_err("a NaN position must stop the step");
        assert!(
            matches!(&e, StepError::ParticleLeftDomain { id: got, .. } if *got == id),
            "{e}"
        );
        let named = sim.suspects(&e, 3);
        assert_eq!(named[0].id, id, "{named:?}");
    }
}
