//! Prescribed rigid motions: the pose of a piston or flap wavemaker paddle from what drives it
//! and the paddle's furthest travel behind its rest position, sinusoidal and tabulated motions
//! of the tank or a structure, the hold pose of a floating body before its release, and the
//! start-up ramp (docs/theory.md §11–12).
//!
//! A paddle is the tank's min-x wall. Its drive gives the horizontal displacement `X(t)` \[m\]
//! of the face at the still-water level, positive towards the water. A piston translates by
//! `X`; a flap hinged at height `l` above the bed of a flume of depth `h` turns by
//! `θ = −asin(X / (h − l))` (counter-clockwise positive, so a negative angle moves the top
//! towards the water).

use super::{Hold, Pose, PoseFn};
use crate::math::{Real, Vector};
use crate::waves::theory::{smooth_ramp, PaddleKind, RegularPaddle, Solitary};
use std::f64::consts::PI;
use std::sync::Arc;

/// A time signal `t ↦ value` (a displacement \[m\] or an angle \[rad\]).
pub type Signal = Arc<dyn Fn(Real) -> Real + Send + Sync>;

/// Instants sampled over a run to find the largest travel of a prescribed motion: a paddle or
/// tank period at the run's resolution of motion tables and ramps (2000 samples of a 20 s run
/// are 10 ms apart, against wave periods of a second or more).
pub const TRAVEL_SAMPLES: usize = 2000;

/// What drives a paddle.
#[derive(Clone)]
pub enum Drive {
    /// Regular waves of height `height` \[m\] and period `period` \[s\] by first-order (Biesel)
    /// wavemaker theory, ramped up over `ramp_periods` periods ([`RegularPaddle::for_target`]).
    Regular {
        /// Target wave height H \[m\].
        height: Real,
        /// Wave period T \[s\].
        period: Real,
        /// Periods of the start-up ramp [-].
        ramp_periods: Real,
    },
    /// A solitary wave of height `height` \[m\] by Goring's (1978) piston motion.
    Solitary {
        /// Target wave height H \[m\].
        height: Real,
    },
    /// `X(t) = r(t / (n T)) · amplitude · sin(2π t / period)`, with the ramp `r` over
    /// `n = ramp_periods` periods.
    Sinusoidal {
        /// Amplitude at the still-water level \[m\].
        amplitude: Real,
        /// Period \[s\].
        period: Real,
        /// Periods of the start-up ramp [-].
        ramp_periods: Real,
    },
    /// A measured signal: the displacement `X(t)` \[m\] of a piston, or the angle of a flap
    /// \[rad, positive when the top moves towards the water\].
    Table(Signal),
}

/// A wavemaker paddle: its kind and the still water in front of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paddle {
    /// Piston, or flap with its hinge height.
    pub kind: PaddleKind,
    /// Still-water depth at the paddle `h` \[m\].
    pub depth: Real,
    /// `|g|` [m s⁻²].
    pub gravity: Real,
}

impl Paddle {
    /// Height of the hinge above the bed `l` \[m\] (0 for a piston).
    pub fn hinge_height(&self) -> Real {
        match self.kind {
            PaddleKind::Piston => 0.0,
            PaddleKind::Flap { hinge_height } => hinge_height,
        }
    }

    /// The paddle body's reference point: on the min-x wall of the tank at the hinge height
    /// (the bed for a piston) \[m\].
    pub fn origin(&self, tank_min: &Vector<2>) -> Vector<2> {
        Vector::<2>::new(tank_min[0], tank_min[1] + self.hinge_height())
    }

    /// The pose of the paddle body over time under `drive`.
    pub fn pose(&self, drive: Drive) -> PoseFn<2> {
        let (depth, g, kind) = (self.depth, self.gravity, self.kind);
        let x_of_t: Signal = match drive {
            Drive::Regular {
                height,
                period,
                ramp_periods,
            } => {
                let paddle =
                    RegularPaddle::for_target(height, period, depth, g, kind, ramp_periods);
                Arc::new(move |t| paddle.displacement(t))
            }
            Drive::Solitary { height } => {
                let s = Solitary { height, depth, g };
                Arc::new(move |t| s.paddle_displacement(t))
            }
            Drive::Sinusoidal {
                amplitude,
                period,
                ramp_periods,
            } => {
                let (w, tr) = (2.0 * PI / period, ramp_periods * period);
                Arc::new(move |t| ramp(t, tr) * amplitude * (w * t).sin())
            }
            Drive::Table(signal) => {
                if let PaddleKind::Flap { .. } = kind {
                    return Arc::new(move |t| Pose {
                        offset: Vector::<2>::zeros(),
                        angle: -signal(t),
                    });
                }
                signal
            }
        };
        match kind {
            PaddleKind::Piston => Arc::new(move |t| Pose {
                offset: Vector::<2>::new(x_of_t(t), 0.0),
                angle: 0.0,
            }),
            PaddleKind::Flap { hinge_height } => {
                let lever = depth - hinge_height;
                Arc::new(move |t| Pose {
                    offset: Vector::<2>::zeros(),
                    angle: -(x_of_t(t) / lever).clamp(-1.0, 1.0).asin(),
                })
            }
        }
    }

    /// Furthest travel of the paddle face behind its rest position `x = tank_min[0]` over
    /// `[0, duration]` \[m\] (0 if it never moves back), sampled at [`TRAVEL_SAMPLES`] + 1
    /// instants: the floor is extended that far behind the paddle and the domain widened by it.
    /// The face runs from the bed to the tank top `top` \[m\]; for a flap its top end travels
    /// furthest.
    pub fn back_travel(&self, pose: &PoseFn<2>, duration: Real, bed: Real, top: Real) -> Real {
        -self.face_range(pose, duration, bed, top)[0]
    }

    /// Furthest travel of the paddle face into the tank, in front of its rest position, over
    /// `[0, duration]` \[m\] (0 if it never moves forward), sampled as
    /// [`Paddle::back_travel`] is: what a case check compares with the tank's length.
    pub fn forward_travel(&self, pose: &PoseFn<2>, duration: Real, bed: Real, top: Real) -> Real {
        self.face_range(pose, duration, bed, top)[1]
    }

    /// `[min(0, least face x), max(0, largest face x)]` relative to the rest position \[m\]:
    /// both ends of the face (the bed end and the top end `top`) over the sampled instants.
    fn face_range(&self, pose: &PoseFn<2>, duration: Real, bed: Real, top: Real) -> [Real; 2] {
        let hinge = self.hinge_height();
        let ends = [top - (bed + hinge), -hinge];
        (0..=TRAVEL_SAMPLES).fold([0.0, 0.0], |[lo, hi], k| {
            let p = pose(duration * k as Real / TRAVEL_SAMPLES as Real);
            ends.iter()
                .map(|&z| p.offset[0] - p.angle.sin() * z)
                .fold([lo, hi], |[lo, hi], x| [lo.min(x), hi.max(x)])
        })
    }
}

/// Largest displacement of any point of a body of size `extent` \[m\] (its diagonal) under
/// `pose` over `[0, duration]` \[m\], `|X| + |θ| extent` sampled at [`TRAVEL_SAMPLES`] + 1
/// instants: how far a moving tank's walls may carry the fluid, which widens the domain box.
pub fn largest_excursion(pose: &PoseFn<2>, duration: Real, extent: Real) -> Real {
    (0..=TRAVEL_SAMPLES)
        .map(|k| {
            let p = pose(duration * k as Real / TRAVEL_SAMPLES as Real);
            p.offset.norm() + p.angle.abs() * extent
        })
        .fold(0.0, Real::max)
}

/// The start-up ramp of prescribed motions, `r(t / t_r)` with the quintic smoothstep of
/// [`smooth_ramp`] (eq. 11.6); 1 (no ramp) when `t_r ≤ 0` [-].
pub fn ramp(t: Real, ramp_time: Real) -> Real {
    if ramp_time <= 0.0 {
        1.0
    } else {
        smooth_ramp(t / ramp_time)
    }
}

/// The rigid motion `X(t) = s(t) a`, `θ(t) = s(t) θ_a`, `s = r(t / (n T)) sin(2π t / T)`, of a
/// tank or a structure: translation amplitude `amplitude` \[m\], rotation amplitude
/// `angle_amplitude` \[rad\], period `period` \[s\], ramp over `n = ramp_periods` periods.
pub fn sinusoidal(
    amplitude: Vector<2>,
    angle_amplitude: Real,
    period: Real,
    ramp_periods: Real,
) -> PoseFn<2> {
    let (w, tr) = (2.0 * PI / period, ramp_periods * period);
    Arc::new(move |t| {
        let s = ramp(t, tr) * (w * t).sin();
        Pose {
            offset: amplitude * s,
            angle: angle_amplitude * s,
        }
    })
}

/// The rigid motion of three signals: `X = (x(t), z(t))` \[m\] and `θ = angle(t)` \[rad\].
pub fn tabulated(x: Signal, z: Signal, angle: Signal) -> PoseFn<2> {
    Arc::new(move |t| Pose {
        offset: Vector::<2>::new(x(t), z(t)),
        angle: angle(t),
    })
}

/// A floating body's hold before it is let go (a decay test): moved by `offset` \[m\] and turned
/// by `angle` \[rad\] over the first half of `until` \[s\] with the quintic ramp (at rest at both
/// ends), then held there until `until`.
pub fn ramped_hold(offset: Vector<2>, angle: Real, until: Real) -> Hold<2> {
    let ramp_time = 0.5 * until;
    Hold {
        pose: Arc::new(move |t| {
            let s = ramp(t, ramp_time);
            Pose {
                offset: offset * s,
                angle: angle * s,
            }
        }),
        until,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flap() -> Paddle {
        Paddle {
            kind: PaddleKind::Flap { hinge_height: 0.1 },
            depth: 0.5,
            gravity: 9.81,
        }
    }

    #[test]
    fn flap_face_moves_by_the_drive_at_the_still_water_level() {
        let paddle = flap();
        let pose = paddle.pose(Drive::Sinusoidal {
            amplitude: 0.02,
            period: 1.0,
            ramp_periods: 0.0,
        });
        let t = 0.25; // crest of the sine: X = 0.02 m
        let p = pose(t);
        let lever = 0.5 - 0.1;
        // The point of the face at the still-water level, `lever` above the hinge.
        let x_face = -p.angle.sin() * lever;
        assert!((x_face - 0.02).abs() < 1e-12);
        assert!(
            p.angle < 0.0,
            "a flap leaning towards the water turns clockwise"
        );
    }

    #[test]
    fn back_travel_of_a_piston_is_its_largest_negative_displacement() {
        let piston = Paddle {
            kind: PaddleKind::Piston,
            depth: 0.5,
            gravity: 9.81,
        };
        let pose = piston.pose(Drive::Sinusoidal {
            amplitude: 0.03,
            period: 1.0,
            ramp_periods: 0.0,
        });
        let travel = piston.back_travel(&pose, 2.0, 0.0, 1.0);
        assert!((travel - 0.03).abs() < 1e-6, "{travel}");
        let table = piston.pose(Drive::Table(Arc::new(|t| 0.01 * t)));
        assert_eq!(piston.back_travel(&table, 2.0, 0.0, 1.0), 0.0);
    }

    #[test]
    fn flap_table_gives_the_angle_itself() {
        let pose = flap().pose(Drive::Table(Arc::new(|t| 0.1 * t)));
        assert!((pose(2.0).angle + 0.2).abs() < 1e-15);
        assert_eq!(pose(2.0).offset, Vector::<2>::zeros());
    }

    #[test]
    fn excursion_counts_translation_and_rotation() {
        let pose = sinusoidal(Vector::<2>::new(0.03, 0.0), 0.01, 1.0, 0.0);
        let e = largest_excursion(&pose, 1.0, 2.0);
        assert!((e - (0.03 + 0.01 * 2.0)).abs() < 1e-6, "{e}");
    }
}
