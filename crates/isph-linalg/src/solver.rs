//! The solver a case file selects: BiCGSTAB ([`crate::krylov`]) with the Jacobi or the AMG
//! preconditioner, their state kept over the solves of a run.

use crate::amg::{AmgPreconditioner, Coarsening};
use crate::csr::Csr;
use crate::jacobi::Jacobi;
use crate::krylov::{BiCgStab, SolveError, SolveInfo, Start, Tolerances};

/// Solver settings (the `[solver]` table of a case file).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SolverParams {
    /// Relative tolerance on the residual: converged when `‖b − A x‖₂ ≤ rel_tol ‖b‖₂` (or the
    /// absolute test below) [-].
    pub rel_tol: f64,
    /// Absolute tolerance on the residual `‖b − A x‖₂`, in the units of `b`; the bar is
    /// `max(rel_tol ‖b‖₂, abs_tol)`. It decides alone when `b = 0`.
    pub abs_tol: f64,
    /// Most BiCGSTAB iterations (two matrix products each) before giving up.
    pub max_iters: usize,
    /// Preconditioner `K`.
    pub preconditioner: Preconditioner,
}

impl SolverParams {
    /// The stopping rule of the iteration.
    pub fn tolerances(&self) -> Tolerances {
        Tolerances {
            rel_tol: self.rel_tol,
            abs_tol: self.abs_tol,
            max_iters: self.max_iters,
        }
    }
}

/// The preconditioner `K` of the BiCGSTAB solve (the `[solver] preconditioner` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum Preconditioner {
    /// `K = diag(A)`: no setup, iterations grow with the resolution.
    Jacobi,
    /// One algebraic-multigrid V-cycle ([`crate::amg`]), the hierarchy rebuilt every
    /// `rebuild_interval` solves (`≥ 1`) and whenever the numbering changes.
    Amg {
        /// Solves served by one hierarchy [-].
        rebuild_interval: usize,
        /// Which hierarchy (default: our smoothed aggregation).
        #[cfg_attr(feature = "serde", serde(default))]
        coarsening: Coarsening,
    },
}

/// What [`Solver::solve`] gives back: the matrix it was given and the outcome.
#[derive(Debug)]
pub struct Solved {
    /// The matrix of the solve: the same operator, its rows' entries possibly in another order
    /// (the AMG smoother's, [`crate::amg::Prepared`]); refill it for the next solve.
    pub matrix: Csr,
    /// The solve's report, or why it failed (`x` then holds the last iterate).
    pub outcome: Result<SolveInfo, SolveError>,
}

/// BiCGSTAB and its preconditioners, kept for a whole run: the Krylov vectors, the Jacobi
/// diagonal and the AMG hierarchy grow to the largest system and are reused, so a solve
/// allocates nothing after warm-up (the opt-in Ruge–Stüben hierarchy excepted).
#[derive(Debug, Default)]
pub struct Solver {
    krylov: BiCgStab,
    jacobi: Jacobi,
    amg: AmgPreconditioner,
}

impl Solver {
    /// A solver with empty workspaces.
    pub fn new() -> Self {
        Self::default()
    }

    /// Drops a kept AMG hierarchy (call when the unknowns are renumbered).
    pub fn invalidate_preconditioner(&mut self) {
        self.amg.invalidate();
    }

    /// AMG hierarchy setups so far (0 with the Jacobi preconditioner).
    pub fn preconditioner_setups(&self) -> usize {
        self.amg.setups()
    }

    /// Rows and entries of each level of the smoothed-aggregation hierarchy kept for `a`
    /// ([`AmgPreconditioner::shape`]).
    pub fn hierarchy_shape(&self, a: &Csr) -> Option<Vec<(usize, usize)>> {
        self.amg.shape(a)
    }

    /// Solves `a x = b`, warm-started from the `x` passed in ([`BiCgStab::start`]; the
    /// preconditioner is set up only when the warm start misses the tolerance, then
    /// [`BiCgStab::finish`]). Takes the matrix and gives it back in [`Solved::matrix`]: the
    /// AMG preconditioner holds its finest level with each row's entries in its smoother's
    /// order, which is why it does not borrow the caller's matrix.
    ///
    /// # Panics
    /// If `b` or `x` does not have `a.n_rows()` entries, or a column index is `≥ a.n_rows()`.
    pub fn solve(&mut self, a: Csr, b: &[f64], x: &mut [f64], params: &SolverParams) -> Solved {
        let tol = params.tolerances();
        let started = match self.krylov.start(&a, b, x, &tol) {
            Ok(Start::Iterate(started)) => started,
            Ok(Start::Converged(info)) => return solved(a, Ok(info)),
            Err(e) => return solved(a, Err(e)),
        };
        match params.preconditioner {
            Preconditioner::Jacobi => {
                self.jacobi.setup(&a);
                let outcome = self
                    .krylov
                    .finish(&a, &mut self.jacobi, b, x, &tol, started);
                solved(a, outcome)
            }
            Preconditioner::Amg {
                rebuild_interval,
                coarsening,
            } => {
                let work = self.krylov.setup_scratch();
                match self.amg.prepare(a, rebuild_interval, coarsening, work) {
                    Ok(prepared) => {
                        let outcome =
                            self.krylov
                                .finish(&prepared, &mut self.amg, b, x, &tol, started);
                        solved(prepared.into_matrix(), outcome)
                    }
                    Err((a, message)) => solved(a, Err(SolveError::Preconditioner { message })),
                }
            }
        }
    }
}

/// A [`Solved`] (a named pair, not a tuple).
fn solved(matrix: Csr, outcome: Result<SolveInfo, SolveError>) -> Solved {
    Solved { matrix, outcome }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testing::Lcg;

    /// [`Solver::solve`] on `a` in place (the matrix comes back, possibly rearranged).
    fn solve(
        solver: &mut Solver,
        a: &mut Csr,
        b: &[f64],
        x: &mut [f64],
        params: &SolverParams,
    ) -> Result<SolveInfo, SolveError> {
        let solved = solver.solve(std::mem::take(a), b, x, params);
        *a = solved.matrix;
        solved.outcome
    }

    const TIGHT: SolverParams = SolverParams {
        rel_tol: 1e-10,
        abs_tol: 0.0,
        max_iters: 1000,
        preconditioner: Preconditioner::Jacobi,
    };

    /// 5-point Dirichlet Laplacian (4 on the diagonal, −1 to each neighbour) on an m × m grid.
    /// SPD, with eigenvalues 4 − 2cos(kπh) − 2cos(lπh), h = 1/(m+1).
    fn poisson_2d(m: usize) -> Csr {
        let mut a = Csr::new();
        for iy in 0..m {
            for ix in 0..m {
                let i = iy * m + ix;
                // Neighbours first, diagonal last: the solver must find it anywhere in the row.
                let mut push = |j: usize, v: f64| {
                    a.col.push(j as u32);
                    a.val.push(v);
                };
                if ix > 0 {
                    push(i - 1, -1.0);
                }
                if ix + 1 < m {
                    push(i + 1, -1.0);
                }
                if iy > 0 {
                    push(i - m, -1.0);
                }
                if iy + 1 < m {
                    push(i + m, -1.0);
                }
                push(i, 4.0);
                a.finish_row();
            }
        }
        a
    }

    /// 2-norm condition number of [`poisson_2d`]: λmax / λmin = (1 + cos πh) / (1 − cos πh).
    fn poisson_2d_cond(m: usize) -> f64 {
        let c = (std::f64::consts::PI / (m + 1) as f64).cos();
        (1.0 + c) / (1.0 - c)
    }

    /// Non-symmetric, strictly row-diagonally dominant random sparse matrix: `k` random
    /// off-diagonal entries in [−1, 1] per row, diagonal of random sign with
    /// |a_ii| = (1.2 … 2) Σ_j |a_ij| + 0.1, scattered to a random place in the row.
    fn random_dominant(n: usize, k: usize, rng: &mut Lcg) -> Csr {
        let mut a = Csr::new();
        for i in 0..n {
            let start = a.col.len();
            let mut off = 0.0;
            for _ in 0..k {
                let mut j = rng.below(n);
                if j == i {
                    j = (j + 1) % n;
                }
                let v = 2.0 * rng.uniform() - 1.0;
                off += f64::abs(v);
                a.col.push(j as u32);
                a.val.push(v);
            }
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            a.col.push(i as u32);
            a.val.push(sign * ((1.2 + 0.8 * rng.uniform()) * off + 0.1));
            let at = start + rng.below(k + 1);
            let last = a.col.len() - 1;
            a.col.swap(at, last);
            a.val.swap(at, last);
            a.finish_row();
        }
        a
    }

    fn to_dense(a: &Csr) -> Vec<Vec<f64>> {
        let n = a.n_rows();
        let mut d = vec![vec![0.0; n]; n];
        for (i, row) in d.iter_mut().enumerate() {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                row[j as usize] += x;
            }
        }
        d
    }

    /// Dense Gaussian elimination with partial pivoting (reference solution).
    fn dense_solve(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for k in 0..n {
            let piv = (k..n)
                .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
                .unwrap();
            assert!(m[piv][k] != 0.0, "singular matrix");
            m.swap(k, piv);
            b.swap(k, piv);
            let (top, below) = m.split_at_mut(k + 1);
            let (b_top, b_below) = b.split_at_mut(k + 1);
            let (pivot, b_k) = (&top[k], b_top[k]);
            for (row, bi) in below.iter_mut().zip(b_below) {
                let f = row[k] / pivot[k];
                if f != 0.0 {
                    for (aij, &akj) in row[k..].iter_mut().zip(&pivot[k..]) {
                        *aij -= f * akj;
                    }
                    *bi -= f * b_k;
                }
            }
        }
        let mut x = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|j| m[k][j] * x[j]).sum();
            x[k] = (b[k] - s) / m[k][k];
        }
        x
    }

    fn norm2(a: &[f64]) -> f64 {
        a.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    fn norm_inf(a: &[f64]) -> f64 {
        a.iter().fold(0.0, |m, v| f64::max(m, v.abs()))
    }

    /// Independent (serial, dense) relative residual ‖b − A x‖₂ / ‖b‖₂.
    fn dense_rel_residual(d: &[Vec<f64>], b: &[f64], x: &[f64]) -> f64 {
        let r: Vec<f64> = d
            .iter()
            .zip(b)
            .map(|(row, &bi)| bi - row.iter().zip(x).map(|(a, x)| a * x).sum::<f64>())
            .collect();
        norm2(&r) / norm2(b)
    }

    fn random_vec(n: usize, rng: &mut Lcg) -> Vec<f64> {
        (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect()
    }

    /// BiCGSTAB iterations to 10⁻⁸ on [`poisson_2d`] (`m × m`) with a random right-hand side.
    fn iterations(m: usize, preconditioner: Preconditioner) -> usize {
        let mut a = poisson_2d(m);
        let n = a.n_rows();
        let b = random_vec(n, &mut Lcg(3));
        let mut x = vec![0.0; n];
        let params = SolverParams {
            rel_tol: 1e-8,
            preconditioner,
            ..TIGHT
        };
        let info = solve(&mut Solver::new(), &mut a, &b, &mut x, &params).unwrap();
        let d_res = {
            let mut r = vec![0.0; n];
            a.residual(&b, &x, &mut r);
            norm2(&r) / norm2(&b)
        };
        assert!(d_res <= 1e-8, "m = {m}: true residual {d_res}");
        info.iterations
    }

    #[test]
    fn smoothed_aggregation_keeps_iterations_flat_as_the_grid_is_refined() {
        // Multigrid's promise (Vaněk et al. 1996, Table 5.1: flat counts for 2D Poisson): 16x
        // the unknowns may add a few iterations, Jacobi's count grows with the grid (≈ 2x per
        // doubling of m, the square root of the condition number).
        let amg = Preconditioner::Amg {
            rebuild_interval: 1,
            coarsening: Coarsening::SmoothedAggregation,
        };
        let (coarse, fine) = (iterations(40, amg), iterations(160, amg));
        let (jacobi_coarse, jacobi_fine) = (
            iterations(40, Preconditioner::Jacobi),
            iterations(160, Preconditioner::Jacobi),
        );
        assert!(fine <= 12 && fine <= coarse + 4, "AMG: {coarse} → {fine}");
        assert!(
            jacobi_fine >= 3 * jacobi_coarse,
            "Jacobi: {jacobi_coarse} → {jacobi_fine}"
        );
        assert!(5 * fine < jacobi_fine, "AMG {fine} vs Jacobi {jacobi_fine}");
    }

    #[test]
    fn spd_poisson_matches_dense_solve() {
        let m = 14; // 196 unknowns
        let mut a = poisson_2d(m);
        let n = a.n_rows();
        let mut rng = Lcg(7);
        let b = random_vec(n, &mut rng);
        let d = to_dense(&a);
        let exact = dense_solve(d.clone(), b.clone());

        let mut x = vec![0.0; n];
        let info = solve(&mut Solver::new(), &mut a, &b, &mut x, &TIGHT).unwrap();
        assert!(info.iterations > 0 && info.iterations < 200, "{info:?}");
        assert!(info.residual <= TIGHT.rel_tol);
        // The reported residual is the true one: an independent dense recomputation agrees to
        // rounding (‖b − A x‖ carries ≈ ε ‖A‖ ‖x‖ ≈ 1e-15 ‖b‖ of summation error here).
        let res = dense_rel_residual(&d, &b, &x);
        assert!((res - info.residual).abs() <= 1e-13, "{res} vs {info:?}");

        // Forward error: ‖x − x*‖₂/‖x*‖₂ ≤ κ₂(A) ‖b − A x‖₂/‖b‖₂ (κ₂ = λmax/λmin ≈ 81 for
        // m = 14), plus the reference's own error, ≈ κ n ε ≈ 4e-12 at most (GE with pivoting is
        // backward stable; tiny for this well-conditioned A).
        let kappa = poisson_2d_cond(m);
        let err: Vec<f64> = x.iter().zip(&exact).map(|(x, e)| x - e).collect();
        let rel_err = norm2(&err) / norm2(&exact);
        let bound = kappa * info.residual + kappa * n as f64 * f64::EPSILON;
        assert!(rel_err <= bound, "rel err {rel_err} > {bound}");
        assert!(rel_err <= 1e-8); // κ · rel_tol = 8e-9: the tolerance delivers what it says
    }

    #[test]
    fn poisson_1d_matches_dense_solve() {
        // Tridiagonal [−1, 2, −1], n = 200: κ₂ = (1 + cos πh)/(1 − cos πh) ≈ 1.6e4, h = 1/201.
        let n = 200;
        let mut a = Csr::new();
        for i in 0..n {
            a.col.push(i as u32);
            a.val.push(2.0);
            if i > 0 {
                a.col.push(i as u32 - 1);
                a.val.push(-1.0);
            }
            if i + 1 < n {
                a.col.push(i as u32 + 1);
                a.val.push(-1.0);
            }
            a.finish_row();
        }
        let b: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.1).sin() + 0.5).collect();
        let exact = dense_solve(to_dense(&a), b.clone());
        let mut x = vec![0.0; n];
        let params = SolverParams {
            rel_tol: 1e-12,
            ..TIGHT
        };
        let info = solve(&mut Solver::new(), &mut a, &b, &mut x, &params).unwrap();
        let c = (std::f64::consts::PI / (n + 1) as f64).cos();
        let kappa = (1.0 + c) / (1.0 - c);
        let err: Vec<f64> = x.iter().zip(&exact).map(|(x, e)| x - e).collect();
        let rel_err = norm2(&err) / norm2(&exact);
        // Same bound as the 2D case: κ · residual, plus the reference's ≈ κ n ε ≈ 7e-10.
        let bound = kappa * info.residual + kappa * n as f64 * f64::EPSILON;
        assert!(rel_err <= bound, "rel err {rel_err} > {bound} ({info:?})");
    }

    #[test]
    fn nonsymmetric_dominant_matches_dense_solve() {
        let n = 200;
        let mut rng = Lcg(2024);
        let mut a = random_dominant(n, 6, &mut rng);
        let d = to_dense(&a);
        assert!(
            (0..n).any(|i| (0..n).any(|j| d[i][j] != d[j][i])),
            "test matrix must be non-symmetric"
        );
        let b = random_vec(n, &mut rng);
        let exact = dense_solve(d.clone(), b.clone());

        let mut x = vec![0.0; n];
        let info = solve(&mut Solver::new(), &mut a, &b, &mut x, &TIGHT).unwrap();
        assert!(info.residual <= TIGHT.rel_tol);
        let res = dense_rel_residual(&d, &b, &x);
        assert!((res - info.residual).abs() <= 1e-13, "{res} vs {info:?}");

        // Conditioning of a strictly diagonally dominant matrix (Varah 1975):
        // ‖A⁻¹‖∞ ≤ 1 / minᵢ(|a_ii| − Σ_{j≠i} |a_ij|), so κ∞ ≤ ‖A‖∞ / minᵢ δᵢ.
        let (mut a_inf, mut delta) = (0.0f64, f64::INFINITY);
        for (i, row) in d.iter().enumerate() {
            let off: f64 = row
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, v)| v.abs())
                .sum();
            a_inf = a_inf.max(off + row[i].abs());
            delta = delta.min(row[i].abs() - off);
        }
        let kappa_inf = a_inf / delta;
        // ‖e‖∞/‖x*‖∞ ≤ κ∞ ‖r‖∞/‖b‖∞ ≤ κ∞ √n ‖r‖₂/‖b‖₂ (‖r‖∞ ≤ ‖r‖₂, ‖b‖∞ ≥ ‖b‖₂/√n), plus
        // the reference's own ≈ κ∞ n ε.
        let err: Vec<f64> = x.iter().zip(&exact).map(|(x, e)| x - e).collect();
        let rel_err = norm_inf(&err) / norm_inf(&exact);
        let bound =
            kappa_inf * (n as f64).sqrt() * info.residual + kappa_inf * n as f64 * f64::EPSILON;
        assert!(
            rel_err <= bound,
            "rel err {rel_err} > {bound} (κ∞ ≤ {kappa_inf}, {info:?})"
        );
    }

    #[test]
    fn warm_start_from_exact_solution_takes_no_iteration() {
        let mut a = poisson_2d(10);
        let n = a.n_rows();
        let mut rng = Lcg(3);
        let x_star = random_vec(n, &mut rng);
        let mut b = vec![0.0; n];
        a.mul_vec(&x_star, &mut b);
        // b = A x* computed by the same deterministic row sums that `solve` uses for b − A x,
        // so the residual of x* is exactly 0: even zero tolerances are met.
        let params = SolverParams {
            rel_tol: 0.0,
            abs_tol: 0.0,
            max_iters: 10,
            preconditioner: Preconditioner::Jacobi,
        };
        let mut x = x_star.clone();
        let info = solve(&mut Solver::new(), &mut a, &b, &mut x, &params).unwrap();
        assert_eq!(
            info,
            SolveInfo {
                iterations: 0,
                residual: 0.0
            }
        );
        assert_eq!(x, x_star);
    }

    #[test]
    fn warm_start_saves_iterations() {
        let mut a = poisson_2d(14);
        let n = a.n_rows();
        let b = random_vec(n, &mut Lcg(11));
        let mut solver = Solver::new();
        let mut x = vec![0.0; n];
        let cold = solve(&mut solver, &mut a, &b, &mut x, &TIGHT).unwrap();
        // Perturb the right-hand side by 1e-6 relative: the previous answer is a close guess.
        let b2: Vec<f64> = b.iter().map(|v| v * (1.0 + 1e-6)).collect();
        let warm = solve(&mut solver, &mut a, &b2, &mut x, &TIGHT).unwrap();
        assert!(warm.iterations < cold.iterations, "{warm:?} vs {cold:?}");
    }

    #[test]
    fn zero_rhs_gives_zero_solution() {
        let mut a = poisson_2d(5);
        let n = a.n_rows();
        let mut solver = Solver::new();
        let mut x = vec![1.0; n];
        let info = solve(&mut solver, &mut a, &vec![0.0; n], &mut x, &TIGHT).unwrap();
        assert_eq!(info.iterations, 0);
        assert_eq!(info.residual, 0.0);
        assert!(x.iter().all(|&v| v == 0.0));

        // A warm start within abs_tol (‖A x‖₂ = 1e-9 · ‖A·1‖₂ ≈ 2.4e-8 < 1e-6) is kept.
        let params = SolverParams {
            abs_tol: 1e-6,
            ..TIGHT
        };
        let mut x = vec![1e-9; n];
        let info = solve(&mut solver, &mut a, &vec![0.0; n], &mut x, &params).unwrap();
        assert_eq!(info.iterations, 0);
        assert!(info.residual > 0.0 && info.residual <= 1e-6);
        assert!(x.iter().all(|&v| v == 1e-9));
    }

    #[test]
    fn too_few_iterations_is_not_converged() {
        let mut a = poisson_2d(14);
        let n = a.n_rows();
        let b = random_vec(n, &mut Lcg(5));
        let mut x = vec![0.0; n];
        let params = SolverParams {
            rel_tol: 1e-12,
            abs_tol: 0.0,
            max_iters: 3,
            preconditioner: Preconditioner::Jacobi,
        };
        let err = solve(&mut Solver::new(), &mut a, &b, &mut x, &params).unwrap_err();
        match err {
            SolveError::NotConverged {
                iterations,
                residual,
                tolerance,
            } => {
                assert_eq!(iterations, 3);
                // Three iterations on κ ≈ 81 reduce the residual, but nowhere near 1e-12.
                assert!(residual > 1e-12 && residual < 1.0, "{residual}");
                assert_eq!(tolerance, 1e-12);
                // The reported residual is the true one of the x left behind.
                let res = dense_rel_residual(&to_dense(&a), &b, &x);
                assert!((res - residual).abs() <= 1e-13);
            }
            e => panic!("expected NotConverged, got {e:?}"),
        }
        let msg = err.to_string();
        assert!(
            msg.starts_with("solve did not converge: 3 iterations, relative residual ")
                && msg.ends_with("(tolerance 1.0e-12)"),
            "{msg}"
        );
    }

    #[test]
    fn breakdown_is_reported_after_one_restart() {
        // A = [[0, 1], [1, 0]] (no diagonal: Jacobi uses 1), b = e₁, x₀ = 0: r̂ = r = e₁,
        // v = A e₁ = e₂ ⊥ r̂, so (r̂, v) = 0 exactly, and again after the restart.
        let mut a = Csr::new();
        a.col.push(1);
        a.val.push(1.0);
        a.finish_row();
        a.col.push(0);
        a.val.push(1.0);
        a.finish_row();
        let mut x = [0.0; 2];
        let err = solve(&mut Solver::new(), &mut a, &[1.0, 0.0], &mut x, &TIGHT).unwrap_err();
        assert_eq!(
            err,
            SolveError::Breakdown {
                iterations: 0,
                residual: 1.0,
                tolerance: 1e-10
            }
        );
        assert!(err
            .to_string()
            .contains("0 iterations, relative residual 1.0e0"));
    }

    #[test]
    fn non_finite_input_is_reported() {
        let mut a = poisson_2d(4);
        let n = a.n_rows();
        let mut solver = Solver::new();
        let mut b = vec![1.0; n];
        b[3] = f64::NAN;
        let mut x = vec![0.0; n];
        assert_eq!(
            solve(&mut solver, &mut a, &b, &mut x, &TIGHT),
            Err(SolveError::NonFinite { iterations: 0 })
        );

        let mut a_nan = a.clone();
        a_nan.val[7] = f64::INFINITY;
        let b = vec![1.0; n];
        let mut x = vec![1.0; n];
        assert!(matches!(
            solve(&mut solver, &mut a_nan, &b, &mut x, &TIGHT),
            Err(SolveError::NonFinite { .. })
        ));
        let msg = SolveError::NonFinite { iterations: 4 }.to_string();
        assert!(msg.contains("non-finite") && msg.contains("4 iterations"));
    }

    #[test]
    fn jacobi_handles_zero_missing_and_repeated_diagonals() {
        // Row 0: diagonal 4 stored as 1 + 3; row 1: explicit zero; row 2: no diagonal.
        let mut a = Csr::new();
        a.col.extend([0, 1, 0]);
        a.val.extend([1.0, 5.0, 3.0]);
        a.finish_row();
        a.col.extend([1, 0]);
        a.val.extend([0.0, 2.0]);
        a.finish_row();
        a.col.push(0);
        a.val.push(7.0);
        a.finish_row();
        let mut jacobi = crate::jacobi::Jacobi::default();
        jacobi.setup(&a);
        assert_eq!(jacobi.diag_inv(), [0.25, 1.0, 1.0]);
    }

    #[test]
    fn workspace_is_reused_without_reallocation() {
        let mut a = poisson_2d(20);
        let mut small = poisson_2d(12);
        let mut solver = Solver::new();
        let (n, n_small) = (a.n_rows(), small.n_rows());
        let mut x = vec![0.0; n];
        solve(&mut solver, &mut a, &vec![1.0; n], &mut x, &TIGHT).unwrap();
        let ptrs = |s: &Solver| {
            let mut p = s.krylov.workspace_ptrs().to_vec();
            p.push(s.jacobi.diag_inv().as_ptr());
            p
        };
        let before = ptrs(&solver);
        // Same size, then a smaller one: no workspace vector moves.
        let mut x = vec![0.0; n];
        solve(&mut solver, &mut a, &vec![2.0; n], &mut x, &TIGHT).unwrap();
        let mut xs = vec![0.0; n_small];
        solve(
            &mut solver,
            &mut small,
            &vec![1.0; n_small],
            &mut xs,
            &TIGHT,
        )
        .unwrap();
        assert_eq!(before, ptrs(&solver));
    }

    #[test]
    fn bit_identical_across_thread_counts() {
        // Large enough (1e4 unknowns) that every reduction and update is split over tasks.
        let mut rng = Lcg(99);
        let spd = poisson_2d(100);
        let nonsym = random_dominant(10_000, 8, &mut rng);
        let b = random_vec(10_000, &mut rng);
        let params = SolverParams {
            rel_tol: 1e-9,
            abs_tol: 0.0,
            max_iters: 2000,
            preconditioner: Preconditioner::Jacobi,
        };
        let run = |a: &Csr, threads: usize| {
            crate::testing::in_pool(threads, || {
                let mut x = vec![0.0; b.len()];
                let info = solve(&mut Solver::new(), &mut a.clone(), &b, &mut x, &params).unwrap();
                let bits: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
                (info.iterations, info.residual.to_bits(), bits)
            })
        };
        for a in [&spd, &nonsym] {
            let one = run(a, 1);
            assert!(one.0 > 1);
            assert_eq!(one, run(a, 2));
            assert_eq!(one, run(a, 3));
        }
    }
}
