//! Assembly of the PPE by particle kind (docs/theory.md §6.2–6.4).
//!
//! One unknown per particle (fluid, wall and dummy). Rows, in positive-diagonal form:
//!
//! | row | equation |
//! |---|---|
//! | interior fluid | `Σ_j a_ij (P_i − P_j) = −b_i` (Shao–Lo Laplacian, eq. 3.4) |
//! | free-surface fluid, dry wall | `P_i = 0` |
//! | free-surface fluid, `SurfacePressure::AtSurface` | `P_i + d_i·M_i⁻¹ Σ_j B_ij (P_j − P_i) = 0` (eqs. 6.3b–c) |
//! | wet wall, `NeumannGradient` | `−n·M⁻¹ Σ_{j∈F∪W_wet} B_wj (P_j − P_w) = −ρ0 (n·g − n·U̇)` |
//! | wet wall, `LaplacianRow` | as an interior fluid row, with its own source `b_w` |
//! | dummy | `P_d − P_w(d) = ρ0 (g − U̇)·(r_d − r_w(d))` |
//!
//! A wall row whose corrected gradient is near-singular, or whose Neumann diagonal is weak, falls
//! back to the hydrostatic extrapolation from its fluid neighbours,
//! `Σ_f W_wf (P_w − P_f) = ρ0 Σ_f W_wf (g − U̇)·(r_w − r_f)`. Keeping the dummy pressures as
//! explicit two-entry rows is equivalent to substituting them (docs/theory.md §6.2) and lets the
//! solve fill them (stage S7). Every row is finally divided by its diagonal: this is the Jacobi
//! (diagonal) preconditioner applied once, and it puts residuals of all row kinds on one scale.

use super::csr::Csr;
use crate::boundary::wall_rows::{self, WallRow};
use crate::boundary::{Extrapolation, WallCondition};
use crate::fluid::free_surface::{first_moment, surface_offset, SurfaceDirection, SurfacePressure};
use crate::math::{accumulate, par_rows_mut, Real, Vector};
use crate::neighbors::{NeighborList, PairGeometry};
use crate::particles::{ParticleKind, Particles};
use crate::sph::kernel::Kernel;
use crate::sph::operators::{
    laplacian_coefficient, ma_weight, moment_inverse, scalar_gradient, Correction, DensityField,
};
use rayon::prelude::*;

/// What a PPE row imposes (decided once per step, read by both assembly passes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RowKind {
    /// `P_i = 0`: free-surface fluid particle or wall particle without fluid neighbours.
    #[default]
    Dirichlet,
    /// Laplacian row (interior fluid, or wall with [`WallCondition::LaplacianRow`]).
    Laplacian,
    /// Neumann wall row through the corrected gradient.
    Neumann,
    /// Hydrostatic extrapolation from fluid neighbours (fallback of a Neumann wall row).
    Extrapolation,
    /// Dummy row tied to its wall partner.
    Dummy,
    /// `P = 0` carried from the surface to the particle by the corrected gradient (eq. 6.3b).
    Surface,
    /// Divergence row of the exact projection (eq. 6.7): an interior fluid particle, or a wall
    /// particle with its dummies. Only [`Assembly::assemble_exact`] writes it.
    Divergence,
}

/// Inputs of the assembly that are not particle fields.
#[derive(Clone, Copy, Debug)]
pub struct AssemblyParams<const D: usize> {
    /// Rest density `ρ0` [kg m⁻³].
    pub rest_density: Real,
    /// Gravity `g` [m s⁻²].
    pub gravity: Vector<D>,
    /// Wall-row formulation.
    pub wall: WallCondition,
    /// Form of the extrapolation rows.
    pub extrapolation: Extrapolation,
    /// Corrected-gradient settings (guard `ε_M`, regularisation `η²`).
    pub correction: Correction,
    /// Where the free-surface particles put `P = 0`.
    pub surface: SurfacePressure,
    /// Particle spacing `Δx` \[m\] (the surface offset of eq. 6.3b is given in spacings).
    pub spacing: Real,
}

/// Reusable assembly buffers.
#[derive(Clone, Debug, Default)]
pub struct Assembly {
    /// What each row imposes.
    pub kinds: Vec<RowKind>,
    /// Whether each particle carries a pressure a Neumann wall row may use: fluid, and wall
    /// particles with a fluid neighbour on their fluid side.
    pub wet: Vec<bool>,
    /// The assembled (row-scaled) matrix.
    pub matrix: Csr,
    /// The right-hand side (row-scaled) \[Pa\].
    pub rhs: Vec<Real>,
    /// Offsets of each wall particle's dummies in `dummy_list` (exact projection).
    pub dummy_start: Vec<usize>,
    /// Dummy indices grouped by wall partner (exact projection).
    pub dummy_list: Vec<u32>,
    /// The pressures at the start of the step, `P^n` \[Pa\] ([`Assembly::keep_last_pressure`]):
    /// eq. 6.3c takes the surface rows' direction from them, so that the re-assemblies of the
    /// body coupling (§12.4) keep the rows of the step's first assembly. Empty, or of another
    /// length than the particles, it is not used (the first moment's direction stays).
    pub last_pressure: Vec<Real>,
}

impl Assembly {
    /// Keeps the step's starting pressures `P^n` for the surface rows where the surface
    /// condition takes its direction from them (eq. 6.3c), and nothing otherwise; called once a
    /// step, before its first assembly.
    pub fn keep_last_pressure(&mut self, surface: SurfacePressure, pressure: &[Real]) {
        self.last_pressure.clear();
        if let SurfacePressure::AtSurface {
            direction: SurfaceDirection::PressureGradient,
            ..
        } = surface
        {
            self.last_pressure.extend_from_slice(pressure);
        }
    }

    /// Assembles the PPE at the predicted configuration cached in `list`, with source `b`
    /// [s⁻²] for the Laplacian rows and operator density `density`.
    pub fn assemble<const D: usize>(
        &mut self,
        params: &AssemblyParams<D>,
        kernel: &Kernel<D>,
        list: &NeighborList<D>,
        particles: &Particles<D>,
        density: DensityField<'_>,
        b: &[Real],
    ) {
        let n = particles.len();
        let side = wall_rows::SIDE_TOLERANCE * kernel.smoothing_length();
        self.wet.resize(n, false);
        self.wet.par_iter_mut().enumerate().for_each(|(i, wet)| {
            *wet = match particles.kind(i) {
                ParticleKind::Fluid => true,
                ParticleKind::Dummy => false,
                ParticleKind::Wall => wall_rows::has_fluid_neighbour(list, particles, i, side),
            };
        });
        let wet = &self.wet;
        let last = (self.last_pressure.len() == n).then_some(&self.last_pressure[..]);
        self.kinds.resize(n, RowKind::Dirichlet);
        self.kinds.par_iter_mut().enumerate().for_each(|(i, kind)| {
            *kind = row_kind(params, kernel, list, particles, last, wet, side, i);
        });
        // Row lengths into `row_ptr[1..]`, then summed in place into the offsets.
        let row_ptr = &mut self.matrix.row_ptr;
        row_ptr.clear();
        row_ptr.resize(n + 1, 0);
        let kinds = &self.kinds;
        row_ptr[1..]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, len)| {
                *len = match kinds[i] {
                    RowKind::Dirichlet => 1,
                    RowKind::Dummy => 2,
                    kind => {
                        let row = list.row(i);
                        let kept = row
                            .iter()
                            .filter(|&(j, g)| stores(kind, particles, wet, side, i, j, &g));
                        1 + kept.count()
                    }
                };
            });
        accumulate(row_ptr);
        let nnz = *self.matrix.row_ptr.last().unwrap_or(&0);
        self.matrix.col.resize(nnz, 0);
        self.matrix.val.resize(nnz, 0.0);
        self.rhs.resize(n, 0.0);
        let eta2 = (0.1 * kernel.smoothing_length()).powi(2);
        let mass = particles.mass;
        let rho0 = params.rest_density;
        let g = params.gravity;
        let Csr { row_ptr, col, val } = &mut self.matrix;
        par_rows_mut(row_ptr, col, val, &mut self.rhs, &|i, cols, vals, rhs| {
            let row = list.row(i);
            // The solid's acceleration on boundary rows; fluid rows have none.
            let a_dyn = particles.acceleration.get(i).map_or(g, |a| g - a);
            cols[0] = i as u32;
            match kinds[i] {
                RowKind::Dirichlet => {
                    fixed_row(cols, vals, None);
                    *rhs = 0.0;
                    return;
                }
                RowKind::Dummy => {
                    let w = particles.wall_partner[i];
                    fixed_row(cols, vals, Some(w));
                    *rhs = rho0
                        * a_dyn.dot(
                            &(particles.position_star[i] - particles.position_star[w as usize]),
                        );
                    return;
                }
                RowKind::Laplacian => {
                    let mut diag = 0.0;
                    let kept = row.iter().filter(|&(j, g)| {
                        stores(RowKind::Laplacian, particles, wet, side, i, j, &g)
                    });
                    for (k, (j, g)) in kept.enumerate() {
                        let a = laplacian_coefficient(&g, mass, density.at(i), density.at(j), eta2);
                        cols[k + 1] = j as u32;
                        vals[k + 1] = -a;
                        diag += a;
                    }
                    vals[0] = diag;
                    *rhs = -b[i];
                }
                RowKind::Neumann => {
                    let w = wall(particles, wet, side, i);
                    *rhs =
                        wall_rows::neumann_row(row, w, params.correction, rho0, a_dyn, cols, vals);
                }
                RowKind::Extrapolation if params.extrapolation == Extrapolation::Normal => {
                    let w = wall(particles, wet, side, i);
                    *rhs =
                        wall_rows::normal_extrapolation_row(row, w, eta2, rho0, a_dyn, cols, vals);
                }
                RowKind::Surface => {
                    let row = SurfaceRow::new(params, kernel, list, last, i)
                        .expect("row_kind checked the surface row");
                    let kept = list.row(i).iter().filter(|(_, g)| stores_surface(g));
                    let mut diag = 1.0;
                    for (k, (j, g)) in kept.enumerate() {
                        let c = row.coefficient(&g, params.correction.eta2);
                        cols[k + 1] = j as u32;
                        vals[k + 1] = c;
                        diag -= c;
                    }
                    vals[0] = diag;
                    *rhs = 0.0;
                }
                RowKind::Divergence => {
                    unreachable!("row_kind never yields an exact-projection row")
                }
                RowKind::Extrapolation => {
                    let w = wall(particles, wet, side, i);
                    *rhs =
                        wall_rows::hydrostatic_extrapolation_row(row, w, rho0, a_dyn, cols, vals);
                }
            }
            let scale = 1.0 / vals[0];
            vals.iter_mut().for_each(|v| *v *= scale);
            *rhs *= scale;
        });
    }
}

/// Writes the entries of a row that fixes a pressure: `P_i` alone (Dirichlet), or
/// `P_i − P_w` with the partner `w` (a dummy). The caller sets the right-hand side.
pub(super) fn fixed_row(cols: &mut [u32], vals: &mut [Real], partner: Option<u32>) {
    vals[0] = 1.0;
    if let Some(w) = partner {
        cols[1] = w;
        vals[1] = -1.0;
    }
}

/// Whether neighbour `j` of row `i`, of kind `kind`, has a coefficient in the matrix: inside the
/// kernel support (the search skin, `2h ≤ r < 2h + skin`, has `W = ∇W = 0`), and for wall rows
/// one of the particles the row uses. The matrix stores only these, so skin pairs and left-out
/// neighbours cost neither memory nor traffic in the solve (about a third of the pairs at a skin
/// of `h/2`).
fn stores<const D: usize>(
    kind: RowKind,
    particles: &Particles<D>,
    wet: &[bool],
    side: Real,
    i: usize,
    j: usize,
    g: &PairGeometry<D>,
) -> bool {
    match kind {
        RowKind::Laplacian => g.f() != 0.0,
        RowKind::Surface => stores_surface(g),
        RowKind::Neumann => wall(particles, wet, side, i).stores_neumann(j, g),
        RowKind::Extrapolation => wall(particles, wet, side, i).stores_extrapolation(j, g),
        RowKind::Dirichlet | RowKind::Dummy | RowKind::Divergence => false,
    }
}

/// The offset `d_i` of eq. 6.3c: its length from the first moment (`geometric`, eq. 6.3b), its
/// direction down the last step's pressure gradient `last`, which is normal to a
/// surface on which `P = 0` and, unlike the first moment, is not tilted by the wall particles
/// beside a surface particle at a wall. The geometric direction stays where there is no last
/// gradient (the first step, a guard failure), where it is at most `floor` \[Pa/m\] (it has no
/// direction: a splash particle in free fall had 10⁻¹⁶⁴ Pa/m, whose norm underflows to 0), or
/// where the two point into different half-spaces (suction under the surface).
fn surface_direction<const D: usize>(
    geometric: Vector<D>,
    last: Option<Vector<D>>,
    floor: Real,
) -> Vector<D> {
    match last {
        Some(g) if g.norm() > floor && g.norm().is_finite() && g.dot(&geometric) < 0.0 => {
            g * (-geometric.norm() / g.norm())
        }
        _ => geometric,
    }
}

/// Whether neighbour `g` has a weight `B_ij` in the corrected gradient of a surface row.
fn stores_surface<const D: usize>(g: &PairGeometry<D>) -> bool {
    g.w() > 0.0 && g.r2() > 0.0
}

/// The surface row of eq. 6.3b at fluid particle `i`: `P_i + Σ_j c_ij (P_j − P_i) = 0` with
/// `c_ij = d_i·M_i⁻¹ B_ij`, over every neighbour (fluid, wall, dummy), as the corrector's
/// gradient (eq. 3.5) is.
struct SurfaceRow<const D: usize> {
    /// `M_i⁻ᵀ d_i` \[m\]: `c_ij` is its dot product with `B_ij`.
    weight: Vector<D>,
}

impl<const D: usize> SurfaceRow<D> {
    /// The row of particle `i`, or `None` where it would not be diagonally dominant: the moment
    /// matrix fails the guard `ε_M`, or the positive `c_ij` (neighbours that the offset points
    /// towards) sum to more than ½, so that `1 − Σ c_ij < Σ |c_ij|`. Such a particle keeps
    /// `P_i = 0`. `last` holds the step's starting pressures `P^n` (eq. 6.3c).
    fn new(
        params: &AssemblyParams<D>,
        kernel: &Kernel<D>,
        list: &NeighborList<D>,
        last: Option<&[Real]>,
        i: usize,
    ) -> Option<Self> {
        let SurfacePressure::AtSurface { offset, direction } = params.surface else {
            return None;
        };
        let row = list.row(i);
        let minv = moment_inverse(row, |_| true, params.correction)?;
        let geometric = surface_offset(&first_moment(list, kernel, i), offset, params.spacing);
        let gradient = last
            .filter(|_| direction == SurfaceDirection::PressureGradient)
            .and_then(|p| scalar_gradient(row, p, i, |_| true, params.correction));
        // 10⁻⁶ of the hydrostatic gradient ρ0 |g|.
        let floor = 1e-6 * params.rest_density * params.gravity.norm();
        let d = surface_direction(geometric, gradient, floor);
        let surface = Self {
            weight: minv.transpose() * d,
        };
        let pulling: Real = row
            .iter()
            .filter(|(_, g)| stores_surface(g))
            .map(|(_, g)| surface.coefficient(&g, params.correction.eta2).max(0.0))
            .sum();
        (pulling <= 0.5).then_some(surface)
    }

    /// `c_ij = d_i·M_i⁻¹ B_ij` [-].
    fn coefficient(&self, g: &PairGeometry<D>, eta2: Real) -> Real {
        self.weight.dot(&ma_weight(g, eta2))
    }
}

/// The wall row `i` of the particles, for the functions of [`wall_rows`].
fn wall<'a, const D: usize>(
    particles: &'a Particles<D>,
    wet: &'a [bool],
    side: Real,
    i: usize,
) -> WallRow<'a, D> {
    WallRow {
        particles,
        wet,
        side,
        i,
    }
}

/// Decides what row `i` imposes (see the module table); a wall row is decided by its wall
/// model ([`wall_rows::row_kind`]).
#[allow(clippy::too_many_arguments)]
fn row_kind<const D: usize>(
    params: &AssemblyParams<D>,
    kernel: &Kernel<D>,
    list: &NeighborList<D>,
    particles: &Particles<D>,
    last: Option<&[Real]>,
    wet: &[bool],
    side: Real,
    i: usize,
) -> RowKind {
    let row = list.row(i);
    match particles.kind(i) {
        ParticleKind::Dummy => RowKind::Dummy,
        ParticleKind::Fluid => {
            if particles.free_surface[i] {
                match SurfaceRow::new(params, kernel, list, last, i) {
                    Some(_) => RowKind::Surface,
                    None => RowKind::Dirichlet,
                }
            } else {
                RowKind::Laplacian
            }
        }
        ParticleKind::Wall => wall_rows::row_kind(
            params.wall,
            params.correction,
            row,
            wall(particles, wet, side, i),
        ),
    }
}

#[cfg(test)]
mod tests {
    use crate::fluid::free_surface::{SurfaceDirection, SurfacePressure};
    use crate::math::Real;
    use crate::particles::lattice::build;
    use crate::simulation::Simulation;

    /// Steps of 1 ms taken before the pressures are read: the first step's pressure is not yet
    /// hydrostatic (1.47 ρ0 g at mid-depth in the first, from the start at `P = 0`); by 0.1 s it is.
    const STEPS: usize = 100;

    /// The still tank of [`crate::simulation::test_tank`] (water H = 0.4 m deep, Δx = 0.05 m)
    /// after [`STEPS`] steps with the surface condition `surface`: the mean pressure of the flagged
    /// surface particles away from the side walls, that of the fluid particles at mid-depth
    /// (z = 0.225 m), and the pressure of the surface particle beside the left wall \[Pa\].
    fn still_tank(surface: SurfacePressure) -> (Real, Real, Real) {
        let (geometry, mut params) = crate::simulation::test_tank(0.05);
        params.method.surface_pressure = surface;
        let mut sim = Simulation::new(params, build(&geometry, 1000.0));
        for _ in 0..STEPS {
            sim.step().expect("the still tank steps");
        }
        let p = &sim.particles;
        let mean = |keep: &dyn Fn(usize) -> bool| {
            let v: Vec<Real> = p
                .fluid()
                .filter(|&i| keep(i))
                .map(|i| p.pressure[i])
                .collect();
            assert!(!v.is_empty());
            v.iter().sum::<Real>() / v.len() as Real
        };
        let inner = |i: usize| (0.2..0.8).contains(&p.position[i][0]);
        let top = mean(&|i| inner(i) && p.free_surface[i]);
        let middle = mean(&|i| inner(i) && (p.position[i][1] - 0.225).abs() < 0.01);
        let corner = mean(&|i| p.free_surface[i] && p.position[i][0] < 0.05);
        (top, middle, corner)
    }

    /// Eq. 6.3 puts `P = 0` at the top layer's centres (z = H − Δx/2), eq. 6.3b on the surface
    /// z = H: at mid-depth the first reads ρ0 g (H − Δx/2 − z), the second ρ0 g (H − z), and the
    /// top layer ρ0 g Δx/2 = 245 Pa. The tolerance, 1 % of ρ0 g (H − z) = 18 Pa, is a tenth of the
    /// offset's effect. With the direction of eq. 6.3c the surface particle beside the wall reads
    /// as those in the middle to 1 Pa; with the first moment's, tilted by the wall particles above
    /// the water, it reads 237.6 Pa against 244.5 Pa (checked to be more than 5 Pa low).
    #[test]
    fn the_surface_row_puts_zero_pressure_on_the_surface() {
        let rho_g = 1000.0 * 9.81;
        let (h, dx, z) = (0.4, 0.05, 0.225);
        let tol = 0.01 * rho_g * (h - z);
        let (top, middle, _) = still_tank(SurfacePressure::AtParticles);
        assert!(top.abs() < 1e-6, "{top}");
        assert!(
            (middle - rho_g * (h - 0.5 * dx - z)).abs() < tol,
            "{middle}"
        );
        for direction in [
            SurfaceDirection::FirstMoment,
            SurfaceDirection::PressureGradient,
        ] {
            let (top, middle, corner) = still_tank(SurfacePressure::AtSurface {
                offset: 0.5,
                direction,
            });
            assert!((top - rho_g * 0.5 * dx).abs() < tol, "{direction:?} {top}");
            assert!(
                (middle - rho_g * (h - z)).abs() < tol,
                "{direction:?} {middle}"
            );
            if direction == SurfaceDirection::PressureGradient {
                assert!(
                    (corner - top).abs() < 1.0,
                    "beside the wall {corner}, middle {top}"
                );
            } else {
                assert!(top - corner > 5.0, "beside the wall {corner}, middle {top}");
            }
        }
    }
}
