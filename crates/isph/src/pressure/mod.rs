//! The pressure Poisson equation: source term, assembly by particle kind, sparse storage, solve.

pub mod amg;
pub mod assemble;
pub mod csr;
pub mod projection;
pub mod solve;
pub mod source;
