//! The pressure Poisson equation: source term, assembly by particle kind, the solver settings.
//! The sparse storage and the solver itself are the `isph-linalg` crate, re-exported here as
//! [`csr`] and [`amg`] under their earlier paths.

pub mod assemble;
pub mod projection;
pub mod solve;
pub mod source;

pub use isph_linalg::{amg, csr};
