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

    /// Turns the velocity divergence `values[i] = (∇·u*)_i` [s⁻¹] into the source
    /// `values[i] = α (ρ0 − ρ*_i)/(ρ0 Δt²) + (1 − α) (∇·u*)_i / Δt` [s⁻²] (theory.md eq. 6.1),
    /// with the predicted density `density` [kg m⁻³]. In place: the divergence is not needed
    /// after it, and one array less is 8 bytes a particle.
    pub fn evaluate(&self, dt: Real, rho0: Real, density: &[Real], values: &mut [Real]) {
        let alpha = self.alpha();
        values
            .par_iter_mut()
            .zip(density.par_iter())
            .for_each(|(b, &rho)| {
                *b = alpha * (rho0 - rho) / (rho0 * dt * dt) + (1.0 - alpha) * *b / dt;
            });
    }
}
