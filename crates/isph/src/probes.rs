//! Probes: pressure at a point, free-surface elevation at a station, surge-front position
//! (docs/theory.md §9). Data only; the CLI writes them to `probes.csv`.

use crate::math::{Real, Vector};
use crate::particles::ParticleKind;
use crate::simulation::Simulation;

/// What a probe measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probe<const D: usize> {
    /// Pressure [Pa] at a point by Shepard-normalised kernel interpolation over the fluid and
    /// wall particles within `2h`: `P(x) = Σ_j P_j V_j W(x − r_j) / Σ_j V_j W(x − r_j)`;
    /// `NaN` when no particle is within reach (a dry point).
    Pressure {
        /// Point [m].
        position: Vector<D>,
    },
    /// Free-surface elevation [m] (the vertical coordinate of the surface) at a horizontal
    /// station: the height where the concentration `C(p) = Σ_j V_j W(p − r_j)` of fluid and
    /// boundary particles first falls below ½ going up from `bottom` (linear interpolation
    /// between samples `Δx/4` apart). Counting the solid particles makes `C ≈ 1` at the bed, so a
    /// dry station reads about `bottom`.
    Elevation {
        /// Horizontal coordinates of the station (the first `D − 1` components; the last is ignored) [m].
        station: Vector<D>,
        /// Height of the bed below the station, where the scan starts [m].
        bottom: Real,
    },
    /// Surge-front position [m]: the largest first coordinate among fluid particles below
    /// `max_height` that have at least `min_neighbors` fluid neighbours within `2h` (isolated
    /// droplets are ignored): "the furthest fluid particle on the bed" of the Martin & Moyce
    /// comparison in the project's validation notes.
    Front {
        /// Only particles with last coordinate below this height count [m].
        max_height: Real,
        /// Minimum number of fluid neighbours of a counted particle.
        min_neighbors: usize,
    },
}

impl<const D: usize> Probe<D> {
    /// Samples the probe on the current state.
    pub fn sample(&self, sim: &Simulation<D>) -> Real {
        match *self {
            Probe::Pressure { position } => pressure_at(sim, &position),
            Probe::Elevation { station, bottom } => elevation_at(sim, &station, bottom),
            Probe::Front {
                max_height,
                min_neighbors,
            } => front(sim, max_height, min_neighbors),
        }
    }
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
        if p.kind(j) != ParticleKind::Dummy {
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

fn concentration<const D: usize>(sim: &Simulation<D>, x: &Vector<D>) -> Real {
    let volume = sim.params.spacing.powi(D as i32);
    let mut c = 0.0;
    for_each_near(sim, x, |_, w| c += volume * w);
    c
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
    best
}
