//! Case files (TOML): the schema with its defaults and units, loading with errors that name the
//! file, line and field, and the translation into the library's geometry and parameters.

use crate::structures::{DampingSpec, StructureSpec, TankMotionSpec, WavemakerSpec};
use isph::bodies::Coupling;
use isph::boundary::{Collision, WallApproach};
use isph::boundary::{Extrapolation, WallCondition};
use isph::fluid::free_surface::{FreeSurface, SurfacePressure, SurfaceSuction};
use isph::fluid::shifting::Shifting;
use isph::fluid::time_step::TimeStepParams;
use isph::fluid::turbulence::Turbulence;
use isph::math::{Real, Vector};
use isph::particles::lattice::{Aabb, FluidBlock, Geometry};
use isph::pressure::projection::Projection;
use isph::pressure::solve::{self, Preconditioner, SolverParams};
use isph::pressure::source::Source;
use isph::probes::Probe;
use isph::scene::{self, Scene, SceneBodies};
use isph::simulation::Stabilization;
use isph::simulation::{FailurePolicy, Method, OperatorDensity, Packing, Params, Simulation};
use isph::sph::operators::{Divergence, Gradient};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A whole case file. Every key is documented with its unit and default in the README.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Spatial dimension (2; 3 is reserved for the 3D runner).
    pub dimension: usize,
    /// Free text shown by `isph check` and in outputs.
    #[serde(default)]
    pub title: String,
    /// Simulated end time \[s\].
    pub end_time: Real,
    /// Interval between outputs (VTK frames and probe rows) \[s\]. Default: end_time / 100.
    pub output_interval: Option<Real>,
    /// Fluid properties and gravity.
    #[serde(default)]
    pub fluid: FluidProps,
    /// Particle resolution.
    pub particles: ParticleSpec,
    /// The tank (open-topped box).
    pub tank: BoxSpec,
    /// Fluid regions to fill (at least one).
    pub fluid_region: Vec<RegionSpec>,
    /// Time-step control.
    #[serde(default)]
    pub time: TimeSpec,
    /// PPE solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// Coupling of floating bodies with the pressure solve.
    #[serde(default)]
    pub coupling: CouplingSpec,
    /// Method choices.
    #[serde(default)]
    pub method: MethodSpec,
    /// Output settings.
    #[serde(default)]
    pub output: OutputSpec,
    /// Probes.
    #[serde(default)]
    pub probes: ProbeSpecs,
    /// A wavemaker paddle in place of the tank's min-x wall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wavemaker: Option<WavemakerSpec>,
    /// A prescribed motion of the whole tank (sloshing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tank_motion: Option<TankMotionSpec>,
    /// Structures (fixed, prescribed or floating).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structure: Vec<StructureSpec>,
    /// Damping zones for wave absorption.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub damping: Vec<DampingSpec>,
    /// Folder of the case file: motion tables are read relative to it (not a case key).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// `[fluid]`: fluid properties and gravity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidProps {
    /// Rest density ρ0 [kg m⁻³], in [1, 10⁵] (air to beyond mercury). Default 1000.
    pub density: Real,
    /// Kinematic viscosity ν [m² s⁻¹]. Default 1.0e-6 (water).
    pub viscosity: Real,
    /// Gravity vector g [m s⁻²]; the last axis is vertical. Its vertical component must point
    /// down (negative) and |g| lie in (0, 100] m s⁻², unless `allow_unusual_gravity`. Default
    /// [0, −9.81].
    pub gravity: Vec<Real>,
    /// Accept any finite gravity (upward, zero, or stronger than 100 m s⁻²). Default false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub allow_unusual_gravity: bool,
}

/// Largest gravity accepted without `allow_unusual_gravity` [m s⁻²]: about 10 g.
pub const MAX_USUAL_GRAVITY: Real = 100.0;

impl Default for FluidProps {
    fn default() -> Self {
        Self {
            density: scene::WATER_DENSITY,
            viscosity: scene::WATER_VISCOSITY,
            gravity: vec![0.0, -scene::GRAVITY],
            allow_unusual_gravity: false,
        }
    }
}

/// `[particles]`: resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Particle spacing Δx \[m\] (required).
    pub spacing: Real,
    /// Smoothing ratio h/Δx [-], in [1.0, 2.0]. Default 1.2.
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_ratio: Real,
    /// Packing of the fluid before the first step (docs/theory.md eq. 12.1d):
    /// `{ passes = N, coefficient = A }`, `passes` in [1, 10 000], `A` in (0, 0.2] (0.1).
    /// Default: none (the lattice as built).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing: Option<Packing>,
}

fn default_smoothing_ratio() -> Real {
    scene::DEFAULT_SMOOTHING_RATIO
}

/// An axis-aligned box by its corners \[m\].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower corner \[m\].
    pub min: Vec<Real>,
    /// Upper corner \[m\].
    pub max: Vec<Real>,
}

/// `[[fluid_region]]`: a box of fluid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Lower corner \[m\].
    pub min: Vec<Real>,
    /// Upper corner \[m\].
    pub max: Vec<Real>,
    /// Initial velocity [m s⁻¹]. Default zero.
    pub velocity: Option<Vec<Real>>,
}

/// `[time]`: time-step control (docs/theory.md §8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeSpec {
    /// CFL coefficient C_CFL [-], in (0, 0.5]. Default 0.1 (Shao & Lo 2003); above it the
    /// validation has not been passed (docs/theory.md §10, docs/convergence.md).
    pub cfl: Real,
    /// Viscous coefficient C_ν [-]. Default 0.125 (Morris et al. 1997).
    pub viscous: Real,
    /// Body-force coefficient C_f [-]. Default 0.25.
    pub force: Real,
    /// Largest time step Δt_max \[s\]. Default 1e-3.
    pub dt_max: Real,
    /// Velocity scale u_ref [m s⁻¹]: the floor below and the blow-up guard (50 u_ref). Default
    /// 2 √(g H) with H the height of the tallest fluid region.
    pub velocity_scale: Option<Real>,
    /// Velocity floor φ [-], in [0, 1]: the CFL limit uses max(u_max, φ u_ref). Default 1 (water
    /// at rest steps as a dam-break flow of depth H would); 0 takes the real u_max, and then
    /// `surface_mode = 0.0125` keeps water at rest stable (docs/theory.md §8, §10).
    pub velocity_floor: Real,
    /// Surface-mode coefficient C_s [-], in [1e-4, 1]: Δt ≤ C_s √(h/|g|). Water at rest grows a
    /// particle-scale surface mode above C_s ≈ 0.015 (measured, docs/theory.md §10). Default 1,
    /// which leaves it to Δt_max: the smaller steps it gives made floating bodies fail (§10).
    pub surface_mode: Real,
}

impl Default for TimeSpec {
    fn default() -> Self {
        let d = TimeStepParams::standard(0.0);
        Self {
            cfl: d.cfl,
            viscous: d.viscous,
            force: d.force,
            dt_max: d.dt_max,
            velocity_scale: None,
            velocity_floor: d.velocity_floor,
            surface_mode: d.surface_mode,
        }
    }
}

/// `[solver]`: PPE solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// Relative residual tolerance ‖b − Ax‖/‖b‖ [-], in [1e-15, 0.1]. Default 1e-8 with the AMG
    /// preconditioner, 1e-7 with Jacobi (docs/theory.md §6.5: over an ensemble of perturbed
    /// dam breaks 1e-10 gave the same impact pressures as 1e-8, and 1e-7 lost a pressure plateau
    /// once in six; Jacobi at 1e-8 costs hundreds of iterations more).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rel_tol: Option<Real>,
    /// Absolute residual floor (row-scaled system) \[Pa\]. Default 1e-9.
    pub abs_tol: Real,
    /// Iteration cap. Default 2000.
    pub max_iters: usize,
    /// `"warn"` (report and go on) or `"stop"` (stop with a diagnosis) when the cap is reached.
    pub on_failure: FailurePolicy,
    /// `{ amg = { rebuild_interval = K, coarsening = C } }`: an algebraic-multigrid V-cycle, the
    /// hierarchy rebuilt every K solves, K in [1, 1000]; C is `"smoothed_aggregation"` (ours,
    /// parallel, allocation-free; the default) or `"ruge_stuben"` (`algebra_linear`'s, serial,
    /// allocates in every V-cycle). Or `"jacobi"` (no setup; iterations grow with the
    /// resolution). Default `{ amg = { rebuild_interval = 10 } }` (docs/theory.md §6.5).
    pub preconditioner: Preconditioner,
}

impl Default for SolverSpec {
    fn default() -> Self {
        let d = solve::default_params();
        Self {
            rel_tol: None,
            abs_tol: d.abs_tol,
            max_iters: d.max_iters,
            on_failure: FailurePolicy::default(),
            preconditioner: d.preconditioner,
        }
    }
}

impl SolverSpec {
    /// The relative tolerance, given or the preconditioner's default
    /// ([`solve::default_rel_tol`]).
    pub fn rel_tol(&self) -> Real {
        self.rel_tol
            .unwrap_or_else(|| solve::default_rel_tol(self.preconditioner))
    }
}

/// `[coupling]`: floating bodies and the pressure solve (docs/theory.md eq. 12.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingSpec {
    /// Converged when the body acceleration changes by less than this times |g| [-], in
    /// (0, 0.1]. Default 1e-4.
    pub tolerance: Real,
    /// Extra pressure solves per step, in [0, 200]; 0 is the explicit (staggered) coupling: the
    /// acceleration comes from the load of the one solve, which the predicted motion entered.
    /// Default 30.
    pub max_iterations: usize,
}

impl Default for CouplingSpec {
    fn default() -> Self {
        let c = isph::bodies::Coupling::default();
        Self {
            tolerance: c.tolerance,
            max_iterations: c.max_iterations,
        }
    }
}

/// `[method]`: numerical method choices (docs/theory.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MethodSpec {
    /// Stabilization preset: `"hybrid"` (default) or `"none"` (plain Shao & Lo 2003). It sets
    /// `source`, `gradient`, `shifting` and `collision` where the case leaves them out.
    pub stabilization: Stabilization,
    /// PPE source: `"divergence_free"`, `"density_invariant"` or `{ mixed = { alpha = 0.05 } }`
    /// (hybrid preset).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<Source>,
    /// Projection: `"approximate"` (default) or `{ exact = { laplacian_weight = 0.1 } }`
    /// (eq. 6.7; it uses the symmetric gradient and the Monaghan divergence).
    pub projection: Projection,
    /// Pressure gradient: `"corrected_ma2008"` (hybrid preset) or `"standard_sph"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gradient: Option<Gradient>,
    /// Velocity divergence in the source: `"monaghan1994"` (default) or `"corrected"`.
    pub divergence: Divergence,
    /// Guard ε_M of the corrected gradient [-], in (0, 1). Default 0.01.
    pub moment_guard: Real,
    /// Free surface: `{ mixed = { beta1 = 0.85, beta2 = 0.97, gamma_f = 0.1 } }` (default; add
    /// `gamma_dense = 0.15` for the first-moment test above β2) or
    /// `{ density_only = { threshold = 0.99 } }`.
    pub free_surface: FreeSurface,
    /// Where the surface particles put `P = 0`: `{ at_surface = { offset = 0.5 } }` (`Δx/2`
    /// outside them, eq. 6.3b; hybrid preset with the approximate projection) or
    /// `"at_particles"` (the paper's; the default with the exact projection).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_pressure: Option<SurfacePressure>,
    /// Suction on a cut support (eq. 4.3): `{ released = { passes = 3 } }` (hybrid preset with
    /// the approximate projection: a fluid particle of cut support whose solved pressure is
    /// negative joins the surface and the PPE is solved again) or `"held"` (the paper's; the
    /// default with the exact projection).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_suction: Option<SurfaceSuction>,
    /// Wall rows: `"neumann_gradient"` (default), `"extrapolation"`, `"laplacian_row"`.
    pub wall_condition: WallCondition,
    /// Extrapolated wall rows (waterline, fallback): `"hydrostatic"` (default) or `"normal"`.
    pub wall_extrapolation: Extrapolation,
    /// How a particle's approach to a wall ends (eq. 5.4b): `"stopped"` (default; its velocity
    /// into the wall is removed in the step it reaches the clearance) or
    /// `{ relaxed = { time = 0.447 } }` (its speed towards the face is at most the gap left
    /// over `τ = time · h/u_ref`).
    pub wall_approach: WallApproach,
    /// Density in the Laplacian and the corrector: `"rest"` (default) or `"predicted"`.
    pub density: OperatorDensity,
    /// Particle shifting: `"none"`, `{ lind2012 = { diffusion = { velocity = { a = 2.0 } },
    /// r = 0.2, n = 4, div_r_threshold = 1.5, max_shift = 0.2 } }` (hybrid preset) or
    /// `{ khayyer2017_ops = { diffusion = …, r = 0.2, n = 4, splash_lambda = 0.2,
    /// max_shift = 0.2 } }`; `diffusion` is `{ velocity = { a } }` or `{ constant = { a } }`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shifting: Option<Shifting>,
    /// Turbulence: `{ sps = { smagorinsky = 0.12 } }` (default; Shao & Lo 2003) or `"none"`.
    pub turbulence: Turbulence,
    /// Collision model: `{ pairwise = { distance = 0.5, restitution = 0.2 } }` (hybrid preset)
    /// or `"none"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision: Option<Collision>,
    /// Re-order fluid particles by cell every this many steps (0 = never). Default 50.
    pub reorder_interval: usize,
}

impl Default for MethodSpec {
    fn default() -> Self {
        Self {
            stabilization: Stabilization::default(),
            source: None,
            projection: Projection::default(),
            gradient: None,
            divergence: Divergence::default(),
            moment_guard: isph::simulation::DEFAULT_MOMENT_GUARD,
            free_surface: FreeSurface::default(),
            surface_pressure: None,
            surface_suction: None,
            wall_condition: WallCondition::default(),
            wall_extrapolation: Extrapolation::default(),
            wall_approach: WallApproach::default(),
            density: OperatorDensity::default(),
            shifting: None,
            turbulence: Turbulence::default(),
            collision: None,
            reorder_interval: isph::simulation::DEFAULT_REORDER_INTERVAL,
        }
    }
}

impl MethodSpec {
    /// PPE source: the case's, else the preset's.
    pub fn source(&self) -> Source {
        self.source.unwrap_or_else(|| self.stabilization.source())
    }

    /// Pressure gradient: the case's, else the preset's.
    pub fn gradient(&self) -> Gradient {
        self.gradient
            .unwrap_or_else(|| self.stabilization.gradient())
    }

    /// Shifting: the case's, else the preset's.
    pub fn shifting(&self) -> Shifting {
        self.shifting
            .unwrap_or_else(|| self.stabilization.shifting())
    }

    /// Collision model: the case's, else the preset's.
    pub fn collision(&self) -> Collision {
        self.collision
            .unwrap_or_else(|| self.stabilization.collision())
    }

    /// Surface condition: the case's, else the preset's; `P = 0` at the particles with the exact
    /// projection, whose rows keep it there (docs/theory.md §6.6).
    pub fn surface_pressure(&self) -> SurfacePressure {
        match (self.surface_pressure, self.projection) {
            (Some(s), _) => s,
            (None, Projection::Exact { .. }) => SurfacePressure::AtParticles,
            (None, Projection::Approximate) => self.stabilization.surface_pressure(),
        }
    }

    /// Suction on a cut support: the case's, else the preset's; held with the exact projection,
    /// whose rows keep `P = 0` at the surface particles (docs/theory.md §6.6).
    pub fn surface_suction(&self) -> SurfaceSuction {
        match (self.surface_suction, self.projection) {
            (Some(s), _) => s,
            (None, Projection::Exact { .. }) => SurfaceSuction::Held,
            (None, Projection::Approximate) => self.stabilization.surface_suction(),
        }
    }
}

/// `[output]`: what is written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Write VTK particle frames (`particles_NNNNN.vtu` and `particles.pvd`). Default true.
    pub vtk: bool,
    /// Include boundary (wall and dummy) particles in the VTK frames. Default true.
    pub vtk_boundary: bool,
    /// Write a checkpoint every this many simulated seconds \[s\], > 0 (at the first restart
    /// point after each multiple: at most `method.reorder_interval` steps later). Default:
    /// none. `isph run --restart OUT` continues from the newest one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_interval: Option<Real>,
    /// Also write a checkpoint every this many seconds of wall-clock time \[s\], > 0. Default:
    /// none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_wall_interval: Option<Real>,
    /// How many checkpoints to keep (older ones are deleted), ≥ 1. Default 2.
    pub checkpoints_kept: usize,
}

/// Checkpoints kept by default (the newest and the one before it, should the newest be the
/// state of a step that already went wrong).
pub const DEFAULT_CHECKPOINTS_KEPT: usize = 2;

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            vtk: true,
            vtk_boundary: true,
            checkpoint_interval: None,
            checkpoint_wall_interval: None,
            checkpoints_kept: DEFAULT_CHECKPOINTS_KEPT,
        }
    }
}

/// `[probes]`: measurement points, each a column of `probes.csv` headed by its name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ProbeSpecs {
    /// `[[probes.pressure]]`: pressure \[Pa\] at a point.
    pub pressure: Vec<PressureProbe>,
    /// `[[probes.elevation]]`: free-surface elevation \[m\] at a horizontal station.
    pub elevation: Vec<ElevationProbe>,
    /// `[[probes.front]]`: surge-front position \[m\].
    pub front: Vec<FrontProbe>,
}

/// A pressure probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureProbe {
    /// Column name in `probes.csv`.
    pub name: String,
    /// Point \[m\]; inside the tank (faces included). A point on a tank face or on the surface of
    /// a fixed structure is a wall sensor, read from the wall particles (docs/theory.md
    /// eq. 9.1b); elsewhere the pressure is interpolated from the fluid particles (eq. 9.1).
    pub position: Vec<Real>,
    /// Size of a wall sensor (diameter or side) \[m\], ≥ 0; the reading is the mean over it.
    /// Only for a wall sensor. Default 0 (a point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_size: Option<Real>,
    /// Name of a structure the probe is fixed to and moves with. `position` is then in body
    /// coordinates \[m\]: about the structure's reference point (the centroid of a floating body
    /// of uniform density), in its axes at rest. A point on the structure's surface is a sensor
    /// read from its wall particles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<String>,
}

impl PressureProbe {
    /// Whether the probe lies on a face of the tank `[min, max]` (then it is a wall sensor).
    pub fn on_wall(&self, min: &[Real], max: &[Real]) -> bool {
        let tol = 1e-9 * (1.0 + max.iter().chain(min).map(|v| v.abs()).fold(0.0, Real::max));
        self.position
            .iter()
            .zip(min.iter().zip(max))
            .any(|(x, (lo, hi))| (x - lo).abs() <= tol || (x - hi).abs() <= tol)
    }
}

/// A free-surface elevation gauge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElevationProbe {
    /// Column name in `probes.csv`.
    pub name: String,
    /// Horizontal coordinate(s) of the station \[m\] (D − 1 values); inside the tank.
    pub x: Vec<Real>,
}

/// A surge-front tracker (furthest fluid along the first axis).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontProbe {
    /// Column name in `probes.csv`.
    pub name: String,
    /// Only fluid below this height counts \[m\]. Default: tank bottom + a tenth of the tallest
    /// fluid region.
    pub max_height: Option<Real>,
    /// Minimum fluid neighbours of a counted particle (ignores droplets). Default 3.
    #[serde(default = "default_min_neighbors")]
    pub min_neighbors: usize,
    /// Compare with Martin & Moyce (1952): give the column width a \[m\] and the back wall position
    /// \[m\]; the run then writes `<name>_martin_moyce.png` and `<name>_martin_moyce.csv`.
    pub martin_moyce: Option<MartinMoyce>,
}

fn default_min_neighbors() -> usize {
    3
}

/// Normalisation of a front against Martin & Moyce (1952): `Z = (x − wall)/a`, `T = t√(2g/a)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MartinMoyce {
    /// Column width a \[m\].
    pub column_width: Real,
    /// Position of the back wall the front is measured from \[m\].
    pub wall: Real,
}

/// A case-file error: which file, line and field, and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{file}: cannot read the case file: {cause}")]
    Io {
        /// Path of the file.
        file: PathBuf,
        /// Cause (shown in the message, so not chained a second time).
        cause: std::io::Error,
    },
    /// TOML syntax, unknown key, wrong type or missing key.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// Path of the file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said (it names the key and the expected type or the valid keys).
        message: String,
    },
    /// A value outside its allowed range, or an inconsistent case.
    #[error("{file}:{line}: field `{field}`: {message}")]
    Invalid {
        /// Path of the file.
        file: PathBuf,
        /// 1-based line of the field (or of its table).
        line: usize,
        /// Dotted path of the field.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// A loaded and checked case, with its source text.
#[derive(Clone, Debug)]
pub struct LoadedCase {
    /// The case, with defaults filled in.
    pub case: Case,
    /// Where it came from (`<embedded>` for the default case).
    pub file: PathBuf,
    /// Short name (file stem), used for the default output folder.
    pub name: String,
}

/// The embedded default case: the Martin & Moyce (1952) dam break (`cases/dam_break_2d.toml`).
pub const DEFAULT_CASE: &str = include_str!("../../../cases/dam_break_2d.toml");

/// Largest case file read \[bytes\]: the shipped cases are under 4 kB.
pub const MAX_CASE_BYTES: u64 = 1 << 20;

/// Reads and checks a case file (a regular file of at most [`MAX_CASE_BYTES`]).
pub fn load(path: &Path) -> Result<LoadedCase, CaseError> {
    let io = |cause: std::io::Error| CaseError::Io {
        file: path.to_path_buf(),
        cause,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a case file is a TOML text file; this is a folder, a device or a pipe)",
        )));
    }
    if meta.len() > MAX_CASE_BYTES {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} bytes, more than the {} a case file may have (case files are a few kB; tables of data belong in their own CSV files)",
                meta.len(),
                MAX_CASE_BYTES
            ),
        )));
    }
    let mut text = String::new();
    std::io::Read::read_to_string(
        &mut std::io::Read::take(std::fs::File::open(path).map_err(io)?, MAX_CASE_BYTES + 1),
        &mut text,
    )
    .map_err(io)?;
    if text.len() as u64 > MAX_CASE_BYTES {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("grew beyond {MAX_CASE_BYTES} bytes while it was read"),
        )));
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    parse(&text, path, &name)
}

/// Parses and checks case text; `file` is used in messages only.
pub fn parse(text: &str, file: &Path, name: &str) -> Result<LoadedCase, CaseError> {
    let mut case: Case = toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((1, 1));
        CaseError::Parse {
            file: file.to_path_buf(),
            line,
            column,
            message: e.message().trim().to_string(),
        }
    })?;
    case.base_dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let loaded = LoadedCase {
        case,
        file: file.to_path_buf(),
        name: name.to_string(),
    };
    crate::check::validate(&loaded, text)?;
    Ok(loaded)
}

/// 1-based line and column of byte offset `at` in `text`.
pub fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// 1-based line of a dotted field path (`tank.max`, `fluid_region.0.min`, `probes.front.1.name`)
/// in the TOML source: the line of the deepest part of the path that is present (a defaulted
/// field points at its table, or line 1).
pub fn field_line(text: &str, path: &str) -> usize {
    use toml::de::{DeTable, DeValue};
    let Ok(root) = DeTable::parse(text) else {
        return 1;
    };
    let mut line = 1;
    let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
    let mut value: Option<&toml::Spanned<DeValue<'_>>> = None;
    for part in path.split('.') {
        let next = if let Some(t) = table {
            t.iter()
                .find(|(k, _)| k.get_ref().as_ref() == part)
                .map(|(k, v)| {
                    line = line_column(text, k.span().start).0;
                    v
                })
        } else if let (Some(v), Ok(index)) = (value, part.parse::<usize>()) {
            match v.get_ref() {
                DeValue::Array(items) => items.get(index).inspect(|item| {
                    line = line_column(text, item.span().start).0;
                }),
                _ => None,
            }
        } else {
            None
        };
        let Some(v) = next else { break };
        value = Some(v);
        table = match v.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    line
}

/// A case in library types, with what the run loop needs besides the simulation.
pub struct Resolved {
    /// The scene the simulation is built from.
    pub scene: Scene,
    /// Its rigid bodies (tank, paddle, structures), with the travels that size the domain.
    pub flume: SceneBodies,
    /// Geometry to fill.
    pub geometry: Geometry<2>,
    /// Simulation parameters.
    pub params: Params<2>,
    /// Output interval \[s\].
    pub output_interval: Real,
}

/// A `D`-vector from a checked case slice (lengths were validated).
pub fn vector<const D: usize>(v: &[Real]) -> Vector<D> {
    Vector::<D>::from_fn(|c, _| v[c])
}

impl Case {
    /// Output interval with its default \[s\].
    pub fn output_interval(&self) -> Real {
        self.output_interval.unwrap_or(self.end_time / 100.0)
    }

    /// `|g|` [m s⁻²].
    pub fn gravity_magnitude(&self) -> Real {
        self.fluid
            .gravity
            .iter()
            .map(|x| x * x)
            .sum::<Real>()
            .sqrt()
    }

    /// The tank box \[m\] (2D).
    pub fn tank_box(&self) -> Aabb<2> {
        Aabb {
            min: vector::<2>(&self.tank.min),
            max: vector::<2>(&self.tank.max),
        }
    }

    /// The fluid regions as fluid blocks (2D).
    pub fn fluid_blocks(&self) -> Vec<FluidBlock<2>> {
        self.fluid_region
            .iter()
            .map(|r| FluidBlock {
                region: Aabb {
                    min: vector::<2>(&r.min),
                    max: vector::<2>(&r.max),
                },
                velocity: r
                    .velocity
                    .as_deref()
                    .map_or(Vector::<2>::zeros(), vector::<2>),
            })
            .collect()
    }

    /// Height of the tallest fluid region \[m\] (the depth scale H; [`scene::fluid_depth`]).
    pub fn depth_scale(&self) -> Real {
        scene::fluid_depth(&self.tank_box(), &self.fluid_blocks())
    }

    /// Default height below which a front tracker counts fluid \[m\]
    /// ([`scene::default_front_height`]).
    pub fn default_front_height(&self) -> Real {
        scene::default_front_height(&self.tank_box(), self.depth_scale())
    }

    /// The method of the case: the preset's, with the choices the case makes itself.
    pub fn method(&self) -> Method {
        let m = &self.method;
        Method {
            source: m.source(),
            projection: m.projection,
            gradient: m.gradient(),
            divergence: m.divergence,
            moment_guard: m.moment_guard,
            free_surface: m.free_surface,
            surface_pressure: m.surface_pressure(),
            surface_suction: m.surface_suction(),
            wall: m.wall_condition,
            wall_extrapolation: m.wall_extrapolation,
            wall_approach: m.wall_approach,
            density: m.density,
            shifting: m.shifting(),
            turbulence: m.turbulence,
            collision: m.collision(),
        }
    }

    /// The case as a scene (2D). Fails only if a motion table cannot be read (the message
    /// names the table file, line and column).
    pub fn scene(&self) -> Result<Scene, String> {
        let flume = crate::structures::resolve(self, &self.base_dir.join("case.toml"))
            .map_err(|e| e.to_string())?;
        let dx = self.particles.spacing;
        let tank = self.tank_box();
        let t = &self.time;
        let mut scene = Scene {
            spacing: dx,
            smoothing_length: self.particles.smoothing_ratio * dx,
            packing: self.particles.packing,
            tank,
            fluid: self.fluid_blocks(),
            rest_density: self.fluid.density,
            viscosity: self.fluid.viscosity,
            gravity: vector::<2>(&self.fluid.gravity),
            method: self.method(),
            solver: SolverParams {
                rel_tol: self.solver.rel_tol(),
                abs_tol: self.solver.abs_tol,
                max_iters: self.solver.max_iters,
                preconditioner: self.solver.preconditioner,
            },
            on_solver_failure: self.solver.on_failure,
            time_step: TimeStepParams {
                cfl: t.cfl,
                viscous: t.viscous,
                force: t.force,
                dt_max: t.dt_max,
                velocity_scale: t
                    .velocity_scale
                    .unwrap_or_else(|| self.default_velocity_scale()),
                velocity_floor: t.velocity_floor,
                surface_mode: t.surface_mode,
            },
            reorder_interval: self.method.reorder_interval,
            end_time: self.end_time,
            tank_motion: flume.tank_motion,
            wavemaker: flume.wavemaker,
            structures: flume.structures,
            damping: flume.damping,
            coupling: Coupling {
                tolerance: self.coupling.tolerance,
                max_iterations: self.coupling.max_iterations,
            },
            probes: Vec::new(),
        };
        scene.probes = self.probes(&scene);
        Ok(scene)
    }

    /// The probes of the case, named, in `probes.csv` column order.
    fn probes(&self, scene: &Scene) -> Vec<(String, Probe<2>)> {
        let mut probes = Vec::new();
        for p in &self.probes.pressure {
            let position = vector::<2>(&p.position);
            let attached = p
                .body
                .as_ref()
                .and_then(|name| self.structure.iter().position(|s| &s.name == name));
            let probe = if let Some(index) = attached {
                let s = &scene.structures[index];
                let rest = Scene::reference_point(s) + position;
                Probe::OnBody {
                    body: scene.structure_body(index),
                    local: position,
                    size: scene::on_surface(&s.shape, &rest, self.particles.spacing)
                        .then(|| p.sensor_size.unwrap_or(0.0)),
                }
            } else if scene.is_wall_sensor(&position) {
                Probe::WallPressure {
                    position,
                    size: p.sensor_size.unwrap_or(0.0),
                }
            } else {
                Probe::Pressure { position }
            };
            probes.push((p.name.clone(), probe));
        }
        for p in &self.probes.elevation {
            let mut station = Vector::<2>::zeros();
            for (c, x) in p.x.iter().enumerate() {
                station[c] = *x;
            }
            probes.push((
                p.name.clone(),
                Probe::Elevation {
                    station,
                    bottom: scene.tank.min[1],
                },
            ));
        }
        for p in &self.probes.front {
            probes.push((
                p.name.clone(),
                Probe::Front {
                    max_height: p.max_height.unwrap_or_else(|| self.default_front_height()),
                    min_neighbors: p.min_neighbors,
                },
            ));
        }
        probes
    }

    /// Translates the checked case into library types (2D; `isph check` refuses any other
    /// dimension). Fails only if a motion table cannot be read.
    pub fn resolve(&self) -> Result<Resolved, String> {
        let scene = self.scene()?;
        let flume = scene.bodies();
        Ok(Resolved {
            geometry: scene.geometry(&flume),
            params: scene.params(&flume),
            output_interval: self.output_interval(),
            scene,
            flume,
        })
    }

    /// Whether a pressure probe is a wall sensor ([`scene::is_wall_sensor`]): on a tank face,
    /// or on the surface of a fixed structure.
    pub fn is_wall_sensor(&self, p: &PressureProbe) -> bool {
        let (Some(x), Some(z)) = (p.position.first(), p.position.get(self.dimension - 1)) else {
            return false;
        };
        if let Some(s) = self.probe_body(p) {
            let rest = s.rest_reference() + Vector::<2>::new(*x, *z);
            return scene::on_surface(&s.shape(), &rest, self.particles.spacing);
        }
        let fixed: Vec<_> = self
            .structure
            .iter()
            .filter(|s| matches!(s.motion, crate::structures::StructureMotion::Fixed))
            .map(|s| s.shape())
            .collect();
        scene::is_wall_sensor(
            &self.tank_box(),
            &fixed,
            self.particles.spacing,
            &Vector::<2>::new(*x, *z),
        )
    }

    /// The structure a pressure probe is fixed to, if it names one that exists.
    pub fn probe_body(&self, p: &PressureProbe) -> Option<&StructureSpec> {
        let name = p.body.as_ref()?;
        self.structure.iter().find(|s| &s.name == name)
    }

    /// The 2D simulation of this case at `t = 0`, with its rigid bodies, and the resolved case.
    pub fn simulation(&self) -> Result<(Simulation<2>, Resolved), String> {
        let resolved = self.resolve()?;
        let sim = resolved.scene.simulation(&resolved.flume);
        Ok((sim, resolved))
    }

    /// The default velocity scale `u_ref = 2 √(g H)` [m/s], H the tallest fluid region
    /// ([`scene::default_velocity_scale`]).
    pub fn default_velocity_scale(&self) -> Real {
        scene::default_velocity_scale(norm(&self.fluid.gravity), self.depth_scale())
    }

    /// The case with every default written out, as TOML (`case.resolved.toml`).
    pub fn resolved_toml(&self) -> String {
        let mut full = self.clone();
        full.method.source = Some(self.method.source());
        full.method.gradient = Some(self.method.gradient());
        full.method.shifting = Some(self.method.shifting());
        full.method.collision = Some(self.method.collision());
        full.method.surface_pressure = Some(self.method.surface_pressure());
        full.method.surface_suction = Some(self.method.surface_suction());
        full.output_interval = Some(self.output_interval());
        full.solver.rel_tol = Some(self.solver.rel_tol());
        full.time.velocity_scale = Some(
            self.time
                .velocity_scale
                .unwrap_or_else(|| self.default_velocity_scale()),
        );
        for f in &mut full.probes.front {
            f.max_height = Some(f.max_height.unwrap_or_else(|| self.default_front_height()));
        }
        for r in &mut full.fluid_region {
            r.velocity = Some(
                r.velocity
                    .clone()
                    .unwrap_or_else(|| vec![0.0; self.dimension]),
            );
        }
        toml::to_string_pretty(&full)
            .unwrap_or_else(|e| format!("# could not serialise the case: {e}\n"))
    }
}

/// Euclidean norm of a case vector.
pub fn norm(v: &[Real]) -> Real {
    v.iter().map(|x| x * x).sum::<Real>().sqrt()
}
