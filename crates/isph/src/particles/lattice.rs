//! Lattice filling: fluid blocks and tank walls with their dummy layers (docs/theory.md §5.1).
//!
//! Every particle sits on one global lattice with spacing `Δx`, aligned with the tank's inner
//! corner: cell centres `x_k = min + (k + ½) Δx`. Fluid fills the cells inside the tank; the wall
//! layer is the first ring of cells outside its inner faces (wall particles `Δx/2` behind the
//! face), and dummy layers follow behind it. Fluid, wall and dummy particles therefore form one
//! uniform lattice (no density excess at the wall), and particle volumes fill the tank exactly
//! up to its faces.

use crate::math::{Real, Vector};
use crate::particles::fitted::{fitted_particles, Layout};
use crate::particles::solids::{distance_to_boundary, solid_particles, Lattice, Shape};
use crate::particles::surface::SurfaceMoments;
use crate::particles::{NewParticle, ParticleKind, Particles};

/// An axis-aligned box `[min, max]` \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb<const D: usize> {
    /// Lower corner \[m\].
    pub min: Vector<D>,
    /// Upper corner \[m\].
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
    /// Region filled with fluid particles (cell centres inside it) \[m\].
    pub region: Aabb<D>,
    /// Initial velocity [m s⁻¹].
    pub velocity: Vector<D>,
}

/// A solid structure inside the tank: its shape (2D) and the rigid body it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct SolidSpec {
    /// Shape in the x–z plane \[m\].
    pub shape: Shape,
    /// Rigid body index (1, 2, …; 0 is the tank).
    pub body: u16,
    /// How its boundary particles are laid out.
    pub layout: Layout,
}

/// Geometry of a case: particle spacing, an open-topped tank, fluid blocks, structures.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry<const D: usize> {
    /// Particle spacing `Δx` \[m\].
    pub spacing: Real,
    /// Inner box of the tank \[m\]; walls on every face except the top (last axis, max side).
    pub tank: Aabb<D>,
    /// Number of dummy layers behind the wall layer (at least `⌈2h/Δx⌉` for full support).
    pub dummy_layers: usize,
    /// Fluid blocks (overlaps are filled once; cells inside a solid are left empty).
    pub fluid: Vec<FluidBlock<D>>,
    /// The tank's first-axis min wall as a separate body (a piston or flap wavemaker), with
    /// the floor extended behind it.
    pub paddle: Option<PaddleSpec>,
    /// Solid structures inside the tank (2D only).
    pub solids: Vec<SolidSpec>,
    /// Band outside a fitted solid's edges where no fluid cell is filled, in units of Δx [-]:
    /// [`FITTED_FLUID_CLEARANCE`], or 0 for fluid that is packed before the first step (the
    /// cells up to the edge: the right volume of water; the packing puts back what is too close,
    /// docs/theory.md eq. 12.1d).
    pub fitted_clearance: Real,
}

/// The wavemaker paddle made of the tank's min-x wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaddleSpec {
    /// Rigid body index of the paddle.
    pub body: u16,
    /// How far the paddle face travels behind its rest position (x < tank.min) \[m\]: the floor
    /// is extended by this plus its own dummy depth, so fluid that follows the paddle back
    /// always has a floor under it.
    pub back_travel: Real,
}

/// Number of lattice cells of `tank` along each axis (rounded to the nearest whole cell).
pub fn cells_per_axis<const D: usize>(tank: &Aabb<D>, spacing: Real) -> [i64; D] {
    std::array::from_fn(|c| ((tank.max[c] - tank.min[c]) / spacing).round() as i64)
}

/// One boundary lattice cell of the tank: depth (1 = wall layer), normal, dummy partner cell,
/// body.
struct TankCell<const D: usize> {
    depth: i64,
    normal: Vector<D>,
    partner: [i64; D],
    body: u16,
}

/// Classifies lattice cell `k` of a tank with `n` interior cells per axis: `None` inside.
///
/// Depth is the number of rings outside the interior (the largest per-axis overshoot); the
/// normal sums the inward unit normals of the faces the cell is outside of; a dummy's partner is
/// the wall cell reached by clamping it onto the wall ring. With a paddle, the min-x wall above
/// the floor belongs to the paddle body, and the floor cells behind it (x < tank.min) are floor:
/// their depth, normal and partner ignore the first axis.
fn classify<const D: usize>(
    k: &[i64; D],
    n: &[i64; D],
    paddle: Option<&PaddleSpec>,
) -> Option<TankCell<D>> {
    let v = D - 1;
    let under_paddle = paddle.is_some() && k[0] < 0 && k[v] < 0;
    let counts = |c: usize| !(under_paddle && c == 0);
    let over = |c: usize| {
        if !counts(c) {
            0
        } else if k[c] < 0 {
            -k[c]
        } else if k[c] >= n[c] {
            k[c] - n[c] + 1
        } else {
            0
        }
    };
    let depth = (0..D).map(over).max().unwrap_or(0);
    if depth == 0 {
        return None;
    }
    let normal = Vector::<D>::from_fn(|c, _| {
        if !counts(c) {
            0.0
        } else if k[c] < 0 {
            1.0
        } else if k[c] >= n[c] {
            -1.0
        } else {
            0.0
        }
    });
    let partner = std::array::from_fn(|c| {
        if counts(c) {
            k[c].clamp(-1, n[c])
        } else {
            k[c]
        }
    });
    let body = match paddle {
        Some(p) if k[0] < 0 && k[v] >= 0 => p.body,
        _ => 0,
    };
    Some(TankCell {
        depth,
        normal,
        partner,
        body,
    })
}

/// Builds the particle store of a geometry with rest density `rho0` [kg m⁻³]
/// (mass `ρ0 Δx^D` for every particle).
///
/// # Panics
/// If the geometry has solids and `D ≠ 2` (structures are 2D shapes), or a solid with the
/// fitted layout is not convex or thinner than one spacing ([`fitted_particles`]).
pub fn build<const D: usize>(geometry: &Geometry<D>, rho0: Real) -> Particles<D> {
    assert!(
        D == 2 || geometry.solids.is_empty(),
        "solid structures are 2D shapes"
    );
    let dx = geometry.spacing;
    let face_area = dx.powi(D as i32 - 1);
    let n = cells_per_axis(&geometry.tank, dx);
    let layers = 1 + geometry.dummy_layers as i64;
    let extension = geometry
        .paddle
        .map_or(0, |p| (p.back_travel / dx).ceil() as i64 + layers);
    let centre = |k: &[i64; D]| {
        Vector::<D>::from_fn(|c, _| geometry.tank.min[c] + (k[c] as Real + 0.5) * dx)
    };
    let mut walls = Vec::new();
    let mut dummies = Vec::new();
    let mut wall_index = std::collections::HashMap::new();
    let mut pending_dummies = Vec::new();
    let lo: [i64; D] = std::array::from_fn(|c| if c == 0 { -layers - extension } else { -layers });
    let hi: [i64; D] = std::array::from_fn(|c| if c == D - 1 { n[c] } else { n[c] + layers });
    for_each_index::<D>(&lo, &hi, |k| {
        let Some(cell) = classify(k, &n, geometry.paddle.as_ref()) else {
            return;
        };
        if cell.depth > layers {
            return;
        }
        if cell.depth == 1 {
            wall_index.insert(*k, walls.len() as u32);
            // One piece per face the cell borders (the components of its summed face normal),
            // each centred on its face.
            let mut surface = SurfaceMoments::<D>::default();
            for c in 0..D {
                if cell.normal[c] != 0.0 {
                    let n = Vector::<D>::from_fn(|i, _| if i == c { cell.normal[c] } else { 0.0 });
                    surface.add(face_area, &n, &(n * (0.5 * dx)));
                }
            }
            walls.push(NewParticle {
                kind: ParticleKind::Wall,
                position: centre(k),
                velocity: Vector::<D>::zeros(),
                normal: cell.normal.normalize(),
                wall_partner: 0,
                area: face_area * cell.normal.norm(),
                surface,
                body: cell.body,
            });
        } else {
            pending_dummies.push((centre(k), cell.partner, cell.body));
        }
    });
    for (position, partner, body) in pending_dummies {
        dummies.push(NewParticle {
            kind: ParticleKind::Dummy,
            position,
            velocity: Vector::<D>::zeros(),
            normal: Vector::<D>::zeros(),
            wall_partner: wall_index[&partner],
            area: 0.0,
            surface: SurfaceMoments::default(),
            body,
        });
    }
    let lattice = Lattice {
        origin: Vector::<2>::new(geometry.tank.min[0], geometry.tank.min[D - 1]),
        spacing: dx,
        lo: [0, 0],
        hi: [n[0], n[D - 1]],
    };
    let plane = |p: &Vector<D>| Vector::<2>::new(p[0], p[D - 1]);
    let (tmin, tmax) = (plane(&geometry.tank.min), plane(&geometry.tank.max));
    let on_tank_face = |a: &Vector<2>, b: &Vector<2>| {
        let tol = 1e-9 * (1.0 + tmax.abs().max());
        (0..2).any(|c| {
            [tmin[c], tmax[c]]
                .iter()
                .any(|f| (a[c] - f).abs() <= tol && (b[c] - f).abs() <= tol)
        })
    };
    let tank_walls = walls.len();
    for solid in &geometry.solids {
        let sp = match solid.layout {
            Layout::Lattice => {
                solid_particles(&solid.shape, &lattice, geometry.dummy_layers, |a, b| {
                    !on_tank_face(a, b)
                })
            }
            Layout::Fitted => fitted_particles(&solid.shape, &lattice, geometry.dummy_layers)
                .unwrap_or_else(|e| panic!("structure of body {}: {e}", solid.body)),
        };
        let base = walls.len() as u32;
        let lift = |p: &Vector<2>| {
            let mut q = Vector::<D>::zeros();
            q[0] = p[0];
            q[D - 1] = p[1];
            q
        };
        for w in &sp.walls {
            walls.push(NewParticle {
                kind: ParticleKind::Wall,
                position: lift(&w.position),
                velocity: Vector::<D>::zeros(),
                normal: lift(&w.normal),
                wall_partner: 0,
                area: w.area,
                surface: w.surface.lift(),
                body: solid.body,
            });
        }
        for d in &sp.dummies {
            dummies.push(NewParticle {
                kind: ParticleKind::Dummy,
                position: lift(&d.position),
                velocity: Vector::<D>::zeros(),
                normal: Vector::<D>::zeros(),
                wall_partner: base + d.partner as u32,
                area: 0.0,
                surface: SurfaceMoments::default(),
                body: solid.body,
            });
        }
    }
    let clearance = geometry.fitted_clearance * dx;
    let in_solid = |p: &Vector<D>| {
        geometry.solids.iter().any(|s| {
            let q = plane(p);
            s.shape.contains(&q)
                || (s.layout == Layout::Fitted && distance_to_boundary(&s.shape, &q) < clearance)
        })
    };
    bury_covered_walls(&mut walls, &mut dummies, tank_walls, dx, &in_solid);
    let mut filled = std::collections::HashSet::new();
    let mut fluid = Vec::new();
    for block in &geometry.fluid {
        for_each_index::<D>(&[0; D], &n, |k| {
            let p = centre(k);
            if block.region.contains(&p) && !in_solid(&p) && filled.insert(*k) {
                fluid.push(NewParticle {
                    kind: ParticleKind::Fluid,
                    position: p,
                    velocity: block.velocity,
                    normal: Vector::<D>::zeros(),
                    wall_partner: 0,
                    area: 0.0,
                    surface: SurfaceMoments::default(),
                    body: 0,
                });
            }
        });
    }
    Particles::new(rho0 * dx.powi(D as i32), &walls, &dummies, &fluid)
}

/// Turns the tank wall particles covered by a solid (the floor under a structure standing on
/// it) into dummies: their fluid side is solid, so as wall rows they would impose a Neumann
/// condition with a normal pointing into the structure. A tank wall particle `w` (index below
/// `n_tank_walls`) is covered when the point one spacing along its normal, `r_w + Δx n_w`, is
/// inside a solid. Each covered particle, and each dummy whose partner was covered, takes the
/// nearest remaining wall particle as its partner (the dummy pressure condition, eq. 6.5b, holds
/// for any partner). Rare and set-up only, so a plain search.
fn bury_covered_walls<const D: usize>(
    walls: &mut Vec<NewParticle<D>>,
    dummies: &mut Vec<NewParticle<D>>,
    n_tank_walls: usize,
    spacing: Real,
    in_solid: &dyn Fn(&Vector<D>) -> bool,
) -> usize {
    let covered: Vec<bool> = walls
        .iter()
        .enumerate()
        .map(|(i, w)| i < n_tank_walls && in_solid(&(w.position + w.normal * spacing)))
        .collect();
    if !covered.iter().any(|&c| c) {
        return 0;
    }
    let mut new_index = vec![u32::MAX; walls.len()];
    let mut kept = Vec::with_capacity(walls.len());
    let mut buried = Vec::new();
    for (i, w) in walls.iter().enumerate() {
        if covered[i] {
            buried.push(*w);
        } else {
            new_index[i] = kept.len() as u32;
            kept.push(*w);
        }
    }
    let nearest = |p: &Vector<D>| {
        kept.iter()
            .enumerate()
            .map(|(k, w)| ((w.position - p).norm_squared(), k))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(0, |(_, k)| k as u32)
    };
    for d in dummies.iter_mut() {
        let old = d.wall_partner as usize;
        d.wall_partner = if covered[old] {
            nearest(&d.position)
        } else {
            new_index[old]
        };
    }
    let n = buried.len();
    dummies.extend(buried.into_iter().map(|w| NewParticle {
        kind: ParticleKind::Dummy,
        normal: Vector::<D>::zeros(),
        area: 0.0,
        surface: SurfaceMoments::default(),
        wall_partner: nearest(&w.position),
        ..w
    }));
    *walls = kept;
    n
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
            paddle: None,
            solids: Vec::new(),
            fitted_clearance: crate::particles::fitted::FITTED_FLUID_CLEARANCE,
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

    #[test]
    fn floor_under_a_structure_becomes_dummies_and_the_paddle_splits_the_wall() {
        let mut g = tank();
        g.solids.push(SolidSpec {
            shape: Shape::Rectangle {
                min: Vector::<2>::new(0.4, 0.0),
                max: Vector::<2>::new(0.7, 0.3),
            },
            body: 2,
            layout: Default::default(),
        });
        g.paddle = Some(PaddleSpec {
            body: 1,
            back_travel: 0.15,
        });
        let p = build(&g, 1000.0);
        // No wall particle faces into a solid: one spacing along its normal is fluid side.
        for w in p.walls() {
            let ahead = p.position[w] + p.normal[w] * 0.1;
            let covered = ahead[0] > 0.4 && ahead[0] < 0.7 && ahead[1] > 0.0 && ahead[1] < 0.3;
            assert!(
                !covered,
                "wall particle at {:?} faces the structure",
                p.position[w]
            );
        }
        // The three floor cells under the block (x = 0.45, 0.55, 0.65) are dummies now, with a
        // wall partner.
        let under = p
            .dummies()
            .filter(|&d| p.position[d][1] < 0.0 && p.position[d][1] > -0.1)
            .filter(|&d| p.position[d][0] > 0.4 && p.position[d][0] < 0.7)
            .count();
        assert_eq!(under, 3);
        for d in p.dummies() {
            assert_eq!(p.kind(p.wall_partner[d] as usize), ParticleKind::Wall);
        }
        // Paddle: the min-x wall above the floor is body 1, with normal +x; the floor reaches
        // back 0.15 m plus four layers behind x = 0.
        let paddle: Vec<usize> = p.walls().filter(|&w| p.body[w] == 1).collect();
        assert_eq!(paddle.len(), 6);
        assert!(paddle
            .iter()
            .all(|&w| (p.normal[w] - Vector::<2>::new(1.0, 0.0)).norm() < 1e-12));
        let back = p.walls().map(|w| p.position[w][0]).fold(0.0, Real::min);
        assert!(back < -0.15 - 0.3, "floor reaches back to {back} m");
        // Floor walls under the paddle point up, the corner included.
        assert!(p
            .walls()
            .filter(|&w| p.position[w][1] < 0.0 && p.position[w][0] < 0.0)
            .all(|w| (p.normal[w] - Vector::<2>::new(0.0, 1.0)).norm() < 1e-12));
    }
}
