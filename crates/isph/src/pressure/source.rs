//! The mixed PPE source term (Zheng, Ma & Duan 2014; Zhang et al. 2018), docs/theory.md §6.1.

use crate::math::Real;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The PPE source (right-hand side) formulation (the `source` key of the case).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Source {
    /// Divergence-free projection, Cummins & Rudman (1999): `b = ∇·u*/Δt` (α = 0).
    DivergenceFree,
    /// Density invariance, Shao & Lo (2003): `b = (ρ0 − ρ*)/(ρ0 Δt²)` (α = 1).
    DensityInvariant,
    /// Mixed source with a fixed weight `α` per step on the density-invariance term (0 ≤ α ≤ 1),
    /// Zhang et al. (2018).
    Mixed {
        /// Weight `α` [-].
        alpha: Real,
    },
    /// Mixed source whose density-invariance weight follows a relaxation time instead of the
    /// step: `α = min(1, (Δt/τ)²)`, `τ = c_τ h/u_ref` (theory.md eq. 6.1b).
    Relaxed {
        /// `c_τ`, the relaxation time in units of `h/u_ref` [-] (0.447).
        time: Real,
    },
    /// Mixed source whose relaxation time follows gravity instead of the velocity scale:
    /// `α = min(1, (Δt/τ)²)`, `τ = c_g √(h/|g|)` (theory.md eq. 6.1c).
    GravityRelaxed {
        /// `c_g`, the relaxation time in units of `√(h/|g|)` [-].
        time: Real,
    },
}

/// The time units a relaxation time is given in \[s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeUnits {
    /// `h/u_ref`: the time a particle at the velocity scale takes to cross a smoothing length
    /// \[s\] ([`Source::Relaxed`]).
    pub crossing: Real,
    /// `√(h/|g|)`: the time in which gravity moves water from rest by about a smoothing length
    /// \[s\] ([`Source::GravityRelaxed`]).
    pub gravity: Real,
}

impl TimeUnits {
    /// The units of smoothing length `h` \[m\], velocity scale `u_ref` \[m/s\] and gravity
    /// `|g|` \[m/s²\] (a case without gravity has no gravity unit: infinite).
    pub fn new(h: Real, u_ref: Real, g: Real) -> Self {
        Self {
            crossing: h / u_ref,
            gravity: if g > 0.0 {
                (h / g).sqrt()
            } else {
                Real::INFINITY
            },
        }
    }
}

/// `c_τ` of the default [`Source::Relaxed`]: `0.1/√0.05`, so that at the CFL step of a slow
/// flow (`Δt = 0.1 h/u_ref`, the velocity floor binding) `α` is the paper's 0.05.
pub const DEFAULT_RELAXATION_TIME: Real = 0.447_213_595_499_958;

impl Default for Source {
    /// Relaxed, `c_τ = 0.447` (docs/theory.md §6.1 and §10).
    fn default() -> Self {
        Source::Relaxed {
            time: DEFAULT_RELAXATION_TIME,
        }
    }
}

impl Source {
    /// The density-invariance weight `α` [-] of this formulation at step `dt` \[s\], with the
    /// time units `units` of the relaxed sources.
    pub fn alpha(&self, dt: Real, units: TimeUnits) -> Real {
        match *self {
            Source::DivergenceFree => 0.0,
            Source::DensityInvariant => 1.0,
            Source::Mixed { alpha } => alpha,
            Source::Relaxed { time } => (dt / (time * units.crossing)).powi(2).min(1.0),
            Source::GravityRelaxed { time } => (dt / (time * units.gravity)).powi(2).min(1.0),
        }
    }

    /// Turns the velocity divergence `values[i] = (∇·u*)_i` [s⁻¹] into the source
    /// `values[i] = α (ρ0 − ρ*_i)/(ρ0 Δt²) + (1 − α) (∇·u*)_i / Δt` [s⁻²] (theory.md eqs. 6.1,
    /// 6.1b–c), with `α` from [`Source::alpha`] at `dt` and `units` and the predicted
    /// density `density` [kg m⁻³]. In place: the divergence is not needed after it, and one
    /// array less is 8 bytes a particle.
    pub fn evaluate(
        &self,
        dt: Real,
        units: TimeUnits,
        rho0: Real,
        density: &[Real],
        values: &mut [Real],
    ) {
        let alpha = self.alpha(dt, units);
        values
            .par_iter_mut()
            .zip(density.par_iter())
            .for_each(|(b, &rho)| {
                *b = alpha * (rho0 - rho) / (rho0 * dt * dt) + (1.0 - alpha) * *b / dt;
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The relaxed weight is the paper's α = 0.05 at the reference step `0.1 h/u_ref`, and its
    /// density-invariant term `α (ρ0 − ρ*)/(ρ0 Δt²)` does not change when the step halves.
    #[test]
    fn relaxed_density_term_does_not_grow_as_the_step_shrinks() {
        let (h, u_ref, rho0) = (0.012, 2.0, 1000.0);
        let units = TimeUnits::new(h, u_ref, 9.81);
        let unit = units.crossing;
        let relaxed = Source::default();
        assert!((relaxed.alpha(0.1 * unit, units) - 0.05).abs() < 1e-12);
        let term = |source: Source, dt: Real| {
            let mut b = [0.0];
            source.evaluate(dt, units, rho0, &[1001.0], &mut b);
            b[0]
        };
        let dt = 0.1 * unit;
        let (big, small) = (term(relaxed, dt), term(relaxed, 0.5 * dt));
        assert!((small / big - 1.0).abs() < 1e-12, "{big} {small}");
        let paper = Source::Mixed { alpha: 0.05 };
        assert!((term(paper, dt) / big - 1.0).abs() < 1e-12);
        assert!((term(paper, 0.5 * dt) / term(paper, dt) - 4.0).abs() < 1e-12);
        // Capped at the density-invariant source.
        assert_eq!(relaxed.alpha(10.0 * unit, units), 1.0);
    }

    /// The gravity-relaxed weight does not see the velocity scale: the same α for any `u_ref`,
    /// `(Δt/(c_g √(h/g)))²`.
    #[test]
    fn gravity_relaxed_weight_ignores_the_velocity_scale() {
        let source = Source::GravityRelaxed { time: 0.2 };
        let (h, g, dt): (Real, Real, Real) = (0.024, 9.81, 1e-3);
        let expected = (dt / (0.2 * (h / g).sqrt())).powi(2);
        for u_ref in [1.0, 2.0, 4.43] {
            let a = source.alpha(dt, TimeUnits::new(h, u_ref, g));
            assert!((a - expected).abs() < 1e-15, "u_ref {u_ref}: {a}");
        }
        // Without gravity there is no density term.
        assert_eq!(source.alpha(dt, TimeUnits::new(h, 2.0, 0.0)), 0.0);
    }
}
