//! Our smoothed-aggregation AMG (Vaněk, Mandel & Brezina 1996): the level hierarchy and its
//! V-cycle.
//!
//! **Setup.** Level `0` is the PPE matrix. While a level has more than [`COARSE_SIZE`] rows (and
//! fewer than [`MAX_LEVELS`] levels exist), its rows are aggregated with the level's strength
//! threshold and smoothed ([`super::aggregation`]), and the next level is the Galerkin operator `A_{k+1} = R_k A_k P_k`,
//! `R_k = P_kᵀ` ([`super::galerkin`]). Coarsening stops early when it stalls (more than 90 % of
//! the rows left). The coarsest level is factored densely ([`super::dense`]) when it has at most
//! [`MAX_DENSE`] rows, and otherwise smoothed [`COARSE_SWEEPS`] times.
//!
//! **V-cycle** `z = M⁻¹ r` from `z = 0`: on each level one forward hybrid Gauss–Seidel sweep
//! ([`super::smoother`]) and the residual after it, both in one pass over the level's entries
//! ([`super::smoother::presmooth`]), the residual restricted by `R_k`; the coarsest level
//! solved; on the way up the correction `P_k x_{k+1}` added and one backward sweep
//! ([`super::smoother::correct_and_postsmooth`]). Every kernel is a parallel gather
//! over fixed row blocks, so the result is bit-identical at any thread count, and every vector
//! belongs to the hierarchy, so a cycle allocates nothing.
//!
//! **The finest level is the caller's current matrix.** The hierarchy keeps `P_0`, `R_0` and the
//! coarse operators of the matrix it was built from, but smooths and takes residuals with the
//! matrix of the solve at hand ([`SmoothedAggregation::refresh`] takes its diagonal), so a kept
//! hierarchy is stale only in its coarse correction.

use super::aggregation::{threshold, Aggregation};
use super::dense::DenseLu;
use super::galerkin::{galerkin, GalerkinScratch, Transpose};
use super::smoother::{correct_and_postsmooth, presmooth, sweep, Blocks, Sweep, System};
use crate::csr::Csr;
use crate::reduce::dot;
use crate::team::Team;
use rayon::prelude::*;

/// A level with at most this many rows is the coarsest.
pub const COARSE_SIZE: usize = 300;
/// Most levels, the finest included.
pub const MAX_LEVELS: usize = 12;
/// A coarsest level up to this size is factored densely (coarsening that stalls above it is
/// smoothed instead).
pub const MAX_DENSE: usize = 600;
/// Symmetric sweep pairs on a coarsest level too large to factor.
pub const COARSE_SWEEPS: usize = 10;

/// One level: its operator (empty on level 0, which is the caller's matrix), the transfers to
/// the next coarser level, and the cycle's vectors.
#[derive(Debug, Default)]
struct Level {
    a: Csr,
    inv_diag: Vec<f64>,
    /// The smoother's row blocks of the level's operator (level 0: of the caller's matrix, taken
    /// anew for every solve).
    blocks: Blocks,
    /// `P_k` (rows of this level × rows of the next), `R_k = P_kᵀ`.
    p: Csr,
    r: Transpose,
    /// Correction and right-hand side (empty on level 0, whose are the caller's `z` and `r`).
    x: Vec<f64>,
    b: Vec<f64>,
    /// The residual on the way down, the smoother's copy of old values on the way up (the
    /// residual is restricted before the copy is needed: one vector serves both, 8 bytes a
    /// particle on level 0).
    res: Vec<f64>,
}

impl Level {
    /// Sizes the residual and smoother vectors for the operator `a`, arranges `a`'s rows for
    /// the smoother and fills `inv_diag` from it (level 0).
    fn fit(&mut self, a: &mut Csr) {
        let n = a.n_rows();
        for v in [&mut self.res, &mut self.inv_diag] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.blocks.arrange(a);
        fill_inv_diag(a, &mut self.inv_diag);
    }

    /// [`Level::fit`] for the level's own operator, with its correction and right-hand side.
    fn fit_own(&mut self) {
        let mut a = std::mem::take(&mut self.a);
        self.fit(&mut a);
        for v in [&mut self.x, &mut self.b] {
            v.clear();
            v.resize(a.n_rows(), 0.0);
        }
        self.a = a;
    }
}

/// `inv_diag[i] = 1 / a_ii`, `0` where `a_ii = 0`.
fn fill_inv_diag(a: &Csr, inv_diag: &mut [f64]) {
    inv_diag
        .par_iter_mut()
        .with_min_len(512)
        .enumerate()
        .for_each(|(i, d)| {
            let a_ii = a.diagonal(i);
            *d = if a_ii != 0.0 { 1.0 / a_ii } else { 0.0 };
        });
}

/// Power iterations of [`spectral_radius`].
const POWER_ITERATIONS: usize = 15;

/// An estimate of the spectral radius `ρ(D⁻¹A)`, `inv_diag[i] = 1 / a_ii`: the growth
/// `‖y_m‖ / ‖y_{m−1}‖` of [`POWER_ITERATIONS`] power iterations `y_m = D⁻¹A y_{m−1}` from a fixed
/// start with entries in `[0.5, 1.5)` (so the result does not depend on the threads), the
/// growth of the last iteration, and at most Gershgorin's bound
/// `max_i Σ_j |a_ij| / |a_ii|`. `x` and `y` are scratch of `a`'s row count.
fn spectral_radius(a: &Csr, inv_diag: &[f64], x: &mut [f64], y: &mut [f64]) -> f64 {
    let n = a.n_rows();
    let (mut x, mut y) = (x, y);
    let gershgorin = (0..n)
        .into_par_iter()
        .with_min_len(512)
        .map(|i| a.row(i).1.iter().map(|v| v.abs()).sum::<f64>() * inv_diag[i].abs())
        .reduce(|| 0.0, f64::max);
    x.par_iter_mut()
        .with_min_len(512)
        .enumerate()
        .for_each(|(i, v)| {
            *v = 0.5 + (i.wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0;
        });
    let mut norm = dot(x, x).sqrt();
    let mut rho: f64 = 0.0;
    for _ in 0..POWER_ITERATIONS {
        if norm == 0.0 {
            break;
        }
        a.mul_vec(x, y);
        y.par_iter_mut()
            .with_min_len(512)
            .zip(inv_diag.par_iter())
            .for_each(|(v, d)| *v *= d);
        let next = dot(y, y).sqrt();
        rho = next / norm;
        norm = next;
        std::mem::swap(&mut x, &mut y);
    }
    rho.min(gershgorin)
}

/// The hierarchy and its setup buffers (module documentation).
#[derive(Debug, Default)]
pub struct SmoothedAggregation {
    /// Levels, finest first; only the first `depth` are in use (the rest keep their buffers).
    levels: Vec<Level>,
    depth: usize,
    coarse: DenseLu,
    coarse_dense: bool,
    aggregation: Aggregation,
    galerkin: GalerkinScratch,
    marker: Vec<usize>,
}

impl SmoothedAggregation {
    /// Builds the hierarchy of `a` (square), whose rows it arranges for the smoother
    /// ([`Blocks::arrange`]: the same matrix, each row's entries in another order). `work` is
    /// scratch of at least `a`'s rows for the spectral-radius estimates (the caller's: a Krylov
    /// vector that is free while the preconditioner is set up).
    ///
    /// # Panics
    /// If `work` is shorter than `a`'s rows.
    pub fn setup(&mut self, a: &mut Csr, work: &mut [f64]) {
        assert!(work.len() >= a.n_rows(), "AMG setup: work vector too short");
        if self.levels.is_empty() {
            self.levels.push(Level::default());
        }
        self.levels[0].fit(a);
        let mut k = 0;
        loop {
            let n = if k == 0 {
                a.n_rows()
            } else {
                self.levels[k].a.n_rows()
            };
            if n <= COARSE_SIZE || k + 1 >= MAX_LEVELS {
                break;
            }
            if self.levels.len() < k + 2 {
                self.levels.push(Level::default());
            }
            let (fine, coarse) = self.levels.split_at_mut(k + 1);
            let Level {
                a: level_a,
                inv_diag,
                p,
                r,
                res,
                ..
            } = &mut fine[k];
            let a = &*a;
            let op = if k == 0 { a } else { &*level_a };
            self.aggregation.build(op, inv_diag, threshold(k));
            let m = self.aggregation.count;
            if m == 0 || 10 * m > 9 * n {
                break;
            }
            let rho = spectral_radius(op, inv_diag, res, &mut work[..n]);
            self.aggregation
                .prolongator(op, inv_diag, rho, p, &mut self.marker);
            r.build(p, m, &mut self.marker);
            let next = &mut coarse[0];
            galerkin(r, op, p, m, &mut next.a, &mut self.galerkin);
            next.fit_own();
            k += 1;
        }
        self.depth = k + 1;
        let op = if k == 0 { &*a } else { &self.levels[k].a };
        self.coarse_dense = op.n_rows() <= MAX_DENSE;
        if self.coarse_dense {
            self.coarse.factor(op);
        }
    }

    /// Takes `a`, the matrix of the coming solves (same size as the one of the setup), as the
    /// finest level: arranges its rows for the smoother and takes its diagonal.
    pub fn refresh(&mut self, a: &mut Csr) {
        let level = &mut self.levels[0];
        level.blocks.arrange(a);
        fill_inv_diag(a, &mut level.inv_diag);
    }

    /// Levels in use and the rows and stored entries of each (the finest level's entries are
    /// those of `a`), for reports and tests.
    pub fn shape(&self, a: &Csr) -> Vec<(usize, usize)> {
        (0..self.depth)
            .map(|k| {
                let op = if k == 0 { a } else { &self.levels[k].a };
                (op.n_rows(), op.nnz())
            })
            .collect()
    }

    /// `z = M⁻¹ r`, one V-cycle (module documentation) on the current matrix `a`. Level 0
    /// works on `r` and `z` themselves.
    ///
    /// # Panics
    /// If [`SmoothedAggregation::setup`] has not run for a matrix of `a`'s size.
    pub fn apply(&mut self, team: &Team, a: &Csr, r: &[f64], z: &mut [f64]) {
        let last = self.depth - 1;
        for k in 0..last {
            let (fine, coarse) = self.levels.split_at_mut(k + 1);
            let Level {
                a: level_a,
                inv_diag,
                blocks,
                p,
                r: restrict,
                x,
                b,
                res,
                ..
            } = &mut fine[k];
            let (op, b, x): (&Csr, &[f64], &mut [f64]) = if k == 0 {
                (a, r, &mut *z)
            } else {
                (&*level_a, b, x)
            };
            presmooth(
                team,
                &System {
                    a: op,
                    blocks,
                    inv_diag,
                    b,
                },
                x,
                res,
            );
            restrict.mul_vec(team, p, res, &mut coarse[0].b);
        }
        self.solve_coarsest(team, a, r, z);
        for k in (0..last).rev() {
            let (fine, coarse) = self.levels.split_at_mut(k + 1);
            let Level {
                a: level_a,
                inv_diag,
                blocks,
                p,
                x,
                b,
                res,
                ..
            } = &mut fine[k];
            let (op, b, x): (&Csr, &[f64], &mut [f64]) = if k == 0 {
                (a, r, &mut *z)
            } else {
                (&*level_a, b, x)
            };
            let system = System {
                a: op,
                blocks,
                inv_diag,
                b,
            };
            correct_and_postsmooth(team, &system, (&*p, &coarse[0].x[..]), x, res);
        }
    }

    /// The coarsest level's correction; `r`, `z` are level 0's (used when it is the coarsest).
    fn solve_coarsest(&mut self, team: &Team, a: &Csr, r: &[f64], z: &mut [f64]) {
        let k = self.depth - 1;
        let Level {
            a: level_a,
            inv_diag,
            blocks,
            x,
            b,
            res,
            ..
        } = &mut self.levels[k];
        let (op, b, x): (&Csr, &[f64], &mut [f64]) =
            if k == 0 { (a, r, z) } else { (&*level_a, b, x) };
        if self.coarse_dense {
            self.coarse.solve(b, x);
            return;
        }
        x.fill(0.0);
        let system = System {
            a: op,
            blocks,
            inv_diag,
            b,
        };
        for _ in 0..COARSE_SWEEPS {
            sweep(team, &system, x, res, Sweep::Forward);
            sweep(team, &system, x, res, Sweep::Backward);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 5-point Laplacian on an `m × m` grid with the outer ring as Dirichlet identity rows (as
    /// the PPE's free-surface rows are).
    fn poisson(m: usize) -> Csr {
        let mut a = Csr::new();
        a.clear();
        for iy in 0..m {
            for ix in 0..m {
                let i = iy * m + ix;
                if ix == 0 || iy == 0 || ix + 1 == m || iy + 1 == m {
                    a.col.push(i as u32);
                    a.val.push(1.0);
                } else {
                    for (j, v) in [(i - 1, -1.0), (i + 1, -1.0), (i - m, -1.0), (i + m, -1.0)] {
                        a.col.push(j as u32);
                        a.val.push(v);
                    }
                    a.col.push(i as u32);
                    a.val.push(4.0);
                }
                a.finish_row();
            }
        }
        a
    }

    #[test]
    fn a_small_system_is_solved_exactly_on_one_level() {
        let mut a = poisson(12); // 144 rows ≤ COARSE_SIZE
        let mut amg = SmoothedAggregation::default();
        amg.setup(&mut a, &mut [0.0; 144]);
        assert_eq!(amg.shape(&a).len(), 1);
        let r: Vec<f64> = (0..144).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut z = vec![0.0; 144];
        crate::team::run(|t| amg.apply(t, &a, &r, &mut z));
        let mut res = vec![0.0; 144];
        a.residual(&r, &z, &mut res);
        assert!(res.iter().all(|v| v.abs() < 1e-12), "{res:?}");
    }

    #[test]
    fn levels_shrink_to_the_coarse_size_and_one_cycle_reduces_the_error() {
        let m = 80;
        let mut a = poisson(m);
        let mut amg = SmoothedAggregation::default();
        amg.setup(&mut a, &mut vec![0.0; m * m]);
        let shape = amg.shape(&a);
        assert!(shape.len() >= 2, "{shape:?}");
        for pair in shape.windows(2) {
            assert!(2 * pair[1].0 < pair[0].0, "coarsening too slow: {shape:?}");
        }
        assert!(shape.last().unwrap().0 <= COARSE_SIZE, "{shape:?}");
        // Stationary iteration x ← x + M⁻¹(b − A x): a V-cycle that works shrinks the residual
        // by a large factor each time (0.26 here; Gauss–Seidel alone reduces smooth errors by
        // only cos²(π/m) ≈ 0.998 per sweep).
        let n = m * m;
        let b: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
            .collect();
        let (mut x, mut r, mut z) = (vec![0.0; n], b.clone(), vec![0.0; n]);
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let first = norm(&r);
        for _ in 0..5 {
            crate::team::run(|t| amg.apply(t, &a, &r, &mut z));
            x.iter_mut().zip(&z).for_each(|(x, z)| *x += z);
            a.residual(&b, &x, &mut r);
        }
        let factor = (norm(&r) / first).powf(1.0 / 5.0);
        assert!(factor < 0.5, "mean residual reduction per cycle {factor}");
    }
}
