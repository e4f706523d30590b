//! Adaptive time step (method.md §10; docs/theory.md §8).

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Coefficients and bounds of the time-step selection (the `[time]` keys of the case).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeStepParams {
    /// CFL coefficient `C_CFL` [-] (Shao & Lo 2003: 0.1).
    pub cfl: Real,
    /// Viscous coefficient `C_ν` [-] (Morris et al. 1997: 0.125).
    pub viscous: Real,
    /// Body-force coefficient `C_f` [-] (0.25).
    pub force: Real,
    /// Upper bound `Δt_max` [s].
    pub dt_max: Real,
    /// Velocity scale `u_ref` [m s⁻¹] that bounds `u_max` from below, `2 √(g H_ref)` (the CLI
    /// default) for a case with depth scale `H_ref`, so that water at rest does not take huge
    /// steps.
    pub velocity_scale: Real,
}

/// The limits that bound one step, and the one that binds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStep {
    /// Selected `Δt` [s].
    pub dt: Real,
    /// Which limit bound it.
    pub limit: TimeStepLimit,
}

/// The constraint that selected `Δt`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeStepLimit {
    /// `C_CFL h / max(u_max, u_ref)`.
    Cfl,
    /// `C_ν h² / ν`.
    Viscous,
    /// `C_f √(h / |f|_max)`.
    Force,
    /// `Δt_max`.
    Maximum,
}

impl TimeStepParams {
    /// `Δt = min(C_CFL h / max(u_max, u_ref), C_ν h²/ν, C_f √(h/|f|_max), Δt_max)` (eq. 8.1),
    /// with smoothing length `h` [m], fastest particle `u_max` [m s⁻¹], viscosity `ν` [m² s⁻¹] and
    /// largest non-pressure acceleration `f_max` [m s⁻²].
    pub fn select(&self, h: Real, u_max: Real, nu: Real, f_max: Real) -> TimeStep {
        let candidates = [
            (
                self.cfl * h / u_max.max(self.velocity_scale),
                TimeStepLimit::Cfl,
            ),
            (
                if nu > 0.0 {
                    self.viscous * h * h / nu
                } else {
                    Real::INFINITY
                },
                TimeStepLimit::Viscous,
            ),
            (
                if f_max > 0.0 {
                    self.force * (h / f_max).sqrt()
                } else {
                    Real::INFINITY
                },
                TimeStepLimit::Force,
            ),
            (self.dt_max, TimeStepLimit::Maximum),
        ];
        let (dt, limit) =
            candidates
                .into_iter()
                .fold((Real::INFINITY, TimeStepLimit::Maximum), |best, c| {
                    if c.0 < best.0 {
                        c
                    } else {
                        best
                    }
                });
        TimeStep { dt, limit }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_limit_binds() {
        let p = TimeStepParams {
            cfl: 0.1,
            viscous: 0.125,
            force: 0.25,
            dt_max: 1e-3,
            velocity_scale: 1.0,
        };
        let h = 0.01;
        let s = p.select(h, 0.5, 1e-6, 9.81);
        assert_eq!(s.limit, TimeStepLimit::Cfl);
        assert!(
            (s.dt - 0.1 * 0.01 / 1.0).abs() < 1e-15,
            "u_ref bounds u_max from below"
        );
        let fast = p.select(h, 5.0, 1e-6, 9.81);
        assert!((fast.dt - 0.1 * 0.01 / 5.0).abs() < 1e-15);
        let viscous = p.select(h, 0.5, 1.0, 9.81);
        assert_eq!(viscous.limit, TimeStepLimit::Viscous);
        let slow = TimeStepParams { dt_max: 1e-5, ..p }.select(h, 0.0, 0.0, 0.0);
        assert_eq!(slow.limit, TimeStepLimit::Maximum);
    }
}
