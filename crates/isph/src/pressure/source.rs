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
    /// Mixed source with weight `α` on the density-invariance term (0 ≤ α ≤ 1).
    Mixed {
        /// Weight `α` [-].
        alpha: Real,
    },
}

impl Default for Source {
    /// Mixed with `α = 0.05` (method.md; docs/theory.md §10 for the α measurements).
    fn default() -> Self {
        Source::Mixed { alpha: 0.05 }
    }
}

impl Source {
    /// The density-invariance weight `α` of this formulation [-].
    pub fn alpha(&self) -> Real {
        match *self {
            Source::DivergenceFree => 0.0,
            Source::DensityInvariant => 1.0,
            Source::Mixed { alpha } => alpha,
        }
    }

    /// Fills `out[i] = α (ρ0 − ρ*_i)/(ρ0 Δt²) + (1 − α) (∇·u*)_i / Δt` [s⁻²] (theory.md eq. 6.1)
    /// from the predicted density `density` [kg m⁻³] and velocity divergence `divergence` [s⁻¹].
    pub fn evaluate(
        &self,
        dt: Real,
        rho0: Real,
        density: &[Real],
        divergence: &[Real],
        out: &mut [Real],
    ) {
        let alpha = self.alpha();
        out.par_iter_mut()
            .zip(density.par_iter().zip(divergence.par_iter()))
            .for_each(|(b, (&rho, &div))| {
                *b = alpha * (rho0 - rho) / (rho0 * dt * dt) + (1.0 - alpha) * div / dt;
            });
    }
}
