//! isph: hybrid-stabilized incompressible SPH.
#![warn(missing_docs)]

pub mod kernel;
pub mod math;
pub mod neighbors;
pub mod operators;
pub mod particles;
pub mod pressure;
