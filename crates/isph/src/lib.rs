//! isph: hybrid-stabilized incompressible SPH (Zhang et al. 2018) for free-surface water flows.
//!
//! The library holds the physics and numerics only: particles, kernel, neighbour search,
//! operators, the pressure Poisson equation and the projection step. Case files, output formats
//! and the command line live in `isph-cli`. The discrete equations are numbered in
//! `docs/theory.md`; each operator's documentation gives its equation and reference.
//!
//! ```
//! use isph::math::Vector;
//! use isph::particles::lattice::{build, Aabb, FluidBlock, Geometry};
//! let geometry = Geometry::<2> {
//!     spacing: 0.05,
//!     tank: Aabb { min: Vector::<2>::new(0.0, 0.0), max: Vector::<2>::new(1.0, 1.0) },
//!     dummy_layers: 3,
//!     fluid: vec![FluidBlock {
//!         region: Aabb { min: Vector::<2>::new(0.0, 0.0), max: Vector::<2>::new(1.0, 0.5) },
//!         velocity: Vector::<2>::zeros(),
//!     }],
//!     paddle: None,
//!     solids: Vec::new(),
//!     fitted_clearance: isph::particles::fitted::FITTED_FLUID_CLEARANCE,
//! };
//! let particles = build(&geometry, 1000.0);
//! assert_eq!(particles.fluid().len(), 20 * 10);
//! ```
#![warn(missing_docs)]

pub mod bodies;
pub mod boundary;
pub mod fluid;
pub mod math;
pub mod neighbors;
pub mod particles;
pub mod pressure;
pub mod probes;
pub mod scene;
pub mod simulation;
pub mod sph;
pub mod waves;
