//! Probes: pressure at a point, free-surface elevation at a station, surge-front position
//! (docs/theory.md §9). Data only; the CLI writes them to `probes.csv`.

use crate::bodies::rotate;
use crate::math::{Real, Vector};
use crate::particles::ParticleKind;
use crate::simulation::Simulation;

/// What a probe measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probe<const D: usize> {
    /// Pressure \[Pa\] at a point in the fluid by Shepard-normalised kernel interpolation over the
    /// fluid particles within `2h`: `P(x) = Σ_j P_j V_j W(x − r_j) / Σ_j V_j W(x − r_j)`
    /// (eq. 9.1); `NaN` when no fluid particle is within reach (a dry point).
    Pressure {
        /// Point \[m\].
        position: Vector<D>,
    },
    /// Pressure \[Pa\] on a wall sensor: the mean over the sensor face of the piecewise-linear
    /// interpolant of the wall particles' pressures along the wall (eq. 9.1b),
    /// `P = Σ_j w_j P_j / Σ_j w_j`, `w_j = Π_k (1/a) ∫_{−a/2}^{a/2} φ((s_k − s_jk)/Δx) ds_k`, with
    /// `φ` the unit hat function, `s_k` the tangential coordinates (axes other than the wall
    /// normal) relative to the sensor centre and `a` the sensor size. `a = 0` reads the
    /// interpolant at the centre. Only the wall layer of the face nearest to the sensor counts.
    /// Each submerged wall particle's pressure is carried from its centre to the sensor's face
    /// along the normal by the dynamic condition, `P_j + ρ0 (g − U̇_j)·n (x − r_j)·n` (as the loads
    /// carry it, eq. 12.2b): the wall layer lies about `Δx/2` behind the face. Wall particles
    /// flagged at the surface (dry, or at the waterline) are read as they are.
    /// `NaN` when no wall particle is within `2h`.
    WallPressure {
        /// Centre of the sensor, on the wall face \[m\].
        position: Vector<D>,
        /// Sensor size a (diameter, or side) \[m\]; 0 for a point.
        size: Real,
    },
    /// Free-surface elevation \[m\] (the vertical coordinate of the surface) at a horizontal
    /// station: the height where the fluid concentration of the open part of the kernel
    /// support, `C_F(p) = Σ_F V W / (1 − Σ_{W∪D} V W)`, first falls below ½ going up from
    /// `bottom` (linear interpolation between samples `Δx/4` apart; eq. 9.2). Dividing by the
    /// open part makes `C_F ≈ 1` in water next to a wall or the bed and ≈ 0 in air next to it,
    /// so a gauge beside a wall reads the run-up; inside a solid `C_F = 1`, so a gauge over a
    /// submerged structure reads the surface above it. A dry station reads about `bottom`.
    Elevation {
        /// Horizontal coordinates of the station (the first `D − 1` components; the last is ignored) \[m\].
        station: Vector<D>,
        /// Height of the bed below the station, where the scan starts \[m\].
        bottom: Real,
    },
    /// Surge-front position \[m\]: the largest first coordinate among fluid particles below
    /// `max_height` that have at least `min_neighbors` fluid neighbours within `2h` (isolated
    /// droplets are ignored): "the furthest fluid particle on the bed" of the Martin & Moyce
    /// comparison in the project's validation notes. NaN when no particle qualifies.
    Front {
        /// Only particles with last coordinate below this height count \[m\].
        max_height: Real,
        /// Minimum number of fluid neighbours of a counted particle.
        min_neighbors: usize,
    },
    /// Pressure \[Pa\] at a point fixed to rigid body `body`, which moves with it: the point is
    /// `o + X + R(θ) local` (eq. 12.1) with `local` in body coordinates (about the body's
    /// reference point `o`, in its axes at rest). With `size` it is a sensor on the body's
    /// surface, read like [`Probe::WallPressure`] (eq. 9.1b) from the wall particles, whose
    /// normals turn with the body; without, the fluid pressure there ([`Probe::Pressure`]).
    OnBody {
        /// Index of the rigid body (`Simulation::bodies.list`).
        body: usize,
        /// The point in body coordinates \[m\].
        local: Vector<D>,
        /// Sensor size \[m\] of a surface sensor; `None` in the fluid.
        size: Option<Real>,
    },
}

impl<const D: usize> Probe<D> {
    /// Samples the probe on the current state.
    pub fn sample(&self, sim: &Simulation<D>) -> Real {
        match *self {
            Probe::Pressure { position } => pressure_at(sim, &position),
            Probe::WallPressure { position, size } => wall_pressure_at(sim, &position, size),
            Probe::Elevation { station, bottom } => elevation_at(sim, &station, bottom),
            Probe::Front {
                max_height,
                min_neighbors,
            } => front(sim, max_height, min_neighbors),
            Probe::OnBody { body, local, size } => {
                let position = on_body(sim, body, &local);
                match size {
                    Some(a) => wall_pressure_at(sim, &position, a),
                    None => pressure_at(sim, &position),
                }
            }
        }
    }
}

/// Where the point `local` of body `body` (body coordinates) is now \[m\]: `o + X + R(θ) local`.
pub fn on_body<const D: usize>(sim: &Simulation<D>, body: usize, local: &Vector<D>) -> Vector<D> {
    let b = &sim.bodies.list[body];
    b.reference_point() + rotate(local, b.state.angle)
}

/// Calls `f(j, W(|x − r_j|))` for the particles within `2h` of `x` (current positions).
fn for_each_near<const D: usize, F: FnMut(usize, Real)>(
    sim: &Simulation<D>,
    x: &Vector<D>,
    mut f: F,
) {
    let support = sim.kernel.support();
    let pos = &sim.particles.position;
    sim.neighbors.grid().for_each_candidate(x, |j| {
        let r = (x - pos[j]).norm();
        if r < support {
            f(j, sim.kernel.value(r));
        }
    });
}

fn pressure_at<const D: usize>(sim: &Simulation<D>, x: &Vector<D>) -> Real {
    let p = &sim.particles;
    let (mut num, mut den) = (0.0, 0.0);
    for_each_near(sim, x, |j, w| {
        if p.kind(j) == ParticleKind::Fluid {
            num += p.pressure[j] * w;
            den += w;
        }
    });
    if den > 0.0 {
        num / den
    } else {
        Real::NAN
    }
}

fn wall_pressure_at<const D: usize>(sim: &Simulation<D>, x: &Vector<D>, size: Real) -> Real {
    let p = &sim.particles;
    let dx = sim.params.spacing;
    let mut nearest: Option<(Real, usize)> = None;
    for_each_near(sim, x, |j, _| {
        let d = (x - p.position[j]).norm();
        if p.kind(j) == ParticleKind::Wall && nearest.is_none_or(|(best, _)| d < best) {
            nearest = Some((d, j));
        }
    });
    let Some((_, j0)) = nearest else {
        return Real::NAN;
    };
    let normal = p.normal[j0];
    let axis = (0..D)
        .max_by(|&a, &b| normal[a].abs().total_cmp(&normal[b].abs()))
        .unwrap_or(0);
    let layer = p.position[j0];
    let (rho0, g) = (sim.params.rest_density, sim.params.gravity);
    let (mut num, mut den) = (0.0, 0.0);
    for_each_near(sim, x, |j, _| {
        let r = p.position[j];
        if p.kind(j) != ParticleKind::Wall || (r - layer).dot(&normal).abs() > 0.5 * dx {
            return;
        }
        let w: Real = (0..D)
            .filter(|&k| k != axis)
            .map(|k| hat_mean((r[k] - x[k]) / dx, size / dx))
            .product();
        let carried = if p.free_surface[j] {
            0.0
        } else {
            rho0 * (g - p.acceleration[j]).dot(&normal) * (x - r).dot(&normal)
        };
        num += w * (p.pressure[j] + carried);
        den += w;
    });
    if den > 0.0 {
        num / den
    } else {
        Real::NAN
    }
}

/// Mean of the unit hat `φ(u) = max(0, 1 − |u|)` centred at `c` over `u ∈ [−a/2, a/2]`
/// (its value at 0 when `a = 0`).
fn hat_mean(c: Real, a: Real) -> Real {
    let cumulative = |u: Real| {
        let u = u.clamp(-1.0, 1.0);
        if u <= 0.0 {
            0.5 * (1.0 + u) * (1.0 + u)
        } else {
            1.0 - 0.5 * (1.0 - u) * (1.0 - u)
        }
    };
    if a <= 1e-12 {
        (1.0 - c.abs()).max(0.0)
    } else {
        (cumulative(0.5 * a - c) - cumulative(-0.5 * a - c)) / a
    }
}

/// Fluid concentration of the part of the kernel support not taken by solid (eq. 9.2):
/// `C_F(p) = Σ_F V W / (1 − Σ_{W∪D} V W)`, and 1 where the solid fills more than three quarters
/// of the support (inside a wall or a structure, so that a scan from the bed passes through).
fn concentration<const D: usize>(sim: &Simulation<D>, x: &Vector<D>) -> Real {
    let volume = sim.params.spacing.powi(D as i32);
    let fluid = sim.particles.fluid();
    let (mut c_fluid, mut c_solid) = (0.0, 0.0);
    for_each_near(sim, x, |j, w| {
        if fluid.contains(&j) {
            c_fluid += volume * w;
        } else {
            c_solid += volume * w;
        }
    });
    let open = 1.0 - c_solid;
    if open < 0.25 {
        1.0
    } else {
        (c_fluid / open).min(1.0)
    }
}

fn elevation_at<const D: usize>(sim: &Simulation<D>, station: &Vector<D>, bottom: Real) -> Real {
    let p = &sim.particles;
    let top = p
        .fluid()
        .map(|i| p.position[i][D - 1])
        .fold(bottom, Real::max)
        + sim.kernel.support();
    let step = 0.25 * sim.params.spacing;
    let mut x = *station;
    let mut y = bottom;
    let mut c_prev = 1.0;
    while y < top {
        let y_next = y + step;
        x[D - 1] = y_next;
        let c = concentration(sim, &x);
        if c < 0.5 {
            return y + step * (c_prev - 0.5) / (c_prev - c);
        }
        c_prev = c;
        y = y_next;
    }
    top
}

fn front<const D: usize>(sim: &Simulation<D>, max_height: Real, min_neighbors: usize) -> Real {
    let p = &sim.particles;
    let fluid = p.fluid();
    let mut best = Real::NEG_INFINITY;
    for i in fluid.clone() {
        if p.position[i][D - 1] >= max_height || p.position[i][0] <= best {
            continue;
        }
        let mut n = 0;
        for_each_near(sim, &p.position[i], |j, _| {
            if j != i && fluid.contains(&j) {
                n += 1;
            }
        });
        if n >= min_neighbors {
            best = p.position[i][0];
        }
    }
    if best == Real::NEG_INFINITY {
        Real::NAN
    } else {
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::lattice::build;

    /// A still tank 1 m × 0.6 m with water 0.4 m deep at Δx = 0.1 m (not stepped).
    fn tank() -> Simulation<2> {
        let (geometry, params) = crate::simulation::test_tank(0.1);
        Simulation::new(params, build(&geometry, 1000.0))
    }

    /// A linear pressure, hydrostatic in the vertical (`ρ0 |g|` = 9810 Pa/m) \[Pa\].
    fn linear(x: &Vector<2>) -> Real {
        100.0 + 7.0 * x[0] + 9810.0 * (0.5 - x[1])
    }

    /// The hat interpolant along a wall is exact for a linear field, and the mean over a sensor
    /// of a linear field is its value at the centre. The pressures are carried from the wall
    /// layer (Δx/2 behind the face) to the face by the hydrostatic condition only: on the bed
    /// the sensor reads the field at the face, on a side wall (where `g·n = 0`) the field at the
    /// layer, to round-off, for any sensor size.
    #[test]
    fn wall_sensor_reads_a_linear_field_exactly() {
        let mut sim = tank();
        let p = &mut sim.particles;
        for i in 0..p.len() {
            p.pressure[i] = linear(&p.position[i]);
        }
        for size in [0.0, 0.05, 0.15] {
            let side = Probe::WallPressure {
                position: Vector::<2>::new(1.0, 0.23),
                size,
            };
            let expected = linear(&Vector::<2>::new(1.05, 0.23));
            assert!((side.sample(&sim) - expected).abs() < 1e-9, "size {size}");
            let bed = Probe::WallPressure {
                position: Vector::<2>::new(0.37, 0.0),
                size,
            };
            let expected = linear(&Vector::<2>::new(0.37, 0.0));
            assert!((bed.sample(&sim) - expected).abs() < 1e-9, "size {size}");
        }
    }

    /// A sensor averages: a pressure spike on one wall particle is read at its hat weight, and
    /// a wider sensor dilutes it in proportion to its size.
    #[test]
    fn wall_sensor_averages_over_its_size() {
        let mut sim = tank();
        let p = &mut sim.particles;
        let spike = p
            .walls()
            .find(|&w| (p.position[w] - Vector::<2>::new(1.05, 0.25)).norm() < 1e-9)
            .expect("wall particle at (1.05, 0.25)");
        p.pressure[spike] = 1000.0;
        let read = |size| {
            Probe::WallPressure {
                position: Vector::<2>::new(1.0, 0.25),
                size,
            }
            .sample(&sim)
        };
        assert!((read(0.0) - 1000.0).abs() < 1e-9);
        // Over 0.3 m the hat of area Δx = 0.1 m contributes a third.
        assert!((read(0.3) - 1000.0 / 3.0).abs() < 1e-9);
    }

    /// The fluid probe interpolates the fluid only: walls at a different pressure do not leak in.
    #[test]
    fn fluid_probe_ignores_boundary_particles() {
        let mut sim = tank();
        let p = &mut sim.particles;
        for i in 0..p.len() {
            p.pressure[i] = if p.kind(i) == ParticleKind::Fluid {
                500.0
            } else {
                -1.0e6
            };
        }
        let probe = Probe::Pressure {
            position: Vector::<2>::new(0.02, 0.02),
        };
        assert!((probe.sample(&sim) - 500.0).abs() < 1e-9);
    }
}
