//! Packing of the fluid before the first step (docs/theory.md §12.1, eq. 12.1d): the fluid particles are
//! relaxed towards a uniform distribution against the walls they were cut to.

use super::Simulation;
use crate::fluid::shifting::{Diffusion, Shifting, Taylor};
use crate::math::{max_by, Real, Vector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the fluid particles are relaxed before the first step (the `packing` key of
/// `[particles]`; docs/theory.md eq. 12.1d).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Packing {
    /// Number of passes [-].
    pub passes: usize,
    /// `A` of the shift `δr = −A h² ∇C` of each pass [-] (0.1).
    #[serde(default = "default_coefficient")]
    pub coefficient: Real,
}

/// Default `A` of the packing shift [-]: the constant coefficient under which repeated Lind
/// shifting of a perturbed lattice relaxes (at 0.5 it grew to the cap; `fluid::shifting` tests).
pub const DEFAULT_PACKING_COEFFICIENT: Real = 0.1;

/// Width of the band round the wall particles off the lattice in which the packing moves the
/// fluid, in kernel supports `2h` [-]. Farther out the lattice is left as it is: it is a fixed
/// point of the shift, but an unstable one, and 300 passes over the whole tank turned it into a
/// disordered packing whose summation density reads 1 % below ρ0 everywhere, which the first
/// solve's density-invariant source answered with −28 kPa at the bottom of a 0.4 m tank.
pub const BAND: Real = 2.0;

fn default_coefficient() -> Real {
    DEFAULT_PACKING_COEFFICIENT
}

impl Packing {
    /// The shifting of one pass: Lind et al. (2012) with its default weights and cap, the
    /// constant coefficient `A h²`, the velocity carried unchanged, and no particle taken for a
    /// surface one (the packing keeps the surface itself, [`Simulation::pack`]).
    fn shifting(&self) -> Shifting {
        match Shifting::LIND2012_DEFAULT {
            Shifting::Lind2012 {
                r, n, max_shift, ..
            } => Shifting::Lind2012 {
                diffusion: Diffusion::Constant {
                    a: self.coefficient,
                },
                r,
                n,
                div_r_threshold: Real::NEG_INFINITY,
                max_shift,
                taylor: Taylor::Pressure,
            },
            other => other,
        }
    }
}

/// What a packing did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PackReport {
    /// Passes made [-].
    pub passes: usize,
    /// Fluid particles within [`BAND`] kernel supports of a wall particle off the lattice, the
    /// only ones that move [-].
    pub moving: usize,
    /// Of those, the ones within `2h` of air, shifted along the surface only [-].
    pub near_surface: usize,
    /// Largest `|δr|` of the first pass \[m\].
    pub first_shift: Real,
    /// Largest `|δr|` of the last pass \[m\].
    pub last_shift: Real,
    /// Largest `|ρ/ρ0 − 1|` (eq. 3.1) over the fluid particles that were free to move, before
    /// and after, away from the surface [-].
    pub density_error: (Real, Real),
}

impl<const D: usize> Simulation<D> {
    /// Packs the fluid before the first step (docs/theory.md eq. 12.1d), `passes` times: the
    /// shift `δr_i = −A h² ∇C_i` of Lind et al. (2012) (eq. 7.6, capped at 0.2 Δx), then the
    /// kinematic wall condition (eq. 5.4). Walls, dummies and bodies do not move; pressures are
    /// Taylor-corrected (zero at rest), velocities carried unchanged.
    ///
    /// Only the fluid within [`BAND`] kernel supports of a wall particle off the lattice (sites
    /// at `lattice_origin + (k + ½) Δx`: a fitted polygon's, eq. 12.1b) moves; the rest of the
    /// lattice is left as it is.
    ///
    /// Where the water meets air its support is cut and `∇C` points into the air: repeated
    /// shifts there would lift the surface. So a fluid particle within `2h` of a point where
    /// `is_air` holds (a point of the tank that no fluid region and no solid covers: the initial
    /// free surface, sampled every `Δx/2`) moves only along the surface: its shift less the
    /// component towards the nearest air samples. A wall particle counts as dry (it and its
    /// dummies do not occupy, as for eq. 7.6 in a step) when the point `Δx` in front of it is air.
    /// The case's own surface rule (eq. 4.1) cannot tell: the gaps next to a fitted wall lower
    /// the density of the fluid beside it to 0.82 ρ0, as low as the surface's top row reads
    /// (0.785 ρ0 on the lattice).
    ///
    /// Must be called at `t = 0`, before the first step.
    pub fn pack(
        &mut self,
        packing: &Packing,
        is_air: impl Fn(&Vector<D>) -> bool + Sync,
        lattice_origin: Vector<D>,
    ) -> PackReport {
        assert_eq!(self.steps, 0, "packing is for the initial particles");
        let shifting = packing.shifting();
        let (dx, support) = (self.params.spacing, self.kernel.support());
        let reach = (support / (0.5 * dx)).ceil() as i64;
        let offsets: Vec<Vector<D>> = (0..(2 * reach + 1).pow(D as u32))
            .map(|mut code| {
                let mut o = Vector::<D>::zeros();
                for c in 0..D {
                    o[c] = ((code % (2 * reach + 1)) - reach) as Real * 0.5 * dx;
                    code /= 2 * reach + 1;
                }
                o
            })
            .filter(|o| o.norm() <= support)
            .collect();
        let p = &mut self.particles;
        let (walls, fluid) = (p.walls(), p.fluid());
        let f0 = fluid.start;
        // The direction of the nearest air seen from each fluid particle (the mean of the
        // nearest air samples; zero away from the air).
        let towards_air: Vec<Vector<D>> = p.position[fluid.clone()]
            .par_iter()
            .map(|r| {
                let air: Vec<&Vector<D>> = offsets.iter().filter(|o| is_air(&(r + *o))).collect();
                let nearest = air.iter().map(|o| o.norm()).fold(Real::INFINITY, Real::min);
                air.iter()
                    .filter(|o| o.norm() <= nearest + 1e-9 * dx)
                    .fold(Vector::<D>::zeros(), |s, o| s + *o)
                    .try_normalize(0.0)
                    .unwrap_or_else(Vector::<D>::zeros)
            })
            .collect();
        // The wall particles off the fluid's lattice (sites at `origin + (k + ½) Δx`), and the
        // fluid within `BAND` supports of one: the only fluid that moves.
        let off_lattice: Vec<Vector<D>> = p.position[walls.clone()]
            .iter()
            .filter(|r| {
                let s = (*r - lattice_origin) / dx;
                (0..D).any(|c| (s[c] - 0.5 - (s[c] - 0.5).round()).abs() > 1e-6)
            })
            .copied()
            .collect();
        let band = BAND * support;
        let moves: Vec<bool> = p.position[fluid.clone()]
            .par_iter()
            .map(|r| off_lattice.iter().any(|w| (r - w).norm() < band))
            .collect();
        let (position, normal) = (&p.position, &p.normal);
        p.free_surface
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, dry)| {
                *dry = walls.contains(&i) && is_air(&(position[i] + normal[i] * dx))
            });
        // The fluid the density error is reported for: moving, away from the air.
        let reported: Vec<bool> = (0..p.len())
            .map(|i| {
                fluid.contains(&i) && moves[i - f0] && towards_air[i - f0] == Vector::<D>::zeros()
            })
            .collect();
        let mut report = PackReport {
            moving: moves.iter().filter(|&&m| m).count(),
            near_surface: (0..fluid.len())
                .filter(|&k| moves[k] && towards_air[k] != Vector::<D>::zeros())
                .count(),
            density_error: (self.free_density_error(&reported), 0.0),
            ..PackReport::default()
        };
        let mut before = Vec::with_capacity(fluid.len());
        for pass in 0..packing.passes {
            before.clear();
            before.extend_from_slice(&self.particles.position[fluid.clone()]);
            self.shift_with(&shifting, 0.0);
            let shift = self.particles.position[fluid.clone()]
                .par_iter_mut()
                .zip(before.par_iter())
                .zip(towards_air.par_iter())
                .zip(moves.par_iter())
                .map(|(((r, r0), n), &moves)| {
                    let delta = if moves { *r - r0 } else { Vector::<D>::zeros() };
                    let along = delta - n * n.dot(&delta);
                    *r = r0 + along;
                    along.norm()
                })
                .reduce(|| 0.0, Real::max);
            self.enforce_non_penetration();
            if pass == 0 {
                report.first_shift = shift;
            }
            report.last_shift = shift;
            report.passes = pass + 1;
        }
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position);
        report.density_error.1 = self.free_density_error(&reported);
        self.refresh_neighbors();
        report
    }

    /// Largest `|ρ/ρ0 − 1|` (eq. 3.1, at the positions of the last neighbour evaluation) over
    /// the fluid particles that are `reported` [-].
    fn free_density_error(&mut self, reported: &[bool]) -> Real {
        self.neighbors
            .evaluate(&self.kernel, &self.particles.position);
        self.sum_density();
        let p = &self.particles;
        let (f0, rho0) = (p.fluid().start, self.params.rest_density);
        max_by(p.fluid().len(), |k| {
            if reported[f0 + k] {
                (p.density[f0 + k] / rho0 - 1.0).abs()
            } else {
                0.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::lattice::{Aabb, FluidBlock};
    use crate::scene::Scene;

    /// Still water 0.4 m deep in a 1.2 m tank at Δx = 0.02 m, packed 50 passes.
    fn packed_tank() -> Simulation<2> {
        let tank = Aabb {
            min: Vector::<2>::new(0.0, 0.0),
            max: Vector::<2>::new(1.2, 0.8),
        };
        let block = FluidBlock {
            region: Aabb {
                min: Vector::<2>::new(0.0, 0.0),
                max: Vector::<2>::new(1.2, 0.4),
            },
            velocity: Vector::<2>::zeros(),
        };
        let mut scene = Scene::new(0.02, tank, vec![block]);
        scene.packing = Some(Packing {
            passes: 50,
            coefficient: DEFAULT_PACKING_COEFFICIENT,
        });
        scene.build()
    }

    /// The lattice between lattice walls under a level surface is a fixed point of the packing:
    /// nothing moves beyond round-off, and the rows within `2h` = 2.4 Δx of the surface (the top
    /// two, 0.5 Δx and 1.5 Δx below it) are held.
    #[test]
    fn a_lattice_tank_is_left_as_it_is() {
        let sim = packed_tank();
        let report = sim.packed.expect("packed");
        assert_eq!(report.passes, 50);
        assert!(report.first_shift < 1e-12, "{report:?}");
        assert!(report.density_error.1 < 1e-3, "{report:?}");
        assert_eq!((report.moving, report.near_surface), (0, 0), "{report:?}");
        let p = &sim.particles;
        for i in p.fluid() {
            let r = p.position[i] / 0.02 - Vector::<2>::new(0.5, 0.5);
            assert!(
                (r - r.map(Real::round)).norm() < 1e-9,
                "particle {i} off its lattice site: {:?}",
                p.position[i]
            );
        }
    }
}
