//! A scene: everything a 2D simulation is built from, in library types (the tank and its
//! motion, the fluid blocks and properties, the method, solver and time step, the wavemaker,
//! structures and floating bodies, damping zones and probes), and [`Scene::build`], which makes
//! the [`Simulation`]. The defaults that follow from a scene (dummy layers, the domain box, the
//! velocity scale, the probes' reference heights) are defined here once; the case files of the
//! command line, the tests and the examples all reach a simulation through a `Scene`.

use crate::bodies::motion::{largest_excursion, Drive, Paddle};
use crate::bodies::{Coupling, Floating, Hold, Motion, PoseFn, RigidBody, Spring};
use crate::fluid::time_step::TimeStepParams;
use crate::math::{Real, Vector};
use crate::particles::fitted::{Layout, FITTED_FLUID_CLEARANCE};
use crate::particles::lattice::{build, Aabb, FluidBlock, Geometry, PaddleSpec, SolidSpec};
use crate::particles::solids::{distance_to_boundary, Shape};
use crate::pressure::solve::SolverParams;
use crate::probes::Probe;
use crate::simulation::{
    FailurePolicy, Method, Packing, Params, Simulation, Stabilization, DEFAULT_REORDER_INTERVAL,
};
use crate::waves::absorption::DampingZone;

/// Density of fresh water [kg m⁻³], the default rest density.
pub const WATER_DENSITY: Real = 1000.0;

/// Kinematic viscosity of water at about 20 °C [m² s⁻¹], the default viscosity.
pub const WATER_VISCOSITY: Real = 1.0e-6;

/// Magnitude of gravity [m s⁻²], the default (pointing down the last axis).
pub const GRAVITY: Real = 9.81;

/// Smoothing ratio `h/Δx` [-] of a scene that does not choose one: 1.2, the paper's (Zhang et
/// al. 2018), with about 20 neighbours a particle in 2D.
pub const DEFAULT_SMOOTHING_RATIO: Real = 1.2;

/// A still-water scene of a 2D wave flume or tank.
#[derive(Clone)]
pub struct Scene {
    /// Particle spacing `Δx` \[m\].
    pub spacing: Real,
    /// Smoothing length `h` \[m\].
    pub smoothing_length: Real,
    /// Packing of the fluid before the first step (docs/theory.md eq. 12.1d); `None`: the
    /// lattice as built.
    pub packing: Option<Packing>,
    /// Inner box of the tank \[m\] (open at the top).
    pub tank: Aabb<2>,
    /// Fluid blocks with their initial velocities.
    pub fluid: Vec<FluidBlock<2>>,
    /// Rest density `ρ0` [kg m⁻³].
    pub rest_density: Real,
    /// Kinematic viscosity `ν` [m² s⁻¹].
    pub viscosity: Real,
    /// Gravity `g` [m s⁻²].
    pub gravity: Vector<2>,
    /// Method choices.
    pub method: Method,
    /// PPE solver settings.
    pub solver: SolverParams,
    /// Policy when the PPE solve fails to converge.
    pub on_solver_failure: FailurePolicy,
    /// Time-step selection, with its velocity scale `u_ref` (see [`default_velocity_scale`]).
    pub time_step: TimeStepParams,
    /// Re-order fluid particles by cell every this many steps (0: never).
    pub reorder_interval: usize,
    /// Duration of the run \[s\]: prescribed motions are sampled over it for their largest
    /// travel, which sizes the floor behind a paddle and the domain box.
    pub end_time: Real,
    /// Motion of the whole tank (a sloshing tank), if any.
    pub tank_motion: Option<TankMotion>,
    /// The wavemaker paddle, made of the tank's min-x wall, if any.
    pub wavemaker: Option<Wavemaker>,
    /// Structures and floating bodies, in body order after the tank and the paddle.
    pub structures: Vec<Structure>,
    /// Damping zones (stage S10).
    pub damping: Vec<DampingZone>,
    /// Floating-body coupling (eq. 12.4).
    pub coupling: Coupling,
    /// Probes with their names, in output order.
    pub probes: Vec<(String, Probe<2>)>,
}

/// A prescribed motion of the whole tank about `pivot`.
#[derive(Clone)]
pub struct TankMotion {
    /// Centre of rotation at rest \[m\] (see [`Scene::default_tank_pivot`]).
    pub pivot: Vector<2>,
    /// The pose over time.
    pub pose: PoseFn<2>,
}

/// A wavemaker paddle and what drives it.
#[derive(Clone)]
pub struct Wavemaker {
    /// Kind, hinge and still-water depth.
    pub paddle: Paddle,
    /// The drive signal.
    pub drive: Drive,
}

/// A solid structure inside the tank.
#[derive(Clone)]
pub struct Structure {
    /// Name (in `bodies.csv` and messages).
    pub name: String,
    /// Shape in the x–z plane \[m\].
    pub shape: Shape,
    /// Reference point of a fixed or prescribed structure \[m\] (a floating body of uniform
    /// density takes its centroid instead).
    pub reference: Vector<2>,
    /// How it moves.
    pub motion: StructureMotion,
    /// How its boundary particles are laid out.
    pub layout: Layout,
}

/// How a structure moves.
#[derive(Clone)]
pub enum StructureMotion {
    /// Fixed in place.
    Fixed,
    /// A prescribed pose over time.
    Prescribed(PoseFn<2>),
    /// Free under the fluid's loads and gravity.
    Floating {
        /// Its mass properties.
        mass: Mass,
        /// Free degrees of freedom: surge (x), heave (z), roll (rotation in x–z).
        free: [bool; 3],
        /// A hold pose before the release (a decay test), if any.
        hold: Option<Hold<2>>,
        /// A spring and damper restraining it, if any.
        spring: Option<Spring>,
    },
}

/// The mass properties of a floating body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mass {
    /// Uniform density `ρ_b` [kg m⁻³] over the shape ([`Floating::uniform`]); the reference
    /// point is the centroid.
    Uniform {
        /// Density [kg m⁻³].
        density: Real,
    },
    /// Given mass \[kg\] and moment of inertia about the reference point [kg m²] (per metre of
    /// width).
    Given {
        /// Mass \[kg\].
        mass: Real,
        /// Moment of inertia [kg m²].
        inertia: Real,
    },
}

/// The rigid bodies of a scene in body order (tank 0, the paddle 1 if any, the structures),
/// with the geometry they add and the travels that size the domain.
#[derive(Clone)]
pub struct SceneBodies {
    /// The paddle wall for [`build`], if any.
    pub paddle: Option<PaddleSpec>,
    /// The structures' shapes for [`build`].
    pub solids: Vec<SolidSpec>,
    /// The rigid bodies.
    pub bodies: Vec<RigidBody<2>>,
    /// Furthest travel of the paddle behind its rest position \[m\].
    pub back_travel: Real,
    /// Largest displacement of any point of a moving tank over the run \[m\].
    pub tank_excursion: Real,
}

/// Dummy layers behind each wall layer: `⌈2h/Δx⌉`, so that a wall particle's kernel support
/// (radius `2h`) is full of boundary particles behind it.
pub fn dummy_layers(smoothing_length: Real, spacing: Real) -> usize {
    (2.0 * smoothing_length / spacing - 1e-9).ceil() as usize
}

/// Height of the tallest fluid block above the tank bottom \[m\], the depth scale `H` of the
/// default velocity scale and of the default wavemaker depth.
pub fn fluid_depth<const D: usize>(tank: &Aabb<D>, fluid: &[FluidBlock<D>]) -> Real {
    fluid
        .iter()
        .map(|b| b.region.max[D - 1] - tank.min[D - 1].max(b.region.min[D - 1]))
        .fold(0.0, Real::max)
}

/// The default velocity scale `u_ref = 2 √(g H)` [m/s], `H` the depth scale: the speed of a
/// dam-break front (Ritter), so that water at rest steps with the Δt a flow of that depth would
/// take. With `√(g H)` still water at Δx = 0.02 m, H = 0.5 m (a CFL number of 0.09 on `√(g H)`)
/// grew a surface mode from t ≈ 5 s and blew up at t ≈ 21 s; with the step halved it stayed at
/// rest (docs/decisions/).
pub fn default_velocity_scale(gravity: Real, depth: Real) -> Real {
    2.0 * (gravity * depth).sqrt()
}

/// Default height below which a surge-front probe counts fluid: a tenth of the depth scale
/// above the tank bottom \[m\].
pub fn default_front_height<const D: usize>(tank: &Aabb<D>, depth: Real) -> Real {
    tank.min[D - 1] + 0.1 * depth
}

/// The box a fluid particle must stay in \[m\]: the tank widened by `4h` on every side, its top
/// raised by the tank's largest extent (splashes), its min-x side moved back by the paddle's
/// travel, and every side widened by a moving tank's excursion.
pub fn domain<const D: usize>(
    tank: &Aabb<D>,
    smoothing_length: Real,
    back_travel: Real,
    tank_excursion: Real,
) -> Aabb<D> {
    let h = smoothing_length;
    let extent = tank.max - tank.min;
    let mut domain = Aabb {
        min: tank.min - Vector::<D>::repeat(4.0 * h),
        max: tank.max + Vector::<D>::repeat(4.0 * h),
    };
    domain.max[D - 1] = tank.max[D - 1] + extent[D - 1].max(extent.max());
    domain.min[0] -= back_travel;
    domain.min -= Vector::<D>::repeat(tank_excursion);
    domain.max += Vector::<D>::repeat(tank_excursion);
    domain
}

/// Whether a pressure probe at `position` \[m\] is a wall sensor, which reads the wall
/// particles' pressure over its sensor area ([`Probe::WallPressure`]): on a tank face (within
/// `10⁻⁹ (1 + L)`, `L` the largest coordinate of the tank's corners) or on the surface of one of
/// the `fixed` structures (within `10⁻⁶ Δx`).
pub fn is_wall_sensor<'a>(
    tank: &Aabb<2>,
    fixed: impl IntoIterator<Item = &'a Shape>,
    spacing: Real,
    position: &Vector<2>,
) -> bool {
    let scale = tank
        .min
        .iter()
        .chain(tank.max.iter())
        .map(|v| v.abs())
        .fold(0.0, Real::max);
    let tol = 1e-9 * (1.0 + scale);
    let on_face = (0..2).any(|c| {
        (position[c] - tank.min[c]).abs() <= tol || (position[c] - tank.max[c]).abs() <= tol
    });
    on_face
        || fixed
            .into_iter()
            .any(|shape| on_surface(shape, position, spacing))
}

/// Whether `position` \[m\] lies on the surface of `shape` (within `10⁻⁶ Δx`), where a pressure
/// probe is a sensor read from the wall particles.
pub fn on_surface(shape: &Shape, position: &Vector<2>, spacing: Real) -> bool {
    distance_to_boundary(shape, position) <= 1e-6 * spacing
}

/// The reference point at rest of a structure of `shape` given with `reference` \[m\]: the
/// centroid (its centre of gravity) for a floating body of uniform density, `reference`
/// otherwise. Points in body coordinates are taken about it.
pub fn reference_point(shape: &Shape, reference: Vector<2>, uniform_floating: bool) -> Vector<2> {
    if uniform_floating {
        shape.centroid()
    } else {
        reference
    }
}

impl Scene {
    /// A scene of water in a fixed tank at spacing `spacing` \[m\] with every default: water
    /// ([`WATER_DENSITY`], [`WATER_VISCOSITY`]) under [`GRAVITY`] along −z, `h/Δx` =
    /// [`DEFAULT_SMOOTHING_RATIO`], the hybrid method ([`Method::preset`]), the PPE solver's
    /// defaults ([`crate::pressure::solve::default_params`]), the standard time step with the
    /// default velocity scale ([`default_velocity_scale`]), re-ordering every
    /// [`crate::simulation::DEFAULT_REORDER_INTERVAL`] steps; no bodies, damping or probes, and a
    /// zero `end_time` (set it when the scene has prescribed motions).
    pub fn new(spacing: Real, tank: Aabb<2>, fluid: Vec<FluidBlock<2>>) -> Scene {
        let depth = fluid_depth(&tank, &fluid);
        Scene {
            spacing,
            smoothing_length: DEFAULT_SMOOTHING_RATIO * spacing,
            packing: None,
            tank,
            fluid,
            rest_density: WATER_DENSITY,
            viscosity: WATER_VISCOSITY,
            gravity: Vector::<2>::new(0.0, -GRAVITY),
            method: Method::preset(Stabilization::default()),
            solver: crate::pressure::solve::default_params(),
            on_solver_failure: FailurePolicy::default(),
            time_step: TimeStepParams::standard(default_velocity_scale(GRAVITY, depth)),
            reorder_interval: DEFAULT_REORDER_INTERVAL,
            end_time: 0.0,
            tank_motion: None,
            wavemaker: None,
            structures: Vec::new(),
            damping: Vec::new(),
            coupling: Coupling::default(),
            probes: Vec::new(),
        }
    }

    /// Height of the tallest fluid block above the tank bottom \[m\] ([`fluid_depth`]).
    pub fn depth_scale(&self) -> Real {
        fluid_depth(&self.tank, &self.fluid)
    }

    /// The pivot of a tank motion that names none: the tank's bottom centre \[m\].
    pub fn default_tank_pivot(tank: &Aabb<2>) -> Vector<2> {
        Vector::<2>::new(0.5 * (tank.min[0] + tank.max[0]), tank.min[1])
    }

    /// Body index of structure `index` (tank 0, the paddle 1 if any, then the structures).
    pub fn structure_body(&self, index: usize) -> usize {
        1 + usize::from(self.wavemaker.is_some()) + index
    }

    /// The reference point at rest of structure `s` \[m\] ([`reference_point`]).
    pub fn reference_point(s: &Structure) -> Vector<2> {
        let uniform = matches!(
            s.motion,
            StructureMotion::Floating {
                mass: Mass::Uniform { .. },
                ..
            }
        );
        reference_point(&s.shape, s.reference, uniform)
    }

    /// Whether a pressure probe at `position` is a wall sensor ([`is_wall_sensor`]).
    pub fn is_wall_sensor(&self, position: &Vector<2>) -> bool {
        let fixed = self
            .structures
            .iter()
            .filter(|s| matches!(s.motion, StructureMotion::Fixed))
            .map(|s| &s.shape);
        is_wall_sensor(&self.tank, fixed, self.spacing, position)
    }

    /// The rigid bodies in body order, with the paddle and solid geometry they add.
    pub fn bodies(&self) -> SceneBodies {
        let tank = &self.tank;
        let mut bodies = Vec::new();
        let (pivot, tank_motion) = match &self.tank_motion {
            None => (Self::default_tank_pivot(tank), Motion::Fixed),
            Some(m) => (m.pivot, Motion::Prescribed(m.pose.clone())),
        };
        let extent = (tank.max - tank.min).norm();
        let tank_excursion = match &tank_motion {
            Motion::Prescribed(pose) => largest_excursion(pose, self.end_time, extent),
            _ => 0.0,
        };
        bodies.push(RigidBody::new("tank", pivot, tank_motion));
        let mut paddle = None;
        let mut back_travel = 0.0;
        if let Some(w) = &self.wavemaker {
            let pose = w.paddle.pose(w.drive.clone());
            back_travel = w
                .paddle
                .back_travel(&pose, self.end_time, tank.min[1], tank.max[1]);
            paddle = Some(PaddleSpec {
                body: bodies.len() as u16,
                back_travel,
            });
            let origin = w.paddle.origin(&tank.min);
            bodies.push(RigidBody::new("paddle", origin, Motion::Prescribed(pose)));
        }
        let mut solids = Vec::new();
        for s in &self.structures {
            let origin = Self::reference_point(s);
            let mut hold_pose = None;
            let motion = match &s.motion {
                StructureMotion::Fixed => Motion::Fixed,
                StructureMotion::Prescribed(pose) => Motion::Prescribed(pose.clone()),
                StructureMotion::Floating {
                    mass,
                    free,
                    hold,
                    spring,
                } => {
                    hold_pose.clone_from(hold);
                    let body = match *mass {
                        Mass::Uniform { density } => Floating::uniform(&s.shape, density, *free).0,
                        Mass::Given { mass, inertia } => Floating {
                            mass,
                            inertia,
                            free: *free,
                            spring: None,
                        },
                    };
                    Motion::Floating(Floating {
                        spring: *spring,
                        ..body
                    })
                }
            };
            solids.push(SolidSpec {
                shape: s.shape.clone(),
                body: bodies.len() as u16,
                layout: s.layout,
            });
            let mut body = RigidBody::new(s.name.clone(), origin, motion);
            if let Some(hold) = hold_pose {
                body = body.held_until(hold);
            }
            bodies.push(body);
        }
        SceneBodies {
            paddle,
            solids,
            bodies,
            back_travel,
            tank_excursion,
        }
    }

    /// The geometry to fill, with the bodies' paddle and solids.
    pub fn geometry(&self, bodies: &SceneBodies) -> Geometry<2> {
        Geometry {
            spacing: self.spacing,
            tank: self.tank,
            dummy_layers: dummy_layers(self.smoothing_length, self.spacing),
            fluid: self.fluid.clone(),
            paddle: bodies.paddle,
            solids: bodies.solids.clone(),
            fitted_clearance: if self.packing.is_some() {
                0.0
            } else {
                FITTED_FLUID_CLEARANCE
            },
        }
    }

    /// The simulation parameters; the domain box follows from the bodies' travels, and fluid
    /// that leaves it over the tank walls has spilled.
    pub fn params(&self, bodies: &SceneBodies) -> Params<2> {
        Params {
            rest_density: self.rest_density,
            viscosity: self.viscosity,
            gravity: self.gravity,
            spacing: self.spacing,
            smoothing_length: self.smoothing_length,
            method: self.method,
            solver: self.solver,
            on_solver_failure: self.on_solver_failure,
            time_step: self.time_step,
            reorder_interval: self.reorder_interval,
            spill_height: self.tank.max[1],
            damping: self.damping.clone(),
            domain: domain(
                &self.tank,
                self.smoothing_length,
                bodies.back_travel,
                bodies.tank_excursion,
            ),
        }
    }

    /// The simulation of this scene at `t = 0`, with its rigid bodies and coupling.
    pub fn build(&self) -> Simulation<2> {
        self.simulation(&self.bodies())
    }

    /// The simulation at `t = 0` with `bodies`, this scene's [`Scene::bodies`] (for a caller
    /// that reports them too).
    pub fn simulation(&self, bodies: &SceneBodies) -> Simulation<2> {
        let particles = build(&self.geometry(bodies), self.rest_density);
        let mut sim = Simulation::new(self.params(bodies), particles)
            .with_bodies(bodies.bodies.clone())
            .with_coupling(self.coupling);
        if let Some(packing) = &self.packing {
            // Air: in the tank, outside every fluid region and every solid.
            let air = |r: &Vector<2>| {
                self.tank.contains(r)
                    && !self.fluid.iter().any(|b| b.region.contains(r))
                    && !bodies.solids.iter().any(|s| s.shape.contains(r))
            };
            sim.packed = Some(sim.pack(packing, air, self.tank.min));
        }
        sim
    }
}
