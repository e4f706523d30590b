//! The method choices of a simulation ([`Method`], the `[method]` table of a case) and the
//! stabilization presets (docs/theory.md §7.5): the `stabilization` key of the case picks the source term, pressure gradient, shifting and collision model together; a case may
//! still set any of them on its own, which then overrides the preset.

use crate::boundary::{Collision, WallApproach};
use crate::boundary::{Extrapolation, WallCondition};
use crate::fluid::free_surface::{FreeSurface, SurfaceDirection, SurfacePressure, SurfaceSuction};
use crate::fluid::shifting::Shifting;
use crate::fluid::turbulence::Turbulence;
use crate::math::Real;
use crate::pressure::projection::Projection;
use crate::pressure::source::Source;
use crate::sph::operators::{Divergence, Gradient};
use serde::{Deserialize, Serialize};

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
    /// Where the surface particles put `P = 0` (eq. 6.3b).
    pub surface_pressure: SurfacePressure,
    /// Whether cut-support particles of negative pressure join the surface (eq. 4.3).
    pub surface_suction: SurfaceSuction,
    /// Wall-row formulation of the PPE.
    pub wall: WallCondition,
    /// Form of the wall rows that extrapolate from the fluid (waterline and fallback rows).
    pub wall_extrapolation: Extrapolation,
    /// How a fluid particle's approach to a wall face ends (eq. 5.4b).
    pub wall_approach: WallApproach,
    /// Density used by the Laplacian and the corrector.
    pub density: OperatorDensity,
    /// Particle shifting.
    pub shifting: Shifting,
    /// Turbulence closure (eddy viscosity).
    pub turbulence: Turbulence,
    /// Collision model for close fluid pairs.
    pub collision: Collision,
}

/// Default near-singular guard `ε_M` of the corrected gradient [-]: a particle whose moment
/// matrix has `det M < ε_M (tr M / D)^D` falls back to the standard gradient (a choice of this
/// project; docs/theory.md §3.5).
pub const DEFAULT_MOMENT_GUARD: Real = 1e-2;

/// Further solves per solve that the hybrid preset allows the suction release (eq. 4.3) [-].
pub const SUCTION_PASSES: usize = 3;

/// Stabilization preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stabilization {
    /// The hybrid scheme (default): the mixed source with a relaxation time (docs/theory.md
    /// eq. 6.1b; `α = 0.05` at the reference step), Ma (2008) corrected gradient,
    /// free-surface-aware Lind et al. (2012) shifting with the velocity-scaled coefficient of
    /// Skillen et al. (2013), the pair-collision model (Lee et al. 2011), and `P = 0` on the
    /// free surface, `Δx/2` outside the surface particles (eq. 6.3b).
    #[default]
    Hybrid,
    /// The hybrid scheme with the paper's source: the mixed source with a fixed `α = 0.05` per
    /// step (Zhang et al. 2018), whose density-invariant pressure grows as `1/Δt²`, and the
    /// paper's `P = 0` at the surface particles' centres (eq. 6.3).
    Zhang2018,
    /// The plain Shao & Lo (2003) scheme: density-invariant source, standard antisymmetric
    /// gradient, no shifting, no collision model, `P = 0` at the surface particles (eq. 6.3).
    None,
}

impl Stabilization {
    /// PPE source term of the preset.
    pub fn source(self) -> Source {
        match self {
            Stabilization::Hybrid => Source::default(),
            Stabilization::Zhang2018 => Source::Mixed { alpha: 0.05 },
            Stabilization::None => Source::DensityInvariant,
        }
    }

    /// Pressure gradient of the preset.
    pub fn gradient(self) -> Gradient {
        match self {
            Stabilization::Hybrid | Stabilization::Zhang2018 => Gradient::CorrectedMa2008,
            Stabilization::None => Gradient::StandardSph,
        }
    }

    /// Particle shifting of the preset.
    pub fn shifting(self) -> Shifting {
        match self {
            Stabilization::Hybrid | Stabilization::Zhang2018 => Shifting::default(),
            Stabilization::None => Shifting::None,
        }
    }

    /// Surface condition of the preset: `P = 0` on the surface (eq. 6.3b) for the hybrid
    /// scheme, at the surface particles' centres (eq. 6.3) for the paper's and Shao & Lo's.
    pub fn surface_pressure(self) -> SurfacePressure {
        match self {
            Stabilization::Hybrid => SurfacePressure::AtSurface {
                offset: 0.5,
                direction: SurfaceDirection::FirstMoment,
            },
            Stabilization::Zhang2018 | Stabilization::None => SurfacePressure::AtParticles,
        }
    }

    /// Suction on a cut support (eq. 4.3) of the preset: released for the hybrid scheme (at
    /// most [`SUCTION_PASSES`] further solves), held for the paper's and Shao & Lo's.
    pub fn surface_suction(self) -> SurfaceSuction {
        match self {
            Stabilization::Hybrid => SurfaceSuction::Released {
                passes: SUCTION_PASSES,
            },
            Stabilization::Zhang2018 | Stabilization::None => SurfaceSuction::Held,
        }
    }

    /// Collision model of the preset.
    pub fn collision(self) -> Collision {
        match self {
            Stabilization::Hybrid | Stabilization::Zhang2018 => Collision::default(),
            Stabilization::None => Collision::None,
        }
    }
}

impl Method {
    /// The method of a preset, with the documented defaults for every other choice.
    pub fn preset(stabilization: Stabilization) -> Method {
        Method {
            source: stabilization.source(),
            projection: Projection::default(),
            gradient: stabilization.gradient(),
            divergence: Divergence::default(),
            moment_guard: DEFAULT_MOMENT_GUARD,
            free_surface: FreeSurface::default(),
            surface_pressure: stabilization.surface_pressure(),
            surface_suction: stabilization.surface_suction(),
            wall: WallCondition::default(),
            wall_extrapolation: Extrapolation::default(),
            wall_approach: WallApproach::default(),
            density: OperatorDensity::default(),
            shifting: stabilization.shifting(),
            turbulence: Turbulence::default(),
            collision: stabilization.collision(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_differ_in_every_component() {
        let (h, n) = (
            Method::preset(Stabilization::Hybrid),
            Method::preset(Stabilization::None),
        );
        assert_eq!(h.source, Source::default());
        assert!(matches!(h.source, Source::Relaxed { .. }));
        assert_eq!(n.source, Source::DensityInvariant);
        // The paper's preset differs from the hybrid one in the source and the surface
        // condition only (where P = 0 sits, and whether a cut support may hold suction).
        let z = Method::preset(Stabilization::Zhang2018);
        assert_eq!(z.source, Source::Mixed { alpha: 0.05 });
        assert_eq!(z.surface_pressure, SurfacePressure::AtParticles);
        assert_eq!(
            Method {
                source: h.source,
                surface_pressure: h.surface_pressure,
                surface_suction: h.surface_suction,
                ..z
            },
            h
        );
        assert_ne!(h.surface_pressure, n.surface_pressure);
        assert_eq!(z.surface_suction, SurfaceSuction::Held);
        assert_ne!(h.surface_suction, n.surface_suction);
        assert_ne!(h.gradient, n.gradient);
        assert_eq!(n.shifting, Shifting::None);
        assert!(matches!(h.shifting, Shifting::Lind2012 { .. }));
        assert_eq!(n.collision, Collision::None);
        assert_ne!(h.collision, Collision::None);
    }
}
