//! Free-surface detection (Zheng et al. 2012, rule reconstructed by this project;
//! docs/theory.md §4). Surface particles carry the Dirichlet condition `P = 0`.

use crate::math::{Real, Vector};
use crate::neighbors::NeighborList;
use crate::sph::kernel::Kernel;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Free-surface detection rule (the `free_surface` key of the case).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum FreeSurface {
    /// Density ratio `γ = ρ*/ρ0` plus the auxiliary first moment (default):
    /// `γ < β1` → surface; `γ ≥ β2` → interior; otherwise surface if any component or the norm of
    /// `f_i = Σ_{j≠i} (r_j − r_i) W_ij / (h Σ_j W_ij)` exceeds `γ_f`.
    Mixed {
        /// `β1` [-], below which a particle is on the surface (default 0.85).
        beta1: Real,
        /// `β2` [-], at or above which a particle is interior (default 0.97).
        beta2: Real,
        /// `γ_f` [-], first-moment threshold (default 0.10, about half its flat-surface value).
        gamma_f: Real,
        /// `γ_d` [-], first-moment threshold at or above `β2`: a particle with `γ ≥ β2` is on
        /// the surface if its first moment exceeds `γ_d` (a top layer crowded against a wall or
        /// squeezed sideways). Absent, such a particle is interior.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        gamma_dense: Option<Real>,
    },
    /// Density ratio only (Shao & Lo 2003): surface if `ρ*/ρ0 < threshold` (default 0.99).
    DensityOnly {
        /// Threshold on `ρ*/ρ0` [-].
        threshold: Real,
    },
}

impl Default for FreeSurface {
    fn default() -> Self {
        FreeSurface::Mixed {
            beta1: 0.85,
            beta2: 0.97,
            gamma_f: 0.10,
            gamma_dense: None,
        }
    }
}

/// `γ_d` of [`FreeSurface::with_dense_test`] [-]: two thirds of the first moment of a flat
/// surface's top layer (0.232 on the lattice, docs/theory.md §4), above the largest first moment
/// found inside the water (0.141, beside a layer of twice the lattice density).
pub const DENSE_FIRST_MOMENT: Real = 0.15;

impl FreeSurface {
    /// The mixed rule with the default thresholds and the first-moment test at or above `β2`
    /// (`γ_d` = [`DENSE_FIRST_MOMENT`]; docs/theory.md §4, selectable, not the default).
    pub fn with_dense_test() -> Self {
        match Self::default() {
            FreeSurface::Mixed {
                beta1,
                beta2,
                gamma_f,
                ..
            } => FreeSurface::Mixed {
                beta1,
                beta2,
                gamma_f,
                gamma_dense: Some(DENSE_FIRST_MOMENT),
            },
            other => other,
        }
    }
}

/// What the PPE does with a particle whose support is cut but which the detection left in the
/// water, when its solved pressure is negative (the `surface_suction` key of the case;
/// docs/theory.md §4.1).
///
/// Water at a free surface cannot hold tension: in a single-phase model the air above it is at
/// `P = 0`. A particle against a wall at the waterline, or in a top layer squeezed sideways, can
/// have a density ratio at or above `β2` (the wall particles above the water count in its
/// summation density) and is then interior; its Laplacian row's density term can pull it to a
/// large negative pressure that the walls above it extrapolate. The release makes the surface a
/// complementarity condition on the cut-support particles: after a solve, every interior fluid
/// particle with
/// ```text
/// P_i < 0   and   |f_i| > f_0                                                       (4.3)
/// ```
/// (`f_i` the first moment of eq. 4.2, `f_0` = [`SURFACE_NORMAL_MOMENT`]) is flagged free surface
/// and the PPE is assembled and solved again, until no particle is flagged or `passes` repeats
/// are spent. Particles with a full support keep their suction (water under a deck, behind a
/// paddle). It is the unilateral form of the surface condition (`P ≥ 0` where the support is
/// cut); Ihmsen et al. (2014, *IEEE TVCG* 20:426–435) clamp `P ≥ 0` on every particle instead.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceSuction {
    /// The detection's flags stand for the whole step (the paper's).
    Held,
    /// Eq. 4.3 after each solve, with at most `passes` further solves per solve.
    Released {
        /// Further solves allowed per solve [-] (each only where eq. 4.3 flags a particle).
        passes: usize,
    },
}

/// Flags the interior fluid particles in `rows` (`flags[k]` for particle `rows.start + k`) that
/// eq. 4.3 takes onto the surface: a negative pressure `pressure` [Pa] on a cut support. Returns
/// how many it flagged.
pub fn release_suction<const D: usize>(
    list: &NeighborList<D>,
    kernel: &Kernel<D>,
    pressure: &[Real],
    rows: Range<usize>,
    flags: &mut [bool],
) -> usize {
    flags
        .par_iter_mut()
        .enumerate()
        .map(|(k, flag)| {
            let i = rows.start + k;
            let release = !*flag
                && pressure[i] < 0.0
                && first_moment(list, kernel, i).norm() > SURFACE_NORMAL_MOMENT;
            *flag |= release;
            usize::from(release)
        })
        .sum()
}

/// Where the free-surface particles put the condition `P = 0` (the `surface_pressure` key of the
/// case; docs/theory.md §6.2, eq. 6.3b).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfacePressure {
    /// `P_i = 0` at the surface particle's centre (eq. 6.3; Zhang et al. 2018; Shao & Lo 2003),
    /// which lies about `Δx/2` inside the water: the pressure field is that of a surface `Δx/2`
    /// lower.
    AtParticles,
    /// `P = 0` at the surface itself, `d_i` outside the particle's centre, to first order:
    /// `P_i + d_i·(∇P)_i = 0` with the Ma (2008) gradient of eq. 3.5 and
    /// `|d_i| = offset Δx |f_i| / max(|f_i|, f_0)` (eq. 6.3b), `f_i` the first moment of eq. 4.2,
    /// along `−f_i` or the last step's `−∇P` (eq. 6.3c, [`SurfaceDirection`]).
    AtSurface {
        /// Distance from a surface particle's centre to the surface, in particle spacings [-]
        /// (0.5: each particle stands for a cell of side `Δx` around it).
        offset: Real,
        /// Direction of the offset (default: the first moment's).
        #[serde(default)]
        direction: SurfaceDirection,
    },
}

/// Direction of the surface offset `d_i` of eq. 6.3b (the `direction` key of `at_surface`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceDirection {
    /// Along `−f_i`, the first moment of eq. 4.2 (default).
    #[default]
    FirstMoment,
    /// Along the step's starting `−∇P^n` where it has one (eq. 6.3c), else the first moment's.
    PressureGradient,
}

/// `f_0` of eq. 6.3b [-]: below this norm of the first moment (a particle in a thin sheet or a
/// splash, whose support is cut on several sides) the surface offset shrinks in proportion, so
/// an ill-defined normal carries no weight. It is the mixed rule's default `γ_f`, about half the
/// first moment of a flat surface's top layer (0.232; docs/theory.md §4).
pub const SURFACE_NORMAL_MOMENT: Real = 0.10;

/// The surface offset `d_i` of eq. 6.3b \[m\] for a particle whose first moment is `f` (eq. 4.2):
/// `offset Δx` along the outward normal `−f/|f|`, shortened where `|f| < f_0`.
pub fn surface_offset<const D: usize>(f: &Vector<D>, offset: Real, spacing: Real) -> Vector<D> {
    -f * (offset * spacing / f.norm().max(SURFACE_NORMAL_MOMENT))
}

/// First moment `f_i = Σ_{j≠i} (r_j − r_i) W_ij / (h Σ_j W_ij)` (self included below) [-].
pub fn first_moment<const D: usize>(
    list: &NeighborList<D>,
    kernel: &Kernel<D>,
    i: usize,
) -> Vector<D> {
    let row = list.row(i);
    let mut num = Vector::<D>::zeros();
    let mut den = kernel.value(0.0);
    for (_, g) in row.iter() {
        num -= g.r_ij() * g.w();
        den += g.w();
    }
    num / (kernel.smoothing_length() * den)
}

/// Flags the fluid particles in `rows` (`flags[k]` for particle `rows.start + k`) from their
/// summation density `density` (over fluid, wall and dummy neighbours) [kg m⁻³].
pub fn detect<const D: usize>(
    rule: &FreeSurface,
    list: &NeighborList<D>,
    kernel: &Kernel<D>,
    rest_density: Real,
    density: &[Real],
    rows: Range<usize>,
    flags: &mut [bool],
) {
    flags.par_iter_mut().enumerate().for_each(|(k, flag)| {
        let i = rows.start + k;
        let gamma = density[i] / rest_density;
        *flag = match *rule {
            FreeSurface::DensityOnly { threshold } => gamma < threshold,
            FreeSurface::Mixed {
                beta1,
                beta2,
                gamma_f,
                gamma_dense,
            } => {
                if gamma < beta1 {
                    true
                } else if gamma >= beta2 {
                    gamma_dense.is_some_and(|g| first_moment(list, kernel, i).norm() > g)
                } else {
                    let f = first_moment(list, kernel, i);
                    f.norm() > gamma_f || f.iter().any(|c| c.abs() > gamma_f)
                }
            }
        };
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::operators::density_summation;

    /// The lattice calibration rows of docs/theory.md §4 (2D, h = 1.2 Δx, flat free surface on a square lattice).
    #[test]
    fn reproduces_the_calibration_table() {
        let mut pos = Vec::new();
        for ix in -10..=10 {
            for iy in -12..=0 {
                pos.push(Vector::<2>::new(ix as Real, iy as Real));
            }
        }
        let kernel = Kernel::<2>::new(1.2);
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &pos, kernel.support());
        let mut rho = vec![0.0; pos.len()];
        density_summation(&list, &kernel, 1.0, 0..pos.len(), &mut rho);
        let at = |y: Real| pos.iter().position(|p| p[0] == 0.0 && p[1] == y).unwrap();
        let (top, below, inner) = (at(0.0), at(-1.0), at(-6.0));
        // Table values are given to three decimals.
        assert!((rho[top] - 0.785).abs() < 1e-3, "top {}", rho[top]);
        assert!((rho[below] - 0.996).abs() < 1e-3, "below {}", rho[below]);
        assert!((rho[inner] - 1.000).abs() < 1e-3, "inner {}", rho[inner]);
        assert!((first_moment(&list, &kernel, top).norm() - 0.232).abs() < 1e-3);
        assert!((first_moment(&list, &kernel, below).norm() - 0.006).abs() < 1e-3);
        let mut flags = vec![false; pos.len()];
        detect(
            &FreeSurface::default(),
            &list,
            &kernel,
            1.0,
            &rho,
            0..pos.len(),
            &mut flags,
        );
        assert!(flags[top] && !flags[below] && !flags[inner]);
    }

    /// A top layer squeezed sideways (here to 0.75 Δx, as the water beside a heaving box's
    /// waterline is) reaches the density ratio of the interior (γ = 0.975 ≥ β2) with most of the
    /// flat surface's first moment (|f| = 0.187 against 0.232). Without `γ_d` it is taken for
    /// interior, so it gets a Laplacian row instead of the surface condition; with it, it is on
    /// the surface, and the layer below it (|f| = 0.05) is not.
    #[test]
    fn a_crowded_top_layer_stays_on_the_surface() {
        let c = CrowdedTopLayer::new();
        let (top, below) = (c.at(0.0, 0.0), c.at(0.0, -1.0));
        assert!(
            c.rho[top] > 0.97 && c.rho[below] > 0.97,
            "{} {}",
            c.rho[top],
            c.rho[below]
        );
        assert!(first_moment(&c.list, &c.kernel, top).norm() > 0.18);
        assert!(first_moment(&c.list, &c.kernel, below).norm() < 0.06);
        let flags = |rule: FreeSurface| {
            let f = c.flags(rule);
            (f[top], f[below])
        };
        assert_eq!(flags(FreeSurface::with_dense_test()), (true, false));
        assert_eq!(flags(FreeSurface::default()), (false, false));
    }

    /// Eq. 4.3 on the crowded top layer, which the default rule leaves interior: of the
    /// particles with a negative pressure, the one on the cut support joins the surface; the row
    /// below it and a deep particle keep their suction, and a top-layer particle under pressure
    /// stays interior.
    #[test]
    fn suction_is_released_on_a_cut_support_only() {
        let c = CrowdedTopLayer::new();
        let (top, next, below, deep) = (
            c.at(0.0, 0.0),
            c.at(0.75, 0.0),
            c.at(0.0, -1.0),
            c.at(0.0, -6.0),
        );
        let mut flags = c.flags(FreeSurface::default());
        assert!(!flags[top] && !flags[next] && !flags[below] && !flags[deep]);
        let mut pressure = vec![100.0; c.pos.len()];
        for i in [top, below, deep] {
            pressure[i] = -500.0;
        }
        let n = c.pos.len();
        let released = release_suction(&c.list, &c.kernel, &pressure, 0..n, &mut flags);
        assert_eq!(released, 1);
        assert!(flags[top] && !flags[next] && !flags[below] && !flags[deep]);
        // A second pass finds nothing more.
        assert_eq!(
            release_suction(&c.list, &c.kernel, &pressure, 0..n, &mut flags),
            0
        );
    }

    /// A lattice block (Δx = 1, h = 1.2 Δx) under a top row at 0.75 Δx spacing: a top layer
    /// squeezed sideways, as against a wall at the waterline.
    struct CrowdedTopLayer {
        pos: Vec<Vector<2>>,
        kernel: Kernel<2>,
        list: NeighborList<2>,
        rho: Vec<Real>,
    }

    impl CrowdedTopLayer {
        fn new() -> Self {
            let mut pos = Vec::new();
            for ix in -12..=12 {
                for iy in -12..0 {
                    pos.push(Vector::<2>::new(ix as Real, iy as Real));
                }
            }
            for k in -16..=16 {
                pos.push(Vector::<2>::new(0.75 * k as Real, 0.0));
            }
            let kernel = Kernel::<2>::new(1.2);
            let mut list = NeighborList::<2>::default();
            list.build(&kernel, &pos, kernel.support());
            let mut rho = vec![0.0; pos.len()];
            density_summation(&list, &kernel, 1.0, 0..pos.len(), &mut rho);
            Self {
                pos,
                kernel,
                list,
                rho,
            }
        }

        fn at(&self, x: Real, y: Real) -> usize {
            self.pos
                .iter()
                .position(|p| p[0] == x && p[1] == y)
                .unwrap()
        }

        fn flags(&self, rule: FreeSurface) -> Vec<bool> {
            let mut flags = vec![false; self.pos.len()];
            let n = self.pos.len();
            detect(
                &rule,
                &self.list,
                &self.kernel,
                1.0,
                &self.rho,
                0..n,
                &mut flags,
            );
            flags
        }
    }
}
