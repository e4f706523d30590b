//! Rigid bodies: the tank, wavemaker paddles, structures and floating bodies (docs/theory.md §12).
//!
//! Every boundary particle belongs to one rigid body (`Particles::body`; body 0 is the tank).
//! A body's pose is a translation `X` of its reference point `o` and a rotation `θ` in the
//! plane of the first and the vertical axis (x–z; counter-clockwise positive with x to the right
//! and z up). A particle with rest position `r0` is at
//!
//! ```text
//! q = R(θ)(r0 − o),   r = o + X + q,   U = Ẋ + θ̇ J q,   U̇ = Ẍ + θ̈ J q − θ̇² q,   n = R(θ) n0
//! ```
//!
//! with `J q = (−q_z, q_x)` the quarter turn (eq. 12.1). `U` and `U̇` enter the PPE source and the
//! wall rows (docs/theory.md §5). Loads are the pressure force and moment from the wall
//! particles (eq. 12.2); floating bodies move under them with gravity (eq. 12.3), coupled to the
//! pressure solve by Aitken-relaxed sub-iterations (eq. 12.4).
//!
//! **Planar only.** The pose has one angle, in the x–z plane, and the floating dynamics three
//! degrees of freedom: that is rigid-body motion in 2D, not in 3D. The types are generic over
//! `D` because the particles are, but building bodies (and so a `Simulation`) at `D ≠ 2` is a
//! compile-time error ([`Planar`]), instead of running with wrong kinematics. 3D bodies need a
//! rotation type per dimension (a unit quaternion and an angular-velocity vector).

pub mod hydrostatics;
pub mod motion;

use crate::math::{planar_cross as cross, sum_by, Matrix, Real, Vector};
use crate::particles::solids::Shape;
use crate::particles::Particles;
use rayon::prelude::*;
use std::sync::Arc;

/// The compile-time refusal of bodies outside 2D: evaluating [`Planar::ONLY`] for `D ≠ 2`
/// stops the build with its message (the constructors below evaluate it).
pub struct Planar<const D: usize>;

impl<const D: usize> Planar<D> {
    /// `()` for `D = 2`; a compile-time error naming the missing 3D rotation otherwise.
    pub const ONLY: () = assert!(
        D == 2,
        "isph: rigid bodies (and so a Simulation) are 2D only: one rotation angle in the x-z \
         plane; 3D bodies are not implemented yet"
    );
}

/// Pose of a rigid body relative to its rest pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<const D: usize> {
    /// Translation of the reference point `X` \[m\].
    pub offset: Vector<D>,
    /// Rotation about the reference point in the x–z plane `θ` \[rad\], counter-clockwise.
    pub angle: Real,
}

/// A prescribed pose as a function of time \[s\] (defined for every `t`, including `t < 0`).
pub type PoseFn<const D: usize> = Arc<dyn Fn(Real) -> Pose<D> + Send + Sync>;

/// Mass properties and free degrees of freedom of a floating body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floating {
    /// Mass `m` \[kg\] (per metre of width in 2D).
    pub mass: Real,
    /// Moment of inertia about the centre of gravity for the x–z rotation `I_G` [kg m²]
    /// (per metre of width in 2D).
    pub inertia: Real,
    /// Free degrees of freedom: surge (x), heave (z), pitch/roll (rotation in x–z).
    pub free: [bool; 3],
    /// A linear spring and damper holding the body, if any (a moored or spring-restrained
    /// model).
    pub spring: Option<Spring>,
}

/// A linear spring and damper on each degree of freedom of a floating body, anchored where the
/// body is at rest (offset and angle zero): the generalised force on degree of freedom `k` is
/// `F_k = −K_k q_k − C_k q̇_k`, with `q = (X_x, X_z, θ)` (eq. 12.3). Per metre of width in 2D.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Spring {
    /// Stiffness `K` in surge \[N m⁻¹\], heave \[N m⁻¹\] and roll \[N m rad⁻¹\] (per metre of
    /// width).
    pub stiffness: [Real; 3],
    /// Damping `C` in surge \[N s m⁻¹\], heave \[N s m⁻¹\] and roll \[N m s rad⁻¹\] (per metre of
    /// width).
    pub damping: [Real; 3],
}

impl Spring {
    /// The generalised force `(F_x, F_z, M)` \[N, N, N m\] of the spring and damper at pose
    /// and velocity `state`.
    pub fn force<const D: usize>(&self, state: &RigidState<D>) -> [Real; 3] {
        let q = [state.offset[0], state.offset[D - 1], state.angle];
        let v = [
            state.velocity[0],
            state.velocity[D - 1],
            state.angular_velocity,
        ];
        std::array::from_fn(|k| -self.stiffness[k] * q[k] - self.damping[k] * v[k])
    }
}

impl Floating {
    /// A body of uniform density `ρ_b` [kg m⁻³] filling `shape`: mass `ρ_b A` and moment of
    /// inertia `ρ_b ∫(x² + z²) dA` about the centroid, returned with the centroid \[m\], which is
    /// its centre of gravity and so its reference point.
    pub fn uniform(shape: &Shape, density: Real, free: [bool; 3]) -> (Floating, Vector<2>) {
        let centroid = shape.centroid();
        let body = Floating {
            mass: density * shape.area(),
            inertia: density * shape.second_moment_about(&centroid),
            free,
            spring: None,
        };
        (body, centroid)
    }
}

/// A floating body held on a prescribed pose until it is released (a decay test: the body is
/// heeled or lifted while the water settles, then let go from rest).
#[derive(Clone)]
pub struct Hold<const D: usize> {
    /// Pose while held; it should come to rest before `until` (the body is released with the
    /// velocity and acceleration it has then).
    pub pose: PoseFn<D>,
    /// Release time \[s\]: the body floats for `t > until`.
    pub until: Real,
}

impl<const D: usize> std::fmt::Debug for Hold<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Hold {{ until: {} }}", self.until)
    }
}

/// How a body moves.
#[derive(Clone)]
pub enum Motion<const D: usize> {
    /// Fixed: `U = U̇ = 0`.
    Fixed,
    /// Prescribed pose; `U` and `U̇` are central differences of it over ±[`FD_STEP`].
    Prescribed(PoseFn<D>),
    /// Moves under gravity and the fluid load; the reference point is its centre of gravity.
    Floating(Floating),
}

impl<const D: usize> std::fmt::Debug for Motion<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Motion::Fixed => write!(f, "Fixed"),
            Motion::Prescribed(_) => write!(f, "Prescribed(..)"),
            Motion::Floating(b) => write!(f, "Floating({b:?})"),
        }
    }
}

/// Half-width of the central differences that give a prescribed motion's `U` and `U̇` \[s\]:
/// the truncation error is `δ²/6 |X'''|` (about 10⁻⁸ relative for a wave period of 1 s) and
/// the round-off `ε |X| / δ²` stays below 10⁻⁹ m s⁻² for strokes under 1 m.
pub const FD_STEP: Real = 1e-4;

/// Kinematic state of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigidState<const D: usize> {
    /// Translation `X` \[m\].
    pub offset: Vector<D>,
    /// Rotation `θ` \[rad\].
    pub angle: Real,
    /// Velocity of the reference point `Ẋ` [m s⁻¹].
    pub velocity: Vector<D>,
    /// Angular velocity `θ̇` [rad s⁻¹].
    pub angular_velocity: Real,
    /// Acceleration of the reference point `Ẍ` [m s⁻²].
    pub acceleration: Vector<D>,
    /// Angular acceleration `θ̈` [rad s⁻²].
    pub angular_acceleration: Real,
}

impl<const D: usize> Default for RigidState<D> {
    fn default() -> Self {
        Self {
            offset: Vector::<D>::zeros(),
            angle: 0.0,
            velocity: Vector::<D>::zeros(),
            angular_velocity: 0.0,
            acceleration: Vector::<D>::zeros(),
            angular_acceleration: 0.0,
        }
    }
}

/// Fluid load on a body: pressure force and moment about its current reference point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Load<const D: usize> {
    /// Force on the body \[N\] (per metre of width in 2D).
    pub force: Vector<D>,
    /// Moment about the reference point, counter-clockwise in x–z [N m] (per metre in 2D).
    pub moment: Real,
}

impl<const D: usize> Default for Load<D> {
    fn default() -> Self {
        Self {
            force: Vector::<D>::zeros(),
            moment: 0.0,
        }
    }
}

/// One rigid body.
#[derive(Clone, Debug)]
pub struct RigidBody<const D: usize> {
    /// Name (column prefix in the outputs).
    pub name: String,
    /// Reference point at rest `o` \[m\]: the pivot of a prescribed rotation, the centre of
    /// gravity of a floating body, the point moments are taken about.
    pub origin: Vector<D>,
    /// How it moves.
    pub motion: Motion<D>,
    /// State at `t^n`.
    pub state: RigidState<D>,
    /// State at `t^{n+1}` (predicted in S1, final after the pressure solve).
    pub next: RigidState<D>,
    /// Fluid load of the last pressure solve.
    pub load: Load<D>,
    /// A floating body's pose before its release (`None`: free from the start).
    pub hold: Option<Hold<D>>,
    /// Whether the body is held in the current step.
    held: bool,
    aitken: Aitken,
}

impl<const D: usize> RigidBody<D> {
    /// A body at rest.
    pub fn new(name: impl Into<String>, origin: Vector<D>, motion: Motion<D>) -> Self {
        let () = Planar::<D>::ONLY;
        Self {
            name: name.into(),
            origin,
            motion,
            state: RigidState::default(),
            next: RigidState::default(),
            load: Load::default(),
            hold: None,
            held: false,
            aitken: Aitken::default(),
        }
    }

    /// The body held on `hold.pose` until `hold.until` (floating bodies only; see [`Hold`]).
    pub fn held_until(mut self, hold: Hold<D>) -> Self {
        self.hold = Some(hold);
        self
    }

    /// The pose function that drives the body at `t` [s]: its prescribed motion, or its hold
    /// before release.
    fn driven_pose(&self, t: Real) -> Option<&PoseFn<D>> {
        match (&self.motion, &self.hold) {
            (Motion::Prescribed(pose), _) => Some(pose),
            (Motion::Floating(_), Some(h)) if t <= h.until => Some(&h.pose),
            _ => None,
        }
    }

    /// Current position of the reference point `o + X` \[m\].
    pub fn reference_point(&self) -> Vector<D> {
        self.origin + self.state.offset
    }
}

/// Coupling of floating bodies with the pressure solve (eq. 12.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// Converged when the change of every body's generalised acceleration is below this times
    /// `|g|` [-].
    pub tolerance: Real,
    /// Most pressure solves per step.
    pub max_iterations: usize,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            max_iterations: 30,
        }
    }
}

/// Aitken's Δ² relaxation of the fixed-point iteration on the body acceleration
/// (Küttler & Wall 2008, *Comput. Mech.* 43:61–72).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Aitken {
    omega: Real,
    last: Option<[Real; 3]>,
}

impl Default for Aitken {
    fn default() -> Self {
        Self {
            omega: 1.0,
            last: None,
        }
    }
}

/// What a restart needs of one body beyond its scene (shape, motion, mass): its states at
/// `t^n` and `t^{n+1}`, its last load, whether it is held, and its coupling relaxation factor
/// (carried from step to step). Opaque: taken by [`Bodies::dynamic_states`], put back by
/// [`Bodies::restore_dynamic_states`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyState<const D: usize> {
    state: RigidState<D>,
    next: RigidState<D>,
    load: Load<D>,
    held: bool,
    aitken: Aitken,
}

/// All rigid bodies of a simulation and the rest positions of their particles.
#[derive(Clone, Debug)]
pub struct Bodies<const D: usize> {
    /// The bodies; index = `Particles::body` value.
    pub list: Vec<RigidBody<D>>,
    /// Sub-iteration settings for floating bodies.
    pub coupling: Coupling,
    rest_position: Vec<Vector<D>>,
    rest_normal: Vec<Vector<D>>,
}

/// Position, velocity, acceleration and (rotated) normal of a body point with rest position
/// `r0` and rest normal `n0` (eq. 12.1).
fn point_kinematics<const D: usize>(
    origin: &Vector<D>,
    s: &RigidState<D>,
    r0: &Vector<D>,
    n0: &Vector<D>,
) -> [Vector<D>; 4] {
    let q = rotate(&(r0 - origin), s.angle);
    let jq = quarter_turn(&q);
    [
        origin + s.offset + q,
        s.velocity + jq * s.angular_velocity,
        s.acceleration + jq * s.angular_acceleration - q * s.angular_velocity.powi(2),
        rotate(n0, s.angle),
    ]
}

/// `R(θ) v`: rotation in the plane of axes 0 and `D − 1`.
pub fn rotate<const D: usize>(v: &Vector<D>, angle: Real) -> Vector<D> {
    let (s, c) = angle.sin_cos();
    let mut r = *v;
    r[0] = c * v[0] - s * v[D - 1];
    r[D - 1] = s * v[0] + c * v[D - 1];
    r
}

/// `R(θ)` as a matrix: the rotation in the plane of axes 0 and `D − 1`.
fn rotation_matrix<const D: usize>(angle: Real) -> Matrix<D> {
    let (s, c) = angle.sin_cos();
    let mut r = Matrix::<D>::identity();
    r[(0, 0)] = c;
    r[(0, D - 1)] = -s;
    r[(D - 1, 0)] = s;
    r[(D - 1, D - 1)] = c;
    r
}

/// `J v = (−v_z, v_x)` in the plane of axes 0 and `D − 1` (zero elsewhere).
fn quarter_turn<const D: usize>(v: &Vector<D>) -> Vector<D> {
    let mut r = Vector::<D>::zeros();
    r[0] = -v[D - 1];
    r[D - 1] = v[0];
    r
}

/// State of a prescribed pose at `t` with `U`, `U̇` by central differences.
fn prescribed_state<const D: usize>(pose: &PoseFn<D>, t: Real) -> RigidState<D> {
    let (m, c, p) = (pose(t - FD_STEP), pose(t), pose(t + FD_STEP));
    let h = FD_STEP;
    RigidState {
        offset: c.offset,
        angle: c.angle,
        velocity: (p.offset - m.offset) / (2.0 * h),
        angular_velocity: (p.angle - m.angle) / (2.0 * h),
        acceleration: (p.offset - c.offset * 2.0 + m.offset) / (h * h),
        angular_acceleration: (p.angle - 2.0 * c.angle + m.angle) / (h * h),
    }
}

impl<const D: usize> Bodies<D> {
    /// Bodies over `particles` (rest positions taken now). `list[0]` is the tank; a list
    /// shorter than the largest body index in `particles` is completed with fixed bodies.
    pub fn new(particles: &Particles<D>, mut list: Vec<RigidBody<D>>) -> Self {
        let () = Planar::<D>::ONLY;
        let n_bodies = particles
            .body
            .iter()
            .map(|&b| b as usize + 1)
            .max()
            .unwrap_or(1);
        while list.len() < n_bodies {
            let name = if list.is_empty() {
                "tank".to_string()
            } else {
                format!("body{}", list.len())
            };
            list.push(RigidBody::new(name, Vector::<D>::zeros(), Motion::Fixed));
        }
        let b = particles.boundary();
        let mut bodies = Self {
            list,
            coupling: Coupling::default(),
            rest_position: particles.position[b.clone()].to_vec(),
            rest_normal: particles.normal[particles.walls()].to_vec(),
        };
        for body in &mut bodies.list {
            body.state = body
                .driven_pose(0.0)
                .map_or_else(RigidState::default, |pose| prescribed_state(pose, 0.0));
            body.next = body.state;
        }
        bodies
    }

    /// Each body's dynamic state, in list order (for a checkpoint).
    pub fn dynamic_states(&self) -> Vec<BodyState<D>> {
        self.list
            .iter()
            .map(|b| BodyState {
                state: b.state,
                next: b.next,
                load: b.load,
                held: b.held,
                aitken: b.aitken,
            })
            .collect()
    }

    /// Puts back the dynamic states taken by [`Bodies::dynamic_states`] from a simulation of
    /// the same scene. Errors (and changes nothing) when the number of bodies differs.
    pub fn restore_dynamic_states(&mut self, states: &[BodyState<D>]) -> Result<(), String> {
        if states.len() != self.list.len() {
            return Err(format!(
                "{} bodies saved, the case has {}",
                states.len(),
                self.list.len()
            ));
        }
        for (b, s) in self.list.iter_mut().zip(states) {
            b.state = s.state;
            b.next = s.next;
            b.load = s.load;
            b.held = s.held;
            b.aitken = s.aitken;
        }
        Ok(())
    }

    /// Whether any body floats.
    pub fn has_floating(&self) -> bool {
        self.list
            .iter()
            .any(|b| matches!(b.motion, Motion::Floating(_)))
    }

    /// Whether every body is fixed (nothing to place).
    pub fn all_fixed(&self) -> bool {
        self.list.iter().all(|b| matches!(b.motion, Motion::Fixed))
    }

    /// S1: the state of every body at `t_next = t^n + Δt`, and the boundary particles'
    /// position `r*`, velocity `U`, acceleration `U̇` and normal there. Prescribed bodies take
    /// their pose (as do floating bodies still held); floating bodies are predicted with the
    /// last acceleration, `X* = X + Δt Ẋ + ½ Δt² Ẍ` (the sub-iterations correct `U` and `U̇`,
    /// eq. 12.4).
    pub fn place(&mut self, t_next: Real, dt: Real, particles: &mut Particles<D>) {
        for body in &mut self.list {
            let s = body.state;
            let driven = body
                .driven_pose(t_next)
                .map(|pose| prescribed_state(pose, t_next));
            body.held = matches!(body.motion, Motion::Floating(_)) && driven.is_some();
            body.next = match (&body.motion, driven) {
                (_, Some(state)) => state,
                (Motion::Fixed, _) => RigidState::default(),
                (_, None) => RigidState {
                    offset: s.offset + s.velocity * dt + s.acceleration * (0.5 * dt * dt),
                    angle: s.angle
                        + s.angular_velocity * dt
                        + 0.5 * dt * dt * s.angular_acceleration,
                    velocity: s.velocity + s.acceleration * dt,
                    angular_velocity: s.angular_velocity + s.angular_acceleration * dt,
                    ..s
                },
            };
            body.aitken.last = None;
        }
        if self.all_fixed() && t_next > dt {
            return;
        }
        self.write_kinematics(particles, true);
    }

    /// Writes the `next` kinematics into the boundary particles: `r*` (if `positions`), `U`
    /// (into `velocity_star`), `U̇` and the rotated wall normals.
    fn write_kinematics(&self, particles: &mut Particles<D>, positions: bool) {
        let b = particles.boundary();
        let n_wall = particles.walls().len();
        let (list, rest, rest_n) = (&self.list, &self.rest_position, &self.rest_normal);
        let body = &particles.body;
        let zero = Vector::<D>::zeros();
        particles.position_star[b.clone()]
            .par_iter_mut()
            .zip(particles.velocity_star[b.clone()].par_iter_mut())
            .zip(particles.acceleration[b.clone()].par_iter_mut())
            .zip(particles.normal[b].par_iter_mut())
            .enumerate()
            .for_each(|(i, (((r, u), a), n))| {
                let rb = &list[body[i] as usize];
                let n0 = if i < n_wall { &rest_n[i] } else { &zero };
                let [ri, ui, ai, ni] = point_kinematics(&rb.origin, &rb.next, &rest[i], n0);
                if positions {
                    *r = ri;
                }
                *u = ui;
                *a = ai;
                *n = ni;
            });
    }

    /// Pressure force and moment on every body from its wall particles at `r*` (docs/theory.md §12.2;
    /// eqs. 12.2, 12.2b): `F = Σ_w F_w`, `M = Σ_w [(r_w − c) × F_w + M_w]`, with `c` the body's
    /// reference point at `t^{n+1}` and, for the surface pieces each wall particle stands for
    /// ([`crate::particles::surface::SurfaceMoments`], turned with the body),
    /// `F_w = −P_w ΔA_w n_w − ρ0 T_w (g − U̇_w)`, `M_w = −P_w q_w − ρ0 (g − U̇_w)·Q_w`.
    /// Viscous stress is not included.
    ///
    /// A wall particle sits Δx/2 inside the solid, so its pressure is carried to the centre of
    /// each piece of surface it stands for, `P_k = P_w + ρ0 (g − U̇_w)·d_k`, the wall's momentum
    /// balance (eq. 6.5): the load is then exact for hydrostatics on any polygon whose pieces tile
    /// its edges. Without it the bottom of a floating box would read the pressure half a
    /// spacing shallower than its face, and a corner's pieces would act at the corner. Dry wall
    /// particles (`wet` false: no fluid neighbour, `P = 0` by eq. 6.3) carry no load, nor do
    /// those whose pieces cancel (`ΔA_w = 0`, inside a plate one cell thick), and the negative
    /// extrapolated pressure of waterline wall particles counts as 0.
    pub fn measure_loads(
        &mut self,
        particles: &Particles<D>,
        wet: &[bool],
        rest_density: Real,
        gravity: Vector<D>,
    ) {
        let n_wall = particles.walls().len();
        let p = particles;
        for (k, body) in self.list.iter_mut().enumerate() {
            let c = body.origin + body.next.offset;
            let turn = rotation_matrix::<D>(body.next.angle);
            let element = |i: usize| -> Option<(Vector<D>, Real)> {
                if p.body[i] as usize != k || p.area[i] == 0.0 || !wet[i] {
                    return None;
                }
                // A waterline wall particle (flagged free surface) takes its pressure by
                // hydrostatic extrapolation from the fluid (eq. 6.5), which turns negative above
                // the water: counted as 0 (suction is kept on submerged walls).
                let p_w = if p.free_surface[i] {
                    p.pressure[i].max(0.0)
                } else {
                    p.pressure[i]
                };
                let (f, m) = p.surface[i].rotated(&turn).load(
                    &(p.normal[i] * p.area[i]),
                    p_w,
                    rest_density,
                    &(gravity - p.acceleration[i]),
                );
                Some((f, cross(&(p.position_star[i] - c), &f) + m))
            };
            let mut force = Vector::<D>::zeros();
            for d in 0..D {
                force[d] = sum_by(n_wall, |i| element(i).map_or(0.0, |(f, _)| f[d]));
            }
            let moment = sum_by(n_wall, |i| element(i).map_or(0.0, |(_, m)| m));
            body.load = Load { force, moment };
        }
    }

    /// One sub-iteration of the floating-body coupling (eq. 12.4): each floating body's
    /// acceleration from its load, `Ẍ = F/m + g`, `θ̈ = M/I_G` on its free degrees of freedom
    /// (with a [`Spring`], its force at the predicted pose and the iterate's velocity added to
    /// `F` and `M`), relaxed by Aitken's Δ²; `next` velocity and pose are re-predicted with it, and the
    /// boundary `U` and `U̇` rewritten (positions stay at the predicted `r*`). Returns whether
    /// every floating body has converged (then nothing was changed).
    pub fn relax_floating(
        &mut self,
        gravity: Vector<D>,
        dt: Real,
        particles: &mut Particles<D>,
    ) -> bool {
        let tol = self.coupling.tolerance * gravity.norm().max(1.0);
        let mut converged = true;
        for body in &mut self.list {
            let Motion::Floating(f) = body.motion else {
                continue;
            };
            if body.held {
                continue;
            }
            let radius = (f.inertia / f.mass).sqrt();
            let (mut force, mut moment) = (body.load.force, body.load.moment);
            if let Some(spring) = &f.spring {
                let [fx, fz, m] = spring.force(&body.next);
                force[0] += fx;
                force[D - 1] += fz;
                moment += m;
            }
            let target_lin = force / f.mass + gravity;
            let target = [
                target_lin[0],
                target_lin[D - 1],
                moment / f.inertia * radius,
            ];
            let now = [
                body.next.acceleration[0],
                body.next.acceleration[D - 1],
                body.next.angular_acceleration * radius,
            ];
            let residual: [Real; 3] =
                std::array::from_fn(|c| if f.free[c] { target[c] - now[c] } else { 0.0 });
            let norm = residual.iter().map(|r| r * r).sum::<Real>().sqrt();
            if norm <= tol {
                continue;
            }
            converged = false;
            let a = &mut body.aitken;
            if let Some(last) = a.last {
                let diff: [Real; 3] = std::array::from_fn(|c| residual[c] - last[c]);
                let dd: Real = diff.iter().map(|d| d * d).sum();
                if dd > 0.0 {
                    let num: Real = last.iter().zip(&diff).map(|(l, d)| l * d).sum();
                    a.omega = (-a.omega * num / dd).clamp(-2.0, 2.0);
                }
            } else {
                a.omega = a.omega.abs().clamp(0.05, 1.0);
            }
            a.last = Some(residual);
            let new: [Real; 3] = std::array::from_fn(|c| now[c] + a.omega * residual[c]);
            let s = body.state;
            let n = &mut body.next;
            n.acceleration[0] = new[0];
            n.acceleration[D - 1] = new[1];
            n.angular_acceleration = new[2] / radius;
            n.velocity = s.velocity + n.acceleration * dt;
            n.angular_velocity = s.angular_velocity + n.angular_acceleration * dt;
        }
        if !converged {
            self.write_kinematics(particles, false);
        }
        converged
    }

    /// S8: the bodies take their `t^{n+1}` state; floating bodies integrate
    /// `X^{n+1} = X^n + Δt (Ẋ^n + Ẋ^{n+1})/2` (and likewise `θ`), and every boundary particle
    /// is put at its final pose with its velocity.
    pub fn advance(&mut self, dt: Real, particles: &mut Particles<D>) {
        let mut moved = false;
        for body in &mut self.list {
            if matches!(body.motion, Motion::Floating(_)) && !body.held {
                let (s, n) = (body.state, &mut body.next);
                n.offset = s.offset + (s.velocity + n.velocity) * (0.5 * dt);
                n.angle = s.angle + 0.5 * dt * (s.angular_velocity + n.angular_velocity);
            }
            moved |= !matches!(body.motion, Motion::Fixed);
            body.state = body.next;
        }
        let b = particles.boundary();
        if moved {
            self.write_kinematics(particles, true);
        }
        let (star, pos) = (
            &particles.position_star[b.clone()],
            &mut particles.position[b.clone()],
        );
        pos.copy_from_slice(star);
        let (vstar, vel) = (
            &particles.velocity_star[b.clone()],
            &mut particles.velocity[b],
        );
        vel.copy_from_slice(vstar);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floating body on a surge spring, out of the water (no load, no gravity), set off at
    /// `v0`: its surge follows `x = (v0/ω) sin ωt`, `ω = √(K/m)`. The integration of eq. 12.3
    /// (velocity from the new acceleration, position by the trapezoid) damps the oscillation at
    /// about `ω² Δt / 2` per second, first order in Δt: the error must halve with Δt. With a
    /// damper the decay over a period is `exp(−2π ζ/√(1−ζ²))`, `ζ = C/(2√(Km))`.
    #[test]
    fn a_spring_restrained_body_oscillates_at_its_natural_frequency() {
        use crate::particles::lattice::{build, Aabb, Geometry, SolidSpec};
        use crate::particles::solids::Shape;
        use std::f64::consts::PI;
        let geometry = Geometry::<2> {
            spacing: 0.05,
            tank: Aabb {
                min: Vector::<2>::new(0.0, 0.0),
                max: Vector::<2>::new(1.0, 1.0),
            },
            dummy_layers: 2,
            fluid: Vec::new(),
            paddle: None,
            solids: vec![SolidSpec {
                shape: Shape::Rectangle {
                    min: Vector::<2>::new(0.4, 0.4),
                    max: Vector::<2>::new(0.6, 0.6),
                },
                body: 1,
                layout: Default::default(),
            }],
            fitted_clearance: crate::particles::fitted::FITTED_FLUID_CLEARANCE,
        };
        let (mass, stiffness, v0): (Real, Real, Real) = (2.0, 50.0, 0.1);
        let omega = (stiffness / mass).sqrt();
        // Surge over 2 s (1.6 periods) at step `dt` with damper `damping`.
        let run = |damping: Real, dt: Real| {
            let mut particles = build(&geometry, 1000.0);
            let body = RigidBody::new(
                "box",
                Vector::<2>::new(0.5, 0.5),
                Motion::Floating(Floating {
                    mass,
                    inertia: 0.1,
                    free: [true, false, false],
                    spring: Some(Spring {
                        stiffness: [stiffness, 0.0, 0.0],
                        damping: [damping, 0.0, 0.0],
                    }),
                }),
            );
            let tank = RigidBody::new("tank", Vector::<2>::zeros(), Motion::Fixed);
            let mut bodies = Bodies::new(&particles, vec![tank, body]);
            bodies.list[1].state.velocity[0] = v0;
            // Converge the coupling to round-off: what is left is the time integration's error.
            bodies.coupling.tolerance = 1e-12;
            let g = Vector::<2>::zeros();
            let steps = (2.0 / dt).round() as usize;
            let mut x = Vec::with_capacity(steps);
            for n in 1..=steps {
                bodies.place(n as Real * dt, dt, &mut particles);
                while !bodies.relax_floating(g, dt, &mut particles) {}
                bodies.advance(dt, &mut particles);
                x.push((n as Real * dt, bodies.list[1].state.offset[0]));
            }
            x
        };
        let error = |x: &[(Real, Real)]| {
            x.iter()
                .map(|&(t, xt)| (xt - v0 / omega * (omega * t).sin()).abs())
                .fold(0.0, Real::max)
                / (v0 / omega)
        };
        let (coarse, fine) = (error(&run(0.0, 1e-3)), error(&run(0.0, 5e-4)));
        // The damping of the integration, ω² Δt t / 2 = 1 % of the amplitude by t = 1.6 s at 1 ms.
        assert!(coarse < 0.02, "largest error {coarse} of the amplitude");
        assert!(
            (coarse / fine - 2.0).abs() < 0.3,
            "first order in Δt: {coarse} at 1 ms, {fine} at 0.5 ms"
        );
        let x = run(1.0, 5e-4);
        let zeta = 1.0 / (2.0 * (stiffness * mass).sqrt());
        let period = 2.0 * PI / (omega * (1.0 - zeta * zeta).sqrt());
        let peak = |t0: Real| {
            x.iter()
                .filter(|(t, _)| *t >= t0 && *t < t0 + 0.5 * period)
                .map(|&(_, v)| v)
                .fold(Real::MIN, Real::max)
        };
        let ratio = peak(period) / peak(0.0);
        let expected = (-2.0 * PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (ratio / expected - 1.0).abs() < 0.02,
            "{ratio} vs {expected}"
        );
    }

    #[test]
    fn rotation_kinematics_match_finite_differences() {
        let origin = Vector::<2>::new(0.1, -0.2);
        let r0 = Vector::<2>::new(0.5, 0.3);
        let n0 = Vector::<2>::new(1.0, 0.0);
        let pose: PoseFn<2> = Arc::new(|t: Real| Pose {
            offset: Vector::<2>::new(0.05 * (2.0 * t).sin(), 0.02 * t * t),
            angle: 0.3 * (3.0 * t).sin(),
        });
        let at = |t: Real| point_kinematics(&origin, &prescribed_state(&pose, t), &r0, &n0);
        let (t, h) = (0.4, 1e-3);
        let [r, u, a, n] = at(t);
        let [rm, um, _, _] = at(t - h);
        let [rp, up, _, _] = at(t + h);
        assert!(((rp - rm) / (2.0 * h) - u).norm() < 1e-5, "U");
        assert!(((up - um) / (2.0 * h) - a).norm() < 1e-4, "U̇");
        assert!(((r - origin - pose(t).offset).norm() - (r0 - origin).norm()).abs() < 1e-12);
        assert!((n.norm() - 1.0).abs() < 1e-12);
        assert!((n - rotate(&n0, pose(t).angle)).norm() < 1e-12);
    }

    #[test]
    fn counter_clockwise_rotation_and_moment_sign() {
        let v = rotate(&Vector::<2>::new(1.0, 0.0), std::f64::consts::FRAC_PI_2);
        assert!((v - Vector::<2>::new(0.0, 1.0)).norm() < 1e-12);
        // A force +z applied at +x of the reference point turns the body counter-clockwise.
        assert!(cross(&Vector::<2>::new(1.0, 0.0), &Vector::<2>::new(0.0, 1.0)) > 0.0);
    }
}
