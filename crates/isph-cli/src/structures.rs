//! The wave-flume part of a case: wavemaker, tank motion, structures, floating bodies and the
//! damping zone (schema, range checks and translation into `isph::bodies`).

use crate::case::{Case, CaseError};
use crate::motion_table::{self, MotionTable};
use isph::bodies::motion::{self, Drive, Paddle, Signal};
use isph::bodies::{Hold, PoseFn, Spring};
use isph::math::{Real, Vector};
use isph::particles::fitted::{fitted_particles, Layout};
use isph::particles::solids::{Lattice, Shape};
use isph::scene::{self, Mass, Scene, Structure, TankMotion, Wavemaker};
use isph::waves::absorption::DampingZone;
use isph::waves::theory::PaddleKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `[wavemaker]`: the tank's min-x wall becomes a moving paddle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WavemakerSpec {
    /// `"piston"` (horizontal translation) or `"flap"` (rotation about a hinge).
    #[serde(rename = "type")]
    pub kind: PaddleType,
    /// Flap hinge height above the bed \[m\], in [0, depth). Default 0 (hinged at the bed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hinge_height: Option<Real>,
    /// Still-water depth at the paddle h \[m\] for the wavemaker theory. Default: the height of
    /// the tallest fluid region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<Real>,
    /// The paddle motion.
    pub motion: PaddleMotion,
}

/// Paddle kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaddleType {
    /// Piston: the whole wall translates along x.
    Piston,
    /// Flap: the wall rotates about a hinge at `hinge_height` above the bed.
    Flap,
}

impl PaddleType {
    /// `piston` or `flap`, the `type` key's value.
    pub fn name(self) -> &'static str {
        match self {
            PaddleType::Piston => "piston",
            PaddleType::Flap => "flap",
        }
    }
}

/// How the paddle moves. Displacements are horizontal, at the still-water level, positive
/// towards the water.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PaddleMotion {
    /// Regular waves of height `height` \[m\] and period `period` \[s\] (or `wavelength` \[m\]) by
    /// first-order (Biesel) wavemaker theory, ramped up over `ramp_periods` periods (default 2).
    Regular {
        /// Target wave height H \[m\].
        height: Real,
        /// Wave period T \[s\] (give this or `wavelength`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        period: Option<Real>,
        /// Wavelength L \[m\] (give this or `period`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wavelength: Option<Real>,
        /// Periods of the start-up ramp [-], ≥ 0. Default 2.
        #[serde(default = "default_ramp")]
        ramp_periods: Real,
    },
    /// A solitary wave of height `height` \[m\] by Goring's (1978) piston motion (piston only).
    Solitary {
        /// Target wave height H \[m\], in (0, 0.6 h].
        height: Real,
    },
    /// `X(t) = amplitude sin(2π t / period)`, ramped over `ramp_periods` (default 0).
    Sinusoidal {
        /// Amplitude at the still-water level \[m\].
        amplitude: Real,
        /// Period \[s\].
        period: Real,
        /// Periods of the start-up ramp [-]. Default 0.
        #[serde(default)]
        ramp_periods: Real,
    },
    /// A CSV time series: columns `time` \[s\] and `displacement` \[m\] (piston) or `angle` [rad,
    /// positive when the top moves towards the water] (flap). Relative paths are relative to
    /// the case file.
    Table {
        /// The CSV file.
        file: PathBuf,
    },
}

fn default_ramp() -> Real {
    2.0
}

/// `[tank_motion]`: the whole tank moves (a sloshing tank), about `pivot`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankMotionSpec {
    /// Centre of rotation at rest \[m\]. Default the tank's bottom centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pivot: Option<Vec<Real>>,
    /// The motion.
    pub motion: RigidMotionSpec,
}

/// A prescribed rigid motion of a tank or structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum RigidMotionSpec {
    /// `X(t) = amplitude sin(ωt)`, `θ(t) = angle_amplitude sin(ωt)`, `ω = 2π/period`, with an
    /// optional ramp.
    Sinusoidal {
        /// Translation amplitude \[m\], one value per axis. Default zero.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        amplitude: Option<Vec<Real>>,
        /// Rotation amplitude \[rad\], counter-clockwise in x–z. Default 0.
        #[serde(default)]
        angle_amplitude: Real,
        /// Period \[s\].
        period: Real,
        /// Periods of the start-up ramp [-]. Default 0.
        #[serde(default)]
        ramp_periods: Real,
    },
    /// A CSV time series with columns `time` \[s\], `x` \[m\], `z` \[m\], `angle` \[rad\].
    Table {
        /// The CSV file (relative to the case file).
        file: PathBuf,
    },
}

/// `[[structure]]`: a solid in the tank, with automatically generated boundary particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureSpec {
    /// Name (prefix of its columns in `bodies.csv`).
    pub name: String,
    /// A rectangle by its corners \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rectangle: Option<RectSpec>,
    /// A polygon by its vertices [[x, z], …] \[m\] (either orientation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<Vec<Real>>>,
    /// Reference point for loads and motion \[m\]. Default: the centroid (for a floating body
    /// the centre of gravity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_point: Option<Vec<Real>>,
    /// `"fixed"` (default), a prescribed motion, or `{ floating = { … } }`.
    #[serde(default)]
    pub motion: StructureMotion,
    /// Boundary particles `"lattice"` (default: on the lattice cells inside the shape, a
    /// staircase on tilted or curved edges) or `"fitted"` (along the edges of a convex polygon
    /// that does not touch the tank walls).
    #[serde(default)]
    pub layout: Layout,
}

/// A rectangle by its corners.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectSpec {
    /// Lower corner \[m\].
    pub min: Vec<Real>,
    /// Upper corner \[m\].
    pub max: Vec<Real>,
}

/// How a structure moves.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum StructureMotion {
    /// Fixed.
    #[default]
    Fixed,
    /// Prescribed (as `[tank_motion]`), about the reference point.
    Prescribed(RigidMotionSpec),
    /// A floating rigid body.
    Floating(FloatingSpec),
}

/// Mass properties of a floating body: `density` (uniform body: mass, centre of gravity and
/// inertia from the shape), or `mass` with `inertia` (centre of gravity = reference point).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloatingSpec {
    /// Body density [kg m⁻³] (uniform body).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<Real>,
    /// Mass per metre of width [kg m⁻¹].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Real>,
    /// Moment of inertia about the centre of gravity per metre of width [kg m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<Real>,
    /// Free degrees of freedom among `"surge"`, `"heave"`, `"roll"`. Default all three. The
    /// body starts at rest where its shape is given (give it off equilibrium for a decay test,
    /// or use `release`).
    #[serde(default = "all_dofs")]
    pub free: Vec<Dof>,
    /// Hold and release (a decay test from a heel or a lift): the body is moved from where its
    /// shape is given to this pose, held there, and let go from rest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<ReleaseSpec>,
    /// A linear spring and damper anchored where the body is given (a spring-restrained model,
    /// e.g. a sway spring).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring: Option<SpringSpec>,
}

/// `spring = { stiffness = [K_surge, K_heave, K_roll], damping = [C_surge, C_heave, C_roll] }`:
/// the generalised force `F_k = −K_k q_k − C_k q̇_k` on each degree of freedom, `q` the
/// displacement (x, z) and rotation from where the body is given; per metre of width (a model
/// of width b on a spring of stiffness k in the tank has K = k/b).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringSpec {
    /// Stiffness [N/m, N/m, N m/rad], each ≥ 0.
    pub stiffness: Vec<Real>,
    /// Damping [N s/m, N s/m, N m s/rad], each ≥ 0. Default zero.
    #[serde(default = "no_damping")]
    pub damping: Vec<Real>,
}

fn no_damping() -> Vec<Real> {
    vec![0.0; 3]
}

/// The pose a floating body is held on before it is let go: it is moved there over the first
/// half of `time` (quintic smoothstep, at rest at both ends) and held until `time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseSpec {
    /// Rotation about the centre of gravity \[rad\], counter-clockwise (needs `roll` free).
    #[serde(default)]
    pub angle: Real,
    /// Displacement of the centre of gravity `[dx, dz]` \[m\] (needs `surge` / `heave` free for a
    /// non-zero component).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Vec<Real>>,
    /// Release time \[s\] (> 0).
    pub time: Real,
}

impl ReleaseSpec {
    /// The hold pose as a function of time.
    fn hold(&self) -> Hold<2> {
        let offset = self
            .offset
            .as_ref()
            .map_or(Vector::<2>::zeros(), |v| Vector::<2>::new(v[0], v[1]));
        motion::ramped_hold(offset, self.angle, self.time)
    }
}

/// A rigid-body degree of freedom in 2D.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    /// Translation along x.
    Surge,
    /// Translation along z.
    Heave,
    /// Rotation in the x–z plane.
    Roll,
}

fn all_dofs() -> Vec<Dof> {
    vec![Dof::Surge, Dof::Heave, Dof::Roll]
}

/// `[[damping]]`: a damping zone for wave absorption (docs/theory.md eq. 12.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// x where damping begins \[m\].
    pub start: Real,
    /// x where it reaches full strength \[m\] (≠ start; `end < start` damps the low-x end).
    pub end: Real,
    /// Relaxation rate at full strength γ [s⁻¹], in (0, 1000]. Default 10.
    #[serde(default = "default_strength")]
    pub strength: Real,
}

fn default_strength() -> Real {
    10.0
}

impl StructureSpec {
    /// The reference point at rest \[m\] ([`isph::scene::reference_point`]): the centroid of a
    /// floating body of uniform density, the given (or default) reference otherwise.
    pub fn rest_reference(&self) -> Vector<2> {
        let uniform = matches!(
            &self.motion,
            StructureMotion::Floating(FloatingSpec {
                density: Some(_),
                ..
            })
        );
        scene::reference_point(&self.shape(), self.reference(), uniform)
    }

    /// The shape of the structure (checked: exactly one of rectangle / polygon).
    pub fn shape(&self) -> Shape {
        if let Some(r) = &self.rectangle {
            Shape::Rectangle {
                min: Vector::<2>::new(r.min[0], r.min[1]),
                max: Vector::<2>::new(r.max[0], r.max[1]),
            }
        } else {
            Shape::Polygon {
                vertices: self
                    .polygon
                    .iter()
                    .flatten()
                    .map(|v| Vector::<2>::new(v[0], v[1]))
                    .collect(),
            }
        }
    }

    /// The reference point \[m\]: given, else the centroid of the shape.
    pub fn reference(&self) -> Vector<2> {
        self.reference_point
            .as_ref()
            .map_or_else(|| self.shape().centroid(), |p| Vector::<2>::new(p[0], p[1]))
    }
}

/// A motion time series, loaded relative to the case file's folder.
fn load_table(case_file: &Path, file: &Path, columns: &[&str]) -> Result<MotionTable, String> {
    let path = case_file
        .parent()
        .map_or_else(|| file.to_path_buf(), |d| d.join(file));
    motion_table::load(&path, columns).map_err(|e| e.to_string())
}

/// The flume part of a case in library types.
pub struct Flume {
    /// Motion of the whole tank, if any.
    pub tank_motion: Option<TankMotion>,
    /// The wavemaker, if any.
    pub wavemaker: Option<Wavemaker>,
    /// Structures and floating bodies.
    pub structures: Vec<Structure>,
    /// Damping zones.
    pub damping: Vec<DampingZone>,
}

/// A motion table that cannot be used: the case field that names it, and why (the message
/// names the table file, and its line and column where the table itself is at fault).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct TableError {
    /// Dotted path of the case field that names the table.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// Translates the flume part of a checked case; reads motion tables.
pub fn resolve(case: &Case, case_file: &Path) -> Result<Flume, TableError> {
    let at = |field: String| move |message: String| TableError { field, message };
    let tank_motion = match &case.tank_motion {
        None => None,
        Some(m) => Some(TankMotion {
            pivot: m.pivot.as_ref().map_or_else(
                || Scene::default_tank_pivot(&case.tank_box()),
                |p| Vector::<2>::new(p[0], p[1]),
            ),
            pose: rigid_pose(&m.motion, case_file)
                .map_err(at("tank_motion.motion.table.file".into()))?,
        }),
    };
    let wavemaker = match &case.wavemaker {
        None => None,
        Some(w) => {
            Some(wavemaker(case, w, case_file).map_err(at("wavemaker.motion.table.file".into()))?)
        }
    };
    let mut structures = Vec::new();
    for (k, s) in case.structure.iter().enumerate() {
        let motion = match &s.motion {
            StructureMotion::Fixed => scene::StructureMotion::Fixed,
            StructureMotion::Prescribed(m) => scene::StructureMotion::Prescribed(
                rigid_pose(m, case_file)
                    .map_err(at(format!("structure.{k}.motion.prescribed.table.file")))?,
            ),
            StructureMotion::Floating(f) => scene::StructureMotion::Floating {
                mass: match (f.density, f.mass, f.inertia) {
                    (Some(density), _, _) => Mass::Uniform { density },
                    (None, Some(mass), Some(inertia)) => Mass::Given { mass, inertia },
                    _ => unreachable!("checked: density, or mass and inertia"),
                },
                free: [Dof::Surge, Dof::Heave, Dof::Roll].map(|d| f.free.contains(&d)),
                hold: f.release.as_ref().map(ReleaseSpec::hold),
                spring: f.spring.as_ref().map(|s| Spring {
                    stiffness: [s.stiffness[0], s.stiffness[1], s.stiffness[2]],
                    damping: [s.damping[0], s.damping[1], s.damping[2]],
                }),
            },
        };
        structures.push(Structure {
            name: s.name.clone(),
            shape: s.shape(),
            reference: s.reference(),
            motion,
            layout: s.layout,
        });
    }
    let damping = case
        .damping
        .iter()
        .map(|d| DampingZone {
            start: d.start,
            end: d.end,
            strength: d.strength,
        })
        .collect();
    Ok(Flume {
        tank_motion,
        wavemaker,
        structures,
        damping,
    })
}

/// The `[wavemaker]` table as a paddle and its drive.
fn wavemaker(case: &Case, w: &WavemakerSpec, case_file: &Path) -> Result<Wavemaker, String> {
    let g = crate::case::norm(&case.fluid.gravity);
    let depth = w.depth.unwrap_or_else(|| case.depth_scale());
    let kind = match w.kind {
        PaddleType::Piston => PaddleKind::Piston,
        PaddleType::Flap => PaddleKind::Flap {
            hinge_height: w.hinge_height.unwrap_or(0.0),
        },
    };
    let drive = match &w.motion {
        PaddleMotion::Regular {
            height,
            period,
            wavelength,
            ramp_periods,
        } => Drive::Regular {
            height: *height,
            period: regular_wave(*period, *wavelength, depth, g).0,
            ramp_periods: *ramp_periods,
        },
        PaddleMotion::Solitary { height } => Drive::Solitary { height: *height },
        PaddleMotion::Sinusoidal {
            amplitude,
            period,
            ramp_periods,
        } => Drive::Sinusoidal {
            amplitude: *amplitude,
            period: *period,
            ramp_periods: *ramp_periods,
        },
        PaddleMotion::Table { file } => {
            let column = match w.kind {
                PaddleType::Piston => "displacement",
                PaddleType::Flap => "angle",
            };
            let table = load_table(case_file, file, &[column])?;
            Drive::Table(Arc::new(move |t| table.sample(0, t)))
        }
    };
    Ok(Wavemaker {
        paddle: Paddle {
            kind,
            depth,
            gravity: g,
        },
        drive,
    })
}

/// The pose function of a prescribed rigid motion.
fn rigid_pose(m: &RigidMotionSpec, case_file: &Path) -> Result<PoseFn<2>, String> {
    Ok(match m {
        RigidMotionSpec::Sinusoidal {
            amplitude,
            angle_amplitude,
            period,
            ramp_periods,
        } => motion::sinusoidal(
            amplitude
                .as_ref()
                .map_or(Vector::<2>::zeros(), |v| Vector::<2>::new(v[0], v[1])),
            *angle_amplitude,
            *period,
            *ramp_periods,
        ),
        RigidMotionSpec::Table { file } => {
            let table = Arc::new(load_table(case_file, file, &["x", "z", "angle"])?);
            let column = |c: usize| -> Signal {
                let table = Arc::clone(&table);
                Arc::new(move |t| table.sample(c, t))
            };
            motion::tabulated(column(0), column(1), column(2))
        }
    })
}

/// A regular wave's period \[s\] and wavelength \[m\] in water `depth` \[m\] deep under gravity
/// `g` \[m s⁻²\] (> 0), by linear dispersion: `[wavemaker.motion.regular]` gives one of `period`
/// and `wavelength` (checked), and the other follows.
pub fn regular_wave(
    period: Option<Real>,
    wavelength: Option<Real>,
    depth: Real,
    g: Real,
) -> (Real, Real) {
    use isph::waves::theory::{period_from_wavelength, wavenumber};
    match (period, wavelength) {
        (Some(t), _) => {
            let k = wavenumber(2.0 * std::f64::consts::PI / t, depth, g);
            (t, 2.0 * std::f64::consts::PI / k)
        }
        (None, l) => {
            let l = l.unwrap_or(1.0);
            (period_from_wavelength(l, depth, g), l)
        }
    }
}

/// Fewest particle spacings per wavelength a regular wave may have: below about 10 the wave is
/// not resolved at all (40 are needed for its height to carry down a flume).
pub const MIN_PARTICLES_PER_WAVELENGTH: Real = 10.0;

/// Largest paddle stroke (forward plus back travel of the face) accepted, in still-water
/// depths: Goring's solitary wave of the largest allowed height, 0.6 h, takes a stroke of
/// √(16 H / 3 h) h ≈ 1.8 h; regular waves take less.
pub const MAX_STROKE_PER_DEPTH: Real = 2.5;

/// Refuses a structure whose prescribed motion carries a corner out of the tank, and a
/// wavemaker whose paddle face travels into the tank over more than half its length, back by
/// more than the tank's length, or over a stroke of more than [`MAX_STROKE_PER_DEPTH`] depths
/// over the run (sampled at [`motion::TRAVEL_SAMPLES`] + 1 instants): the stroke of a wrong unit
/// or table (a 100 m table, a 5 m stroke in a 1 m tank), not of a wave flume.
pub fn check_prescribed_travel(
    case: &Case,
    flume: &Flume,
    fail: &dyn Fn(&str, String) -> CaseError,
) -> Result<(), CaseError> {
    let num = crate::check::num;
    let (lo, hi) = (
        Vector::<2>::new(case.tank.min[0], case.tank.min[1]),
        Vector::<2>::new(case.tank.max[0], case.tank.max[1]),
    );
    for (k, s) in flume.structures.iter().enumerate() {
        let scene::StructureMotion::Prescribed(pose) = &s.motion else {
            continue;
        };
        let corners = s.shape.vertices();
        for n in 0..=motion::TRAVEL_SAMPLES {
            let t = case.end_time * n as Real / motion::TRAVEL_SAMPLES as Real;
            let p = pose(t);
            for v in &corners {
                let r = s.reference + p.offset + isph::bodies::rotate(&(v - s.reference), p.angle);
                if (0..2).any(|c| r[c] < lo[c] || r[c] > hi[c]) {
                    return Err(fail(
                        &format!("structure.{k}.motion"),
                        format!(
                            "the prescribed motion carries the corner ({}, {}) m of `{}` to ({}, {}) m at t = {} s, outside the tank: check the amplitude and the units of a motion table",
                            num(v.x),
                            num(v.y),
                            s.name,
                            num(r.x),
                            num(r.y),
                            num(t)
                        ),
                    ));
                }
            }
        }
    }
    let Some(w) = &flume.wavemaker else {
        return Ok(());
    };
    let pose = w.paddle.pose(w.drive.clone());
    let (bed, top) = (case.tank.min[1], case.tank.max[1]);
    let length = case.tank.max[0] - case.tank.min[0];
    let forward = w.paddle.forward_travel(&pose, case.end_time, bed, top);
    let back = w.paddle.back_travel(&pose, case.end_time, bed, top);
    if forward > 0.5 * length {
        return Err(fail(
            "wavemaker.motion",
            format!(
                "the paddle travels {} m into the tank, more than half its length ({} m): check the stroke, the units of a motion table, and the wave height",
                num(forward),
                num(length)
            ),
        ));
    }
    let depth = w.paddle.depth;
    if forward + back > MAX_STROKE_PER_DEPTH * depth {
        return Err(fail(
            "wavemaker.motion",
            format!(
                "the paddle's stroke is {} m, more than {MAX_STROKE_PER_DEPTH} times the still-water depth ({} m), beyond what a wavemaker does (a solitary wave of 0.6 h takes 1.8 h): check the stroke, the units of a motion table, and the wave height",
                num(forward + back),
                num(depth)
            ),
        ));
    }
    if back > length {
        return Err(fail(
            "wavemaker.motion",
            format!(
                "the paddle travels {} m back behind its rest position, more than the tank's length ({} m): check the stroke, the units of a motion table, and the wave height",
                num(back),
                num(length)
            ),
        ));
    }
    Ok(())
}

/// Range checks of the flume part of a case; `fail(field, message)` builds the error with the
/// field's line, and `finite_positive(field, v)` is the check's positive-number rule.
pub fn validate(
    case: &Case,
    fail: &dyn Fn(&str, String) -> CaseError,
    finite_positive: &dyn Fn(&str, Real) -> Result<(), CaseError>,
) -> Result<(), CaseError> {
    let dx = case.particles.spacing;
    let (tmin, tmax) = (&case.tank.min, &case.tank.max);
    let point = |field: &str, v: &[Real]| {
        if v.len() != 2 || v.iter().any(|x| !x.is_finite()) {
            Err(fail(
                field,
                format!("must be 2 finite numbers [x, z], got {v:?}"),
            ))
        } else {
            Ok(())
        }
    };
    if let Some(w) = &case.wavemaker {
        let depth = w.depth.unwrap_or_else(|| case.depth_scale());
        if let Some(d) = w.depth {
            if !(d > 0.0 && d <= tmax[1] - tmin[1]) {
                return Err(fail(
                    "wavemaker.depth",
                    format!(
                        "must lie in (0, {}] m (the tank height), got {d}",
                        tmax[1] - tmin[1]
                    ),
                ));
            }
        }
        if let Some(l) = w.hinge_height {
            if w.kind != PaddleType::Flap {
                return Err(fail(
                    "wavemaker.hinge_height",
                    "is only for type = \"flap\"".into(),
                ));
            }
            if !(l.is_finite() && l >= 0.0 && l < depth) {
                return Err(fail(
                    "wavemaker.hinge_height",
                    format!("must lie in [0, {depth}) m (below the still-water depth), got {l}"),
                ));
            }
        }
        match &w.motion {
            PaddleMotion::Regular {
                height,
                period,
                wavelength,
                ramp_periods,
            } => {
                finite_positive("wavemaker.motion.regular.height", *height)?;
                match (period, wavelength) {
                    (Some(t), None) => finite_positive("wavemaker.motion.regular.period", *t)?,
                    (None, Some(l)) => finite_positive("wavemaker.motion.regular.wavelength", *l)?,
                    _ => {
                        return Err(fail(
                            "wavemaker.motion.regular",
                            "give exactly one of `period` [s] and `wavelength` [m]".into(),
                        ))
                    }
                }
                if !(ramp_periods.is_finite() && *ramp_periods >= 0.0) {
                    return Err(fail(
                        "wavemaker.motion.regular.ramp_periods",
                        format!("must be ≥ 0, got {ramp_periods}"),
                    ));
                }
                if *height > 0.78 * depth {
                    return Err(fail(
                        "wavemaker.motion.regular.height",
                        format!(
                            "must be below the breaking limit 0.78 h = {} m, got {height}",
                            0.78 * depth
                        ),
                    ));
                }
                let g = crate::case::norm(&case.fluid.gravity);
                if g > 0.0 {
                    let period_field = if period.is_some() {
                        "wavemaker.motion.regular.period"
                    } else {
                        "wavemaker.motion.regular.wavelength"
                    };
                    let (_, length) = regular_wave(*period, *wavelength, depth, g);
                    let k = 2.0 * std::f64::consts::PI / length;
                    let dx = case.particles.spacing;
                    if length < MIN_PARTICLES_PER_WAVELENGTH * dx {
                        return Err(fail(
                            period_field,
                            format!(
                                "the wave is {} m long (linear dispersion in {} m of water), {:.1} particle spacings: at least {MIN_PARTICLES_PER_WAVELENGTH} are needed (a longer period or a finer spacing)",
                                crate::check::num(length),
                                crate::check::num(depth),
                                length / dx
                            ),
                        ));
                    }
                    let miche = 0.142 * length * (k * depth).tanh();
                    if *height > miche {
                        return Err(fail(
                            "wavemaker.motion.regular.height",
                            format!(
                                "must be below the breaking limit of a wave {} m long in {} m of water, H = 0.142 L tanh(kh) = {} m (Miche 1944), got {}",
                                crate::check::num(length),
                                crate::check::num(depth),
                                crate::check::num(miche),
                                crate::check::num(*height)
                            ),
                        ));
                    }
                }
            }
            PaddleMotion::Solitary { height } => {
                if w.kind != PaddleType::Piston {
                    return Err(fail(
                        "wavemaker.motion.solitary",
                        "Goring's solitary-wave motion needs type = \"piston\"".into(),
                    ));
                }
                if !(height.is_finite() && *height > 0.0 && *height <= 0.6 * depth) {
                    return Err(fail(
                        "wavemaker.motion.solitary.height",
                        format!(
                            "must lie in (0, 0.6 h] = (0, {}] m, got {height}",
                            0.6 * depth
                        ),
                    ));
                }
            }
            PaddleMotion::Sinusoidal {
                amplitude,
                period,
                ramp_periods,
            } => {
                if !amplitude.is_finite() {
                    return Err(fail(
                        "wavemaker.motion.sinusoidal.amplitude",
                        "must be finite".into(),
                    ));
                }
                finite_positive("wavemaker.motion.sinusoidal.period", *period)?;
                if !(ramp_periods.is_finite() && *ramp_periods >= 0.0) {
                    return Err(fail(
                        "wavemaker.motion.sinusoidal.ramp_periods",
                        format!("must be ≥ 0, got {ramp_periods}"),
                    ));
                }
            }
            PaddleMotion::Table { .. } => {}
        }
    }
    if let Some(m) = &case.tank_motion {
        if let Some(p) = &m.pivot {
            point("tank_motion.pivot", p)?;
        }
        check_rigid(&m.motion, "tank_motion.motion", fail)?;
        if case.wavemaker.is_some() {
            return Err(fail(
                "tank_motion",
                "a moving tank cannot also have a wavemaker".into(),
            ));
        }
    }
    for (k, s) in case.structure.iter().enumerate() {
        let field = |f: &str| format!("structure.{k}.{f}");
        let ok = !s.name.is_empty()
            && s.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            && s.name != "tank"
            && s.name != "paddle";
        if !ok {
            return Err(fail(&field("name"), format!("structure names must be non-empty letters, digits, '_' or '-', not `tank` or `paddle`; got {:?}", s.name)));
        }
        if case.structure[..k].iter().any(|o| o.name == s.name) {
            return Err(fail(
                &field("name"),
                format!("structure name {:?} is used twice", s.name),
            ));
        }
        match (&s.rectangle, &s.polygon) {
            (Some(r), None) => {
                point(&field("rectangle.min"), &r.min)?;
                point(&field("rectangle.max"), &r.max)?;
            }
            (None, Some(vs)) => {
                for (i, v) in vs.iter().enumerate() {
                    point(&field(&format!("polygon.{i}")), v)?;
                }
            }
            _ => {
                return Err(fail(
                    &format!("structure.{k}"),
                    "give exactly one of `rectangle = { min, max }` and `polygon = [[x, z], …]`"
                        .into(),
                ))
            }
        }
        if let Some(r) = &s.rectangle {
            for (corner, v) in [("min", &r.min), ("max", &r.max)] {
                for c in 0..2 {
                    let cells = (v[c] - tmin[c]) / dx;
                    if (cells - cells.round()).abs() > 1e-6 * cells.abs().max(1.0) {
                        let lo = tmin[c] + cells.floor() * dx;
                        return Err(fail(
                            &field(&format!("rectangle.{corner}")),
                            format!(
                                "a rectangle's faces must lie on the particle lattice (tank.min + whole spacings of Δx = {} m) so that its wall layer is one flat row; component {c} is {} m, the nearest allowed values are {} and {} m (use a polygon for off-lattice shapes)",
                                crate::check::num(dx),
                                crate::check::num(v[c]),
                                crate::check::num(lo),
                                crate::check::num(lo + dx)
                            ),
                        ));
                    }
                }
            }
        }
        let shape = s.shape();
        let which = if s.rectangle.is_some() {
            "rectangle"
        } else {
            "polygon"
        };
        shape.validate().map_err(|e| fail(&field(which), e))?;
        let (lo, hi) = shape_bounds(&shape);
        let tol = 1e-9 * dx;
        if s.layout == Layout::Fitted {
            if (0..2).any(|c| lo[c] <= tmin[c] + tol || hi[c] >= tmax[c] - tol) {
                return Err(fail(
                    &field("layout"),
                    "a structure with the fitted layout must not touch the tank walls (use layout = \"lattice\")".into(),
                ));
            }
            let lattice = Lattice {
                origin: Vector::<2>::new(tmin[0], tmin[1]),
                spacing: dx,
                lo: [0, 0],
                hi: [0, 0],
            };
            fitted_particles(&shape, &lattice, 0).map_err(|e| fail(&field("layout"), e))?;
        }
        if (0..2).any(|c| lo[c] < tmin[c] - tol || hi[c] > tmax[c] + tol) {
            return Err(fail(
                &field(which),
                format!(
                    "the structure spans [{:?}, {:?}] m and must lie inside the tank {tmin:?} to {tmax:?} m",
                    [lo[0], lo[1]],
                    [hi[0], hi[1]]
                ),
            ));
        }
        let thin = (0..2)
            .map(|c| hi[c] - lo[c])
            .fold(Real::INFINITY, Real::min);
        // Relative slack for the round-off of `max − min` (0.44 − 0.4 = 0.039999… m).
        if thin < 2.0 * dx * (1.0 - 1e-9) {
            return Err(fail(
                &field(which),
                format!("the structure is {thin} m thick; at least 2 particle spacings ({} m) are needed so that both faces get a wall layer and no fluid leaks through", 2.0 * dx),
            ));
        }
        if let Some(p) = &s.reference_point {
            point(&field("reference_point"), p)?;
        }
        match &s.motion {
            StructureMotion::Fixed => {}
            StructureMotion::Prescribed(m) => check_rigid(m, &field("motion.prescribed"), fail)?,
            StructureMotion::Floating(f) => {
                let ff = |n: &str| field(&format!("motion.floating.{n}"));
                match (f.density, f.mass, f.inertia) {
                    (Some(rho), None, None) => finite_positive(&ff("density"), rho)?,
                    (None, Some(m), Some(i)) => {
                        finite_positive(&ff("mass"), m)?;
                        finite_positive(&ff("inertia"), i)?;
                    }
                    _ => {
                        return Err(fail(
                            &field("motion.floating"),
                            "give `density` [kg/m³] (a uniform body), or both `mass` [kg/m] and `inertia` [kg m] (then the reference point is the centre of gravity)".into(),
                        ))
                    }
                }
                if let Some(r) = &f.release {
                    check_release(r, &f.free, &ff("release"), fail, finite_positive)?;
                }
                if let Some(spring) = &f.spring {
                    for (name, values) in [
                        ("stiffness", &spring.stiffness),
                        ("damping", &spring.damping),
                    ] {
                        let key = ff(&format!("spring.{name}"));
                        if values.len() != 3 || !values.iter().all(|v| v.is_finite() && *v >= 0.0) {
                            return Err(fail(
                                &key,
                                format!("must be three finite values ≥ 0 (surge, heave, roll), got {values:?}"),
                            ));
                        }
                    }
                }
            }
        }
    }
    for (k, d) in case.damping.iter().enumerate() {
        let inside = |x: Real| x >= tmin[0] && x <= tmax[0];
        let field = |f: &str| format!("damping.{k}.{f}");
        if !(d.start.is_finite() && inside(d.start)) {
            return Err(fail(
                &field("start"),
                format!(
                    "must lie in the tank, [{}, {}] m, got {}",
                    tmin[0], tmax[0], d.start
                ),
            ));
        }
        if !(d.end.is_finite() && inside(d.end)) || (d.end - d.start).abs() < dx {
            return Err(fail(
                &field("end"),
                format!(
                    "must lie in the tank, [{}, {}] m, at least one spacing from `start`, got {}",
                    tmin[0], tmax[0], d.end
                ),
            ));
        }
        if !(d.strength > 0.0 && d.strength <= 1000.0) {
            return Err(fail(
                &field("strength"),
                format!("must lie in (0, 1000] s⁻¹, got {}", d.strength),
            ));
        }
    }
    Ok(())
}

/// Range checks of a floating body's `release`: a positive time, a heel under π/4 and a
/// displacement only along free degrees of freedom.
fn check_release(
    r: &ReleaseSpec,
    free: &[Dof],
    field: &str,
    fail: &dyn Fn(&str, String) -> CaseError,
    finite_positive: &dyn Fn(&str, Real) -> Result<(), CaseError>,
) -> Result<(), CaseError> {
    finite_positive(&format!("{field}.time"), r.time)?;
    let needs = |v: Real, dof: Dof, name: &str| -> Result<(), CaseError> {
        if v != 0.0 && !free.contains(&dof) {
            return Err(fail(
                &format!("{field}.{name}"),
                format!("is {v}, but \"{name_of}\" is not among the free degrees of freedom; add it to `free` or set 0", name_of = format!("{dof:?}").to_lowercase()),
            ));
        }
        Ok(())
    };
    if !(r.angle.is_finite() && r.angle.abs() < std::f64::consts::FRAC_PI_4) {
        return Err(fail(
            &format!("{field}.angle"),
            format!("must lie in (−π/4, π/4) rad, got {}", r.angle),
        ));
    }
    needs(r.angle, Dof::Roll, "angle")?;
    if let Some(o) = &r.offset {
        if o.len() != 2 || o.iter().any(|v| !v.is_finite()) {
            return Err(fail(
                &format!("{field}.offset"),
                format!("must be [dx, dz] in m with finite values, got {o:?}"),
            ));
        }
        needs(o[0], Dof::Surge, "offset")?;
        needs(o[1], Dof::Heave, "offset")?;
    }
    Ok(())
}

fn check_rigid(
    m: &RigidMotionSpec,
    field: &str,
    fail: &dyn Fn(&str, String) -> CaseError,
) -> Result<(), CaseError> {
    if let RigidMotionSpec::Sinusoidal {
        amplitude,
        angle_amplitude,
        period,
        ramp_periods,
    } = m
    {
        if let Some(a) = amplitude {
            if a.len() != 2 || a.iter().any(|x| !x.is_finite()) {
                return Err(fail(
                    &format!("{field}.sinusoidal.amplitude"),
                    format!("must be 2 finite numbers [x, z] m, got {a:?}"),
                ));
            }
        }
        if !angle_amplitude.is_finite() || angle_amplitude.abs() > 1.0 {
            return Err(fail(
                &format!("{field}.sinusoidal.angle_amplitude"),
                format!("must lie in [−1, 1] rad, got {angle_amplitude}"),
            ));
        }
        if !(period.is_finite() && *period > 0.0) {
            return Err(fail(
                &format!("{field}.sinusoidal.period"),
                format!("must be a positive number of seconds, got {period}"),
            ));
        }
        if !(ramp_periods.is_finite() && *ramp_periods >= 0.0) {
            return Err(fail(
                &format!("{field}.sinusoidal.ramp_periods"),
                format!("must be ≥ 0, got {ramp_periods}"),
            ));
        }
    }
    Ok(())
}

/// Bounding box of a shape \[m\].
pub fn shape_bounds(shape: &Shape) -> (Vector<2>, Vector<2>) {
    match shape {
        Shape::Rectangle { min, max } => (*min, *max),
        Shape::Polygon { vertices } => vertices.iter().fold(
            (
                Vector::<2>::repeat(Real::INFINITY),
                Vector::<2>::repeat(Real::NEG_INFINITY),
            ),
            |(lo, hi), v| (lo.inf(v), hi.sup(v)),
        ),
    }
}
