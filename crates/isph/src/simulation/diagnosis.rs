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
