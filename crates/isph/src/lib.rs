//! isph: hybrid-stabilized incompressible SPH.
#![warn(missing_docs)]

pub mod math;
pub mod pressure;
