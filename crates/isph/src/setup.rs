//! Lattice filling: fluid blocks and tank walls with their dummy layers (docs/theory.md §5.1).
//!
//! Every particle sits on one global lattice with spacing `Δx`, aligned with the tank's inner
//! corner: cell centres `x_k = min + (k + ½) Δx`. Fluid fills the cells inside the tank; the wall
//! layer is the first ring of cells outside its inner faces (wall particles `Δx/2` behind the
//! face), and dummy layers follow behind it. Fluid, wall and dummy particles therefore form one
//! uniform lattice (no density excess at the wall), and particle volumes fill the tank exactly
//! up to its faces.

use crate::math::{Real, Vector};
use crate::particles::{NewParticle, ParticleKind, Particles};

/// An axis-aligned box `[min, max]` [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb<const D: usize> {
    /// Lower corner [m].
    pub min: Vector<D>,
    /// Upper corner [m].
    pub max: Vector<D>,
}

impl<const D: usize> Aabb<D> {
    /// Whether `p` lies inside the box (faces included).
    pub fn contains(&self, p: &Vector<D>) -> bool {
        (0..D).all(|c| p[c] >= self.min[c] && p[c] <= self.max[c])
    }
}

/// A block of fluid to fill, with its initial velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidBlock<const D: usize> {
    /// Region filled with fluid particles (cell centres inside it) [m].
    pub region: Aabb<D>,
    /// Initial velocity [m s⁻¹].
    pub velocity: Vector<D>,
}

/// Geometry of a case: particle spacing, an open-topped tank, fluid blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry<const D: usize> {
    /// Particle spacing `Δx` [m].
    pub spacing: Real,
    /// Inner box of the tank [m]; walls on every face except the top (last axis, max side).
    pub tank: Aabb<D>,
    /// Number of dummy layers behind the wall layer (at least `⌈2h/Δx⌉` for full support).
    pub dummy_layers: usize,
    /// Fluid blocks (overlaps are filled once).
    pub fluid: Vec<FluidBlock<D>>,
}

/// Number of lattice cells of `tank` along each axis (rounded to the nearest whole cell).
pub fn cells_per_axis<const D: usize>(tank: &Aabb<D>, spacing: Real) -> [i64; D] {
    std::array::from_fn(|c| ((tank.max[c] - tank.min[c]) / spacing).round() as i64)
}

/// Builds the particle store of a geometry with rest density `rho0` [kg m⁻³]
/// (mass `ρ0 Δx^D` for every particle).
pub fn build<const D: usize>(geometry: &Geometry<D>, rho0: Real) -> Particles<D> {
    let dx = geometry.spacing;
    let n = cells_per_axis(&geometry.tank, dx);
    let layers = 1 + geometry.dummy_layers as i64;
    let centre = |k: &[i64; D]| {
        Vector::<D>::from_fn(|c, _| geometry.tank.min[c] + (k[c] as Real + 0.5) * dx)
    };
    let mut walls = Vec::new();
    let mut dummies = Vec::new();
    let mut wall_index = std::collections::HashMap::new();
    let mut pending_dummies = Vec::new();
    for_each_index::<D>(
        &std::array::from_fn(|_| -layers),
        &std::array::from_fn(|c| if c == D - 1 { n[c] } else { n[c] + layers }),
        |k| {
            let depth = (0..D)
                .map(|c| {
                    if k[c] < 0 {
                        -k[c]
                    } else if k[c] >= n[c] {
                        k[c] - n[c] + 1
                    } else {
                        0
                    }
                })
                .max()
                .unwrap_or(0);
            if depth == 0 {
                return;
            }
            let velocity = Vector::<D>::zeros();
            if depth == 1 {
                let normal = Vector::<D>::from_fn(|c, _| {
                    if k[c] < 0 {
                        1.0
                    } else if k[c] >= n[c] {
                        -1.0
                    } else {
                        0.0
                    }
                })
                .normalize();
                wall_index.insert(*k, walls.len() as u32);
                walls.push(NewParticle {
                    kind: ParticleKind::Wall,
                    position: centre(k),
                    velocity,
                    normal,
                    wall_partner: 0,
                });
            } else {
                let partner: [i64; D] = std::array::from_fn(|c| k[c].clamp(-1, n[c]));
                pending_dummies.push((centre(k), partner));
            }
        },
    );
    for (position, partner) in pending_dummies {
        dummies.push(NewParticle {
            kind: ParticleKind::Dummy,
            position,
            velocity: Vector::<D>::zeros(),
            normal: Vector::<D>::zeros(),
            wall_partner: wall_index[&partner],
        });
    }
    let mut filled = std::collections::HashSet::new();
    let mut fluid = Vec::new();
    for block in &geometry.fluid {
        for_each_index::<D>(&[0; D], &n, |k| {
            let p = centre(k);
            if block.region.contains(&p) && filled.insert(*k) {
                fluid.push(NewParticle {
                    kind: ParticleKind::Fluid,
                    position: p,
                    velocity: block.velocity,
                    normal: Vector::<D>::zeros(),
                    wall_partner: 0,
                });
            }
        });
    }
    Particles::new(rho0 * dx.powi(D as i32), &walls, &dummies, &fluid)
}

/// Calls `f(k)` for every integer index `lo ≤ k < hi` (row-major, last axis slowest).
fn for_each_index<const D: usize>(lo: &[i64; D], hi: &[i64; D], mut f: impl FnMut(&[i64; D])) {
    if (0..D).any(|c| hi[c] <= lo[c]) {
        return;
    }
    let mut k = *lo;
    loop {
        f(&k);
        let mut c = 0;
        loop {
            k[c] += 1;
            if k[c] < hi[c] {
                break;
            }
            k[c] = lo[c];
            c += 1;
            if c == D {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tank() -> Geometry<2> {
        Geometry {
            spacing: 0.1,
            tank: Aabb {
                min: Vector::<2>::new(0.0, 0.0),
                max: Vector::<2>::new(1.0, 0.6),
            },
            dummy_layers: 3,
            fluid: vec![FluidBlock {
                region: Aabb {
                    min: Vector::<2>::new(0.0, 0.0),
                    max: Vector::<2>::new(1.0, 0.4),
                },
                velocity: Vector::<2>::zeros(),
            }],
        }
    }

    #[test]
    fn tank_has_the_expected_particle_counts_and_pairs() {
        let p = build(&tank(), 1000.0);
        assert_eq!(p.fluid().len(), 10 * 4);
        // Wall layer: bottom row of 12 (with both corners) + 2 × 6 side cells.
        assert_eq!(p.walls().len(), 12 + 2 * 6);
        // Dummies: 3 layers; bottom 3 × 18, the wall row's outer ends 2 × 3, sides 2 × 3 × 6.
        assert_eq!(p.dummies().len(), 3 * 18 + 2 * 3 + 2 * 3 * 6);
        for d in p.dummies() {
            let w = p.wall_partner[d] as usize;
            assert_eq!(p.kind(w), ParticleKind::Wall);
            // The partner is the nearest wall particle on the dummy's normal line or corner diagonal.
            let off = p.position[d] - p.position[w];
            assert!(off.norm() <= 3.0 * 0.1 * 2f64.sqrt() + 1e-12);
        }
        let corner = (0..p.walls().len())
            .find(|&w| (p.position[w] - Vector::<2>::new(-0.05, -0.05)).norm() < 1e-12)
            .unwrap();
        assert!((p.normal[corner] - Vector::<2>::new(1.0, 1.0).normalize()).norm() < 1e-12);
        assert!((p.mass - 1000.0 * 0.01).abs() < 1e-12);
    }
}
