//! Particles: the store (one struct of arrays for fluid, wall and dummy particles), the lattice
//! set-up of tanks and fluid blocks ([`lattice`]) and the boundary particles of solids, on the
//! lattice ([`solids`]) or along a convex solid's edges ([`fitted`]).
//!
//! All kinds share one index space because the PPE couples them in one linear system. The layout
//! is contiguous by kind, boundary first: `[walls | dummies | fluid]`. Only the fluid range is
//! ever re-ordered (by cell, for memory locality); `id` keeps each particle's stable identity.

pub mod fitted;
pub mod lattice;
pub mod solids;
mod store;
pub mod surface;

pub use store::{NewParticle, ParticleKind, Particles, ReorderScratch, NO_PARTNER};
