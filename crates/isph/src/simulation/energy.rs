//! The fluid's mechanical energy and where it goes, stage by stage (docs/theory.md §7.6).
//!
//! With the predictor (eq. 7.1), the corrector (eq. 7.2) and the centred position update
//! (eq. 7.3), the change of `E = Σ ½ m |u|² − m g·r` over stages S2–S8 splits exactly into the
//! work of the viscous and the pressure terms, gravity cancelling:
//! ```text
//! ΔE_i = m Δt (a_ν,i − (∇P)_i/ρ_i) · ū_i,   ū_i = (u^n_i + u^{n+1}_i)/2
//! ```
//! The later stages (shifting, the collision model, the wall condition on positions, the
//! damping zones, the removal of spilled particles) change `E` by whatever they move; each
//! change is measured as `E` after the stage minus `E` before it. In a closed tank with fixed
//! walls only the viscous work (and the damping zones) should remove energy: everything else is
//! energy the discretisation creates or destroys.

use crate::math::Real;

/// Energy changes of the fluid summed over the steps since the start [J, per metre of width in
/// 2D]. A positive value is energy given to the fluid.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// Work of the viscous term (laminar and eddy viscosity), `Σ m Δt a_ν · ū`; ≤ 0 when it
    /// dissipates.
    pub viscous: Real,
    /// Work of the pressure gradient, `−Σ m Δt (∇P/ρ) · ū`; with moving walls it includes the
    /// work the walls do on the fluid.
    pub pressure: Real,
    /// Change of `E` by particle shifting with its Taylor correction of the velocity (S9).
    pub shifting: Real,
    /// Change of `E` by the collision model (eq. 5.5).
    pub collision: Real,
    /// Change of `E` by the kinematic wall condition on positions (eq. 5.4).
    pub wall: Real,
    /// Change of `E` by the damping zones (S10).
    pub damping: Real,
    /// Energy of the fluid particles removed after they spilled over a wall (S11), counted
    /// negative.
    pub removed: Real,
}

impl EnergyLedger {
    /// Energy dissipated by the viscosity, the eddy viscosity and the damping zones, and carried
    /// off by spilled particles: the deliberate sinks, counted positive \[J\].
    pub fn dissipated(&self) -> Real {
        -(self.viscous + self.damping + self.removed)
    }

    /// Energy the discretisation has created (positive) or destroyed (negative) beyond the
    /// physical sinks: the work of the pressure and the changes made by shifting, the collision
    /// model and the wall condition \[J\]. In a closed tank with fixed walls
    /// `E(t) + dissipated(t) − E(0) = numerical(t)`.
    pub fn numerical(&self) -> Real {
        self.pressure + self.shifting + self.collision + self.wall
    }
}
