//! Preconditioned BiCGSTAB for the (non-symmetric) pressure Poisson matrix: Jacobi, or an AMG
//! V-cycle ([`super::amg`]).
//!
//! # Algorithm
//!
//! BiCGSTAB (H.A. van der Vorst, "Bi-CGSTAB: a fast and smoothly converging variant of Bi-CG for
//! the solution of nonsymmetric linear systems", SIAM J. Sci. Stat. Comput. 13 (1992) 631–644,
//! doi:10.1137/0913035), in its preconditioned form with the preconditioner `K` (`diag(A)`, or one AMG V-cycle)
//! applied on the right (so the residual `r` it iterates on is the true, unpreconditioned
//! `b − A x`). With `ρ₀ = α = ω₀ = 1` and `p₀ = v₀ = 0`:
//!
//! ```text
//! r₀ = b − A x₀,   r̂ = r₀                        (shadow residual, fixed)
//! for i = 1, 2, …
//!     ρᵢ = (r̂, rᵢ₋₁)
//!     β  = (ρᵢ / ρᵢ₋₁) (α / ωᵢ₋₁)
//!     pᵢ = rᵢ₋₁ + β (pᵢ₋₁ − ωᵢ₋₁ vᵢ₋₁)             (p₁ = r₀)
//!     p̂  = K⁻¹ pᵢ
//!     vᵢ = A p̂
//!     α  = ρᵢ / (r̂, vᵢ)
//!     s  = rᵢ₋₁ − α vᵢ                             (BiCG half step; stop if ‖s‖ is small:
//!                                                    xᵢ = xᵢ₋₁ + α p̂)
//!     ŝ  = K⁻¹ s
//!     t  = A ŝ
//!     ωᵢ = (t, s) / (t, t)                         (minimises ‖s − ω t‖₂)
//!     xᵢ = xᵢ₋₁ + α p̂ + ωᵢ ŝ
//!     rᵢ = s − ωᵢ t
//! ```
//!
//! One iteration costs two products with `A`, two with `K⁻¹`, seven reductions and three
//! vector updates; the reductions other than `ρ` are summed in the pass of the product or
//! update that makes their vectors ([`Team::rows_sum`]), and a half step that converges skips
//! `ŝ = K⁻¹ s`. The solve stops when `‖b − A x‖₂ ≤ max(rel_tol ‖b‖₂, abs_tol)`; the recurrence
//! residual `rᵢ` (or `s`) only triggers the test, which is always confirmed on the true residual
//! `b − A x` recomputed from `x` (the two drift apart in finite precision).
//!
//! **Breakdown.** The method breaks down when `ρᵢ = (r̂, rᵢ₋₁)` or `(r̂, vᵢ)` vanishes (the
//! Lanczos part) or when `(t, s)` does (`ωᵢ = 0`: the next `β` divides by it). "Vanishes" means
//! `|(a, b)| ≤ ε ‖a‖₂ ‖b‖₂` with `ε` the f64 machine epsilon: the dot product is then below its
//! own rounding error and its sign is noise. On the first breakdown the iteration restarts from
//! the current `x` with the fresh true residual as both `r` and the new shadow `r̂`; a second
//! breakdown is reported as [`SolveError::Breakdown`]. A residual that the recurrence claims
//! converged but the true residual does not confirm also restarts the iteration that way (it
//! is not a breakdown, so it does not use up the restart).
//!
//! # Determinism and allocation
//!
//! The iteration runs on a [`crate::team`]: its helpers spin between the thirty or so short
//! kernels of an iteration instead of sleeping, which rayon's fork–join made them do (at
//! Δx = 0.01 m the solve ran 1.2× faster on two threads than on one, now 1.6×). Every dot
//! product and norm is [`Team::dot`], in the fixed blocks of [`crate::math::dot`] (the same
//! bits); the vector updates are element-wise and the products with `A` are row-owned
//! ([`Csr::mul_vec_in`]), so the whole solve (iterates, iteration count, residual) is
//! bit-identical at any thread count. The workspace vectors live in [`BiCgStab`] and only grow
//! (`Vec::resize`), so once warmed up at the largest size, `solve` allocates nothing.
//
// Why the loop is written in-house rather than taken from a crate: no sparse-solver crate
// assembles straight onto our neighbour pattern (all want their own matrix type, i.e. a copy
// every step); we need the reduction order fixed (crate::math::dot) for bit-identical results
// at any thread count; and we need warm starts from the previous step's pressure and our own
// error type. Measured in the project's dependency study: faer's matrix-free CG was 1.3–1.6×
// slower than this loop on 1 thread and 7–8× slower on 2.

use rayon::prelude::*;

use super::amg::{AmgPreconditioner, Coarsening};
use super::csr::Csr;
use crate::math::dot;
use crate::team::{self, Team};

/// Elements handed to one rayon task at least in the vector updates (work split only: the
/// updates are element-wise, so the result does not depend on it).
const MIN_LEN: usize = 1024;

/// Relative size below which a dot product counts as zero for the breakdown test
/// (`|(a, b)| ≤ BREAKDOWN_EPS ‖a‖ ‖b‖`: smaller than the rounding error of computing it).
const BREAKDOWN_EPS: f64 = f64::EPSILON;

/// Solver settings (from the case file).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// The preconditioner `K` of the BiCGSTAB solve (the `[solver] preconditioner` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Preconditioner {
    /// `K = diag(A)`: no setup, iterations grow with the resolution.
    Jacobi,
    /// One algebraic-multigrid V-cycle ([`super::amg`]), the hierarchy rebuilt every
    /// `rebuild_interval` solves (`≥ 1`) and whenever the numbering changes.
    Amg {
        /// Solves served by one hierarchy [-].
        rebuild_interval: usize,
        /// Which hierarchy (default: our smoothed aggregation).
        #[serde(default)]
        coarsening: Coarsening,
    },
}

/// Outcome of a converged solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveInfo {
    /// BiCGSTAB iterations taken (`0` when the initial guess already satisfied the tolerance).
    pub iterations: usize,
    /// Final true residual `‖b − A x‖₂ / ‖b‖₂` (relative; absolute `‖A x‖₂` if `b = 0`).
    pub residual: f64,
}

/// Why a solve failed. `x` holds the last iterate (possibly non-finite for
/// [`SolveError::NonFinite`]).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SolveError {
    /// `max_iters` iterations did not bring the residual under the tolerance.
    #[error(
        "PPE solve did not converge: {iterations} iterations, relative residual {residual:.1e} \
         (tolerance {tolerance:.1e})"
    )]
    NotConverged {
        /// Iterations taken (`max_iters`).
        iterations: usize,
        /// True relative residual `‖b − A x‖₂ / ‖b‖₂` of the returned `x`.
        residual: f64,
        /// The relative residual that was asked for, `max(rel_tol, abs_tol / ‖b‖₂)`.
        tolerance: f64,
    },
    /// BiCGSTAB broke down (`ρ`, `(r̂, v)` or `ω` vanished) twice: once, then again after a
    /// restart with a new shadow residual.
    #[error(
        "PPE solve broke down (BiCGSTAB rho or omega vanished, also after a restart): \
         {iterations} iterations, relative residual {residual:.1e} (tolerance {tolerance:.1e})"
    )]
    Breakdown {
        /// Iterations taken before the second breakdown.
        iterations: usize,
        /// True relative residual `‖b − A x‖₂ / ‖b‖₂` of the returned `x`.
        residual: f64,
        /// The relative residual that was asked for, `max(rel_tol, abs_tol / ‖b‖₂)`.
        tolerance: f64,
    },
    /// A NaN or infinity appeared (in `A`, `b`, the initial `x`, or the iteration).
    #[error("PPE solve produced a non-finite value (NaN or Inf) after {iterations} iterations")]
    NonFinite {
        /// Iterations completed before the non-finite value was detected.
        iterations: usize,
    },
    /// The AMG hierarchy could not be built.
    #[error("PPE preconditioner: {message}")]
    Preconditioner {
        /// The setup's message.
        message: String,
    },
}

/// Preconditioned BiCGSTAB solver with its reusable workspace (see the
/// [module documentation](self) for the algorithm).
///
/// Keep one for the whole run: its vectors grow to the largest system solved and are then
/// reused, so [`BiCgStab::solve`] allocates nothing after warm-up.
#[derive(Debug, Default)]
pub struct BiCgStab {
    /// Residual `r` (recurrence, replaced by the true `b − A x` at restarts); between the half
    /// step and the end of an iteration it holds `s = r − α v` (no vector of its own).
    r: Vec<f64>,
    /// Shadow residual `r̂`.
    r_hat: Vec<f64>,
    /// Search direction `p`.
    p: Vec<f64>,
    /// `v = A K⁻¹ p`.
    v: Vec<f64>,
    /// `t = A K⁻¹ s`.
    t: Vec<f64>,
    /// Preconditioned direction `p̂ = K⁻¹ p`.
    phat: Vec<f64>,
    /// Preconditioned half-step residual `ŝ = K⁻¹ s`.
    shat: Vec<f64>,
    /// Jacobi preconditioner `K⁻¹ = 1 / a_ii` (`1` where `a_ii` is zero or missing); empty while
    /// the AMG one is in use.
    diag_inv: Vec<f64>,
    /// The AMG hierarchy, when [`Preconditioner::Amg`] is selected.
    amg: AmgPreconditioner,
}

/// What [`BiCgStab::iterate`] aims at: the residual bar, `‖b‖₂`, and whether `K` is the AMG.
#[derive(Clone, Copy)]
struct Bar {
    target: f64,
    b_norm: f64,
    amg: bool,
}

/// `‖a‖₂` through the deterministic [`dot`].
fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Whether the dot product `ab` of vectors with norms `na`, `nb` is zero to rounding.
fn vanishes(ab: f64, na: f64, nb: f64) -> bool {
    ab.abs() <= BREAKDOWN_EPS * na * nb
}

impl BiCgStab {
    /// A solver with an empty workspace (it grows on the first [`BiCgStab::solve`]).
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

    /// Sizes the Krylov vectors to `n` (allocates only when `n` exceeds the capacity).
    fn resize(&mut self, n: usize) {
        for w in [
            &mut self.r,
            &mut self.r_hat,
            &mut self.p,
            &mut self.v,
            &mut self.t,
            &mut self.phat,
            &mut self.shat,
        ] {
            w.resize(n, 0.0);
        }
    }

    /// Fills `diag_inv` with `1 / a_ii`, or `1` where the diagonal is zero or missing.
    fn jacobi(&mut self, a: &Csr) {
        self.diag_inv.resize(a.n_rows(), 0.0);
        self.diag_inv
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .enumerate()
            .for_each(|(i, d)| {
                let a_ii = a.diagonal(i);
                *d = if a_ii == 0.0 { 1.0 } else { 1.0 / a_ii };
            });
    }

    /// Sets `r = b − A x` and the shadow `r̂ = r`; returns `‖r‖₂`.
    fn restart(&mut self, team: &Team, a: &Csr, b: &[f64], x: &[f64]) -> f64 {
        a.residual_in(team, b, x, &mut self.r);
        let r = &self.r;
        team.rows(&mut self.r_hat, |i, h| *h = r[i]);
        team.norm(&self.r)
    }

    /// Solves `A x = b`, warm-started from the `x` passed in.
    ///
    /// Converged when the true residual satisfies `‖b − A x‖₂ ≤ max(rel_tol ‖b‖₂, abs_tol)`.
    /// Returns at once (0 iterations) if the initial `x` already does. If `b = 0`, the answer is
    /// `x = 0` (residual 0), unless the initial `x` already satisfies `‖A x‖₂ ≤ abs_tol`, in which
    /// case it is kept. On error, `x` holds the last iterate.
    ///
    /// # Errors
    /// [`SolveError::NotConverged`] after `max_iters` iterations, [`SolveError::Breakdown`] on a
    /// second breakdown (see the module documentation), [`SolveError::NonFinite`] when a NaN or
    /// infinity appears.
    ///
    /// The AMG preconditioner reorders the entries within each of `a`'s rows for its smoother
    /// ([`AmgPreconditioner::prepare`]); the matrix stays the same.
    ///
    /// # Panics
    /// If `b` or `x` does not have `a.n_rows()` entries, or a column index is `≥ a.n_rows()`.
    pub fn solve(
        &mut self,
        a: &mut Csr,
        b: &[f64],
        x: &mut [f64],
        params: &SolverParams,
    ) -> Result<SolveInfo, SolveError> {
        let n = a.n_rows();
        assert_eq!(b.len(), n, "BiCgStab::solve: b has the wrong length");
        assert_eq!(x.len(), n, "BiCgStab::solve: x has the wrong length");
        self.resize(n);

        let b_norm = norm(b);
        if !b_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: 0 });
        }
        if b_norm == 0.0 {
            // The solution of A x = 0 (A regular) is x = 0: keep a warm start only if it is
            // already within abs_tol of it in residual.
            a.mul_vec(x, &mut self.r);
            let res = norm(&self.r);
            if res.is_finite() && res <= params.abs_tol {
                return Ok(SolveInfo {
                    iterations: 0,
                    residual: res,
                });
            }
            x.par_iter_mut()
                .with_min_len(MIN_LEN)
                .for_each(|xi| *xi = 0.0);
            return Ok(SolveInfo {
                iterations: 0,
                residual: 0.0,
            });
        }

        let target = (params.rel_tol * b_norm).max(params.abs_tol);
        let r_norm = team::run(|t| self.restart(t, a, b, x));
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: 0 });
        }
        if r_norm <= target {
            return Ok(SolveInfo {
                iterations: 0,
                residual: r_norm / b_norm,
            });
        }
        let amg = match params.preconditioner {
            Preconditioner::Jacobi => {
                self.jacobi(a);
                false
            }
            Preconditioner::Amg {
                rebuild_interval,
                coarsening,
            } => {
                self.amg
                    .prepare(a, rebuild_interval, coarsening, &mut self.t)
                    .map_err(|message| SolveError::Preconditioner { message })?;
                true
            }
        };
        let a = &*a;
        let bar = Bar {
            target,
            b_norm,
            amg,
        };
        team::run(|t| self.iterate(t, a, b, x, params, bar, r_norm))
    }

    /// The BiCGSTAB loop of [`BiCgStab::solve`] from the residual `r` of the warm start
    /// (`‖r‖₂ = r_norm`), every kernel on `team`.
    #[allow(clippy::too_many_arguments)]
    fn iterate(
        &mut self,
        team: &Team,
        a: &Csr,
        b: &[f64],
        x: &mut [f64],
        params: &SolverParams,
        bar: Bar,
        mut r_norm: f64,
    ) -> Result<SolveInfo, SolveError> {
        let Bar {
            target,
            b_norm,
            amg,
        } = bar;
        let tolerance = target / b_norm;
        let converged = |iterations: usize, r_norm: f64| SolveInfo {
            iterations,
            residual: r_norm / b_norm,
        };

        let mut r_hat_norm = r_norm;
        let mut restarted = false; // the one breakdown restart has been used
        let mut first = true; // next iteration starts a fresh Krylov space (p = r)
        let (mut rho_prev, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        let mut it = 0;

        // Restart after a breakdown: from the current x, with the true residual as new shadow;
        // a second one is fatal. Evaluates to the new ‖r‖, or returns from `solve`.
        macro_rules! breakdown {
            () => {{
                r_norm = self.restart(team, a, b, x);
                if !r_norm.is_finite() {
                    return Err(SolveError::NonFinite { iterations: it });
                }
                if r_norm <= target {
                    return Ok(converged(it, r_norm));
                }
                if restarted {
                    return Err(SolveError::Breakdown {
                        iterations: it,
                        residual: r_norm / b_norm,
                        tolerance,
                    });
                }
                restarted = true;
                r_hat_norm = r_norm;
                first = true;
                continue;
            }};
        }

        // The recurrence says converged: confirm on the true residual, else carry on from it
        // with a fresh shadow (residual replacement; does not count as a breakdown).
        macro_rules! check_true_residual {
            () => {{
                r_norm = self.restart(team, a, b, x);
                if !r_norm.is_finite() {
                    return Err(SolveError::NonFinite { iterations: it });
                }
                if r_norm <= target {
                    return Ok(converged(it, r_norm));
                }
                r_hat_norm = r_norm;
                first = true;
                continue;
            }};
        }

        while it < params.max_iters {
            // ρᵢ = (r̂, rᵢ₋₁)
            let rho = team.dot(&self.r_hat, &self.r);
            if !rho.is_finite() {
                return Err(SolveError::NonFinite { iterations: it });
            }
            if vanishes(rho, r_hat_norm, r_norm) {
                breakdown!();
            }

            // pᵢ = rᵢ₋₁ + β (pᵢ₋₁ − ωᵢ₋₁ vᵢ₋₁), p̂ = K⁻¹ pᵢ (p₁ = r₀ after a (re)start).
            let (beta, omega_prev) = if first {
                (0.0, 0.0)
            } else {
                ((rho / rho_prev) * (alpha / omega), omega)
            };
            let fresh = first;
            // On a fresh start p and v hold stale data: never read them.
            let direction = |p: f64, r: f64, v: f64| {
                if fresh {
                    r
                } else {
                    r + beta * (p - omega_prev * v)
                }
            };
            let (r, v) = (&self.r, &self.v);
            if amg {
                team.rows(&mut self.p, |i, p| *p = direction(*p, r[i], v[i]));
                self.amg.apply(team, a, &self.p, &mut self.phat);
            } else {
                let d = &self.diag_inv;
                team.rows2(&mut self.p, &mut self.phat, |i, p, ph| {
                    *p = direction(*p, r[i], v[i]);
                    *ph = d[i] * *p;
                });
            }
            first = false;
            rho_prev = rho;

            // vᵢ = A p̂, α = ρᵢ / (r̂, vᵢ); both sums in the product's pass.
            let (phat, r_hat) = (&self.phat, &self.r_hat);
            let [r_hat_v, v_v] = team.rows_sum(&mut self.v, |i, v| {
                *v = a.row_dot(i, phat);
                [r_hat[i] * *v, *v * *v]
            });
            let v_norm = v_v.sqrt();
            if !(r_hat_v.is_finite() && v_norm.is_finite()) {
                return Err(SolveError::NonFinite { iterations: it });
            }
            if vanishes(r_hat_v, r_hat_norm, v_norm) {
                breakdown!();
            }
            alpha = rho / r_hat_v;

            // s = rᵢ₋₁ − α vᵢ (into r) and ‖s‖ in one pass (Jacobi: ŝ = K⁻¹ s too)
            let v = &self.v;
            let [s_s] = if amg {
                team.rows_sum(&mut self.r, |i, r| {
                    *r -= alpha * v[i];
                    [*r * *r]
                })
            } else {
                let d = &self.diag_inv;
                team.rows2_sum(&mut self.r, &mut self.shat, |i, r, sh| {
                    *r -= alpha * v[i];
                    *sh = d[i] * *r;
                    [*r * *r]
                })
            };
            it += 1;
            let s_norm = s_s.sqrt();
            if !s_norm.is_finite() {
                return Err(SolveError::NonFinite { iterations: it });
            }
            if s_norm <= target {
                // Converged at the half step: xᵢ = xᵢ₋₁ + α p̂ (and no ŝ needed).
                let phat = &self.phat;
                team.rows(x, |i, x| *x += alpha * phat[i]);
                check_true_residual!();
            }
            if amg {
                // ŝ = K⁻¹ s
                self.amg.apply(team, a, &self.r, &mut self.shat);
            }

            // t = A ŝ, ωᵢ = (t, s) / (t, t); both sums in the product's pass.
            let (shat, s) = (&self.shat, &self.r);
            let [tt, ts] = team.rows_sum(&mut self.t, |i, t| {
                *t = a.row_dot(i, shat);
                [*t * *t, *t * s[i]]
            });
            if !(tt.is_finite() && ts.is_finite()) {
                return Err(SolveError::NonFinite { iterations: it });
            }
            if tt == 0.0 || vanishes(ts, tt.sqrt(), s_norm) {
                // ω ≈ 0: keep the BiCG half step xᵢ = xᵢ₋₁ + α p̂, then restart.
                let phat = &self.phat;
                team.rows(x, |i, x| *x += alpha * phat[i]);
                breakdown!();
            }
            omega = ts / tt;

            // xᵢ = xᵢ₋₁ + α p̂ + ωᵢ ŝ, rᵢ = s − ωᵢ t
            let (phat, shat, t) = (&self.phat, &self.shat, &self.t);
            let [r_r] = team.rows2_sum(x, &mut self.r, |i, x, r| {
                *x += alpha * phat[i] + omega * shat[i];
                *r -= omega * t[i];
                [*r * *r]
            });
            r_norm = r_r.sqrt();
            if !r_norm.is_finite() {
                return Err(SolveError::NonFinite { iterations: it });
            }
            if r_norm <= target {
                check_true_residual!();
            }
        }

        // Out of iterations: report the true residual (it may even pass, if the recurrence
        // residual had drifted above it).
        a.residual_in(team, b, x, &mut self.r);
        let r_norm = team.norm(&self.r);
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: it });
        }
        if r_norm <= target {
            return Ok(converged(it, r_norm));
        }
        Err(SolveError::NotConverged {
            iterations: it,
            residual: r_norm / b_norm,
            tolerance,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::math::testing::Lcg;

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
        let info = BiCgStab::new().solve(&mut a, &b, &mut x, &params).unwrap();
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
        let info = BiCgStab::new().solve(&mut a, &b, &mut x, &TIGHT).unwrap();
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
        let info = BiCgStab::new().solve(&mut a, &b, &mut x, &params).unwrap();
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
        let info = BiCgStab::new().solve(&mut a, &b, &mut x, &TIGHT).unwrap();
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
        let info = BiCgStab::new().solve(&mut a, &b, &mut x, &params).unwrap();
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
        let mut solver = BiCgStab::new();
        let mut x = vec![0.0; n];
        let cold = solver.solve(&mut a, &b, &mut x, &TIGHT).unwrap();
        // Perturb the right-hand side by 1e-6 relative: the previous answer is a close guess.
        let b2: Vec<f64> = b.iter().map(|v| v * (1.0 + 1e-6)).collect();
        let warm = solver.solve(&mut a, &b2, &mut x, &TIGHT).unwrap();
        assert!(warm.iterations < cold.iterations, "{warm:?} vs {cold:?}");
    }

    #[test]
    fn zero_rhs_gives_zero_solution() {
        let mut a = poisson_2d(5);
        let n = a.n_rows();
        let mut solver = BiCgStab::new();
        let mut x = vec![1.0; n];
        let info = solver.solve(&mut a, &vec![0.0; n], &mut x, &TIGHT).unwrap();
        assert_eq!(info.iterations, 0);
        assert_eq!(info.residual, 0.0);
        assert!(x.iter().all(|&v| v == 0.0));

        // A warm start within abs_tol (‖A x‖₂ = 1e-9 · ‖A·1‖₂ ≈ 2.4e-8 < 1e-6) is kept.
        let params = SolverParams {
            abs_tol: 1e-6,
            ..TIGHT
        };
        let mut x = vec![1e-9; n];
        let info = solver
            .solve(&mut a, &vec![0.0; n], &mut x, &params)
            .unwrap();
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
        let err = BiCgStab::new()
            .solve(&mut a, &b, &mut x, &params)
            .unwrap_err();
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
            msg.starts_with("PPE solve did not converge: 3 iterations, relative residual ")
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
        let err = BiCgStab::new()
            .solve(&mut a, &[1.0, 0.0], &mut x, &TIGHT)
            .unwrap_err();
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
        let mut solver = BiCgStab::new();
        let mut b = vec![1.0; n];
        b[3] = f64::NAN;
        let mut x = vec![0.0; n];
        assert_eq!(
            solver.solve(&mut a, &b, &mut x, &TIGHT),
            Err(SolveError::NonFinite { iterations: 0 })
        );

        let mut a_nan = a.clone();
        a_nan.val[7] = f64::INFINITY;
        let b = vec![1.0; n];
        let mut x = vec![1.0; n];
        assert!(matches!(
            solver.solve(&mut a_nan, &b, &mut x, &TIGHT),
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
        let mut s = BiCgStab::new();
        s.resize(3);
        s.jacobi(&a);
        assert_eq!(s.diag_inv, [0.25, 1.0, 1.0]);
    }

    #[test]
    fn workspace_is_reused_without_reallocation() {
        let mut a = poisson_2d(20);
        let mut small = poisson_2d(12);
        let mut solver = BiCgStab::new();
        let (n, n_small) = (a.n_rows(), small.n_rows());
        let mut x = vec![0.0; n];
        solver.solve(&mut a, &vec![1.0; n], &mut x, &TIGHT).unwrap();
        let ptrs = |s: &BiCgStab| {
            [
                s.r.as_ptr(),
                s.r_hat.as_ptr(),
                s.p.as_ptr(),
                s.v.as_ptr(),
                s.t.as_ptr(),
                s.phat.as_ptr(),
                s.shat.as_ptr(),
                s.diag_inv.as_ptr(),
            ]
        };
        let before = ptrs(&solver);
        // Same size, then a smaller one: no workspace vector moves.
        let mut x = vec![0.0; n];
        solver.solve(&mut a, &vec![2.0; n], &mut x, &TIGHT).unwrap();
        let mut xs = vec![0.0; n_small];
        solver
            .solve(&mut small, &vec![1.0; n_small], &mut xs, &TIGHT)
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
            crate::math::testing::in_pool(threads, || {
                let mut x = vec![0.0; b.len()];
                let info = BiCgStab::new()
                    .solve(&mut a.clone(), &b, &mut x, &params)
                    .unwrap();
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
