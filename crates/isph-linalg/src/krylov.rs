//! Preconditioned BiCGSTAB for a non-symmetric sparse system, for any operator ([`LinOp`]) and
//! preconditioner ([`Precond`]): Jacobi ([`crate::jacobi`]) or an AMG V-cycle ([`crate::amg`]).
//!
//! A solve is two calls: [`BiCgStab::start`] forms the residual of the warm start and says
//! whether it already satisfies the tolerance; only if not does the caller set up its
//! preconditioner (a converged warm start costs no setup) and call [`BiCgStab::finish`], which
//! iterates. [`BiCgStab::solve`] is both for a preconditioner that is ready. Neither reads the
//! preconditioner's setup nor changes the operator: `a` is borrowed immutably.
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
//! The iteration runs on a work team (`crate::team`): its helpers spin between the thirty or so short
//! kernels of an iteration instead of sleeping, which rayon's fork–join made them do (at
//! Δx = 0.01 m the solve ran 1.2× faster on two threads than on one, now 1.6×). Every dot
//! product and norm is [`Team::dot`], in the fixed blocks of [`crate::reduce::dot`] (the same
//! bits); the vector updates are element-wise and the products with `A` are row-owned
//! (`Csr::mul_vec_in`), so the whole solve (iterates, iteration count, residual) is
//! bit-identical at any thread count. The workspace vectors live in [`BiCgStab`] and only grow
//! (`Vec::resize`), so once warmed up at the largest size, `solve` allocates nothing.
//
// Why the loop is written in-house rather than taken from a crate: no sparse-solver crate
// assembles straight onto our neighbour pattern (all want their own matrix type, i.e. a copy
// every step); we need the reduction order fixed (crate::reduce::dot) for bit-identical results
// at any thread count; and we need warm starts from the previous step's pressure and our own
// error type. Measured in the project's dependency study: faer's matrix-free CG was 1.3–1.6×
// slower than this loop on 1 thread and 7–8× slower on 2.

use rayon::prelude::*;

use crate::reduce::dot;
use crate::team::{self, Team};
use crate::{LinOp, Precond};

/// Relative size below which a dot product counts as zero for the breakdown test
/// (`|(a, b)| ≤ BREAKDOWN_EPS ‖a‖ ‖b‖`: smaller than the rounding error of computing it).
const BREAKDOWN_EPS: f64 = f64::EPSILON;

/// Elements handed to one rayon task at least in the vector updates outside the team (work
/// split only: the updates are element-wise, so the result does not depend on it).
const MIN_LEN: usize = 1024;

/// When a solve stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance on the residual: converged when `‖b − A x‖₂ ≤ rel_tol ‖b‖₂` (or the
    /// absolute test below) [-].
    pub rel_tol: f64,
    /// Absolute tolerance on the residual `‖b − A x‖₂`, in the units of `b`; the bar is
    /// `max(rel_tol ‖b‖₂, abs_tol)`. It decides alone when `b = 0`.
    pub abs_tol: f64,
    /// Most BiCGSTAB iterations (two operator products each) before giving up.
    pub max_iters: usize,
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
        "solve did not converge: {iterations} iterations, relative residual {residual:.1e} \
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
        "solve broke down (BiCGSTAB rho or omega vanished, also after a restart): \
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
    #[error("solve produced a non-finite value (NaN or Inf) after {iterations} iterations")]
    NonFinite {
        /// Iterations completed before the non-finite value was detected.
        iterations: usize,
    },
    /// The preconditioner could not be set up.
    #[error("preconditioner: {message}")]
    Preconditioner {
        /// The setup's message.
        message: String,
    },
}

/// What [`BiCgStab::start`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// The warm start (or `x = 0` for `b = 0`) already satisfies the tolerance: `x` is the
    /// answer.
    Converged(SolveInfo),
    /// Iterations are needed: set up the preconditioner and hand this to [`BiCgStab::finish`].
    Iterate(Started),
}

/// The state of a started solve (its residual lives in the [`BiCgStab`] that started it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Started {
    /// The residual bar `max(rel_tol ‖b‖₂, abs_tol)`.
    target: f64,
    /// `‖b‖₂`.
    b_norm: f64,
    /// `‖b − A x₀‖₂`.
    r_norm: f64,
    /// Rows of the system.
    n: usize,
}

/// Preconditioned BiCGSTAB solver with its reusable workspace (see the
/// [module documentation](self) for the algorithm).
///
/// Keep one for the whole run: its vectors grow to the largest system solved and are then
/// reused, so a solve allocates nothing after warm-up.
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
    /// `t = A K⁻¹ s`; free between [`BiCgStab::start`] and [`BiCgStab::finish`]
    /// ([`BiCgStab::setup_scratch`]).
    t: Vec<f64>,
    /// Preconditioned direction `p̂ = K⁻¹ p`.
    phat: Vec<f64>,
    /// Preconditioned half-step residual `ŝ = K⁻¹ s`.
    shat: Vec<f64>,
}

/// `‖a‖₂` through the deterministic [`dot`].
fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Whether the dot product `ab` of vectors with norms `na`, `nb` is zero to rounding.
fn vanishes(ab: f64, na: f64, nb: f64) -> bool {
    ab.abs() <= BREAKDOWN_EPS * na * nb
}

/// `r = b − A x`, row by row on `team`.
pub(crate) fn residual(team: &Team<'_>, a: &impl LinOp, b: &[f64], x: &[f64], r: &mut [f64]) {
    assert_eq!(r.len(), a.n_rows(), "residual: r has the wrong length");
    assert_eq!(b.len(), a.n_rows(), "residual: b has the wrong length");
    team.rows(r, |i, ri| *ri = b[i] - a.row_dot(i, x));
}

impl BiCgStab {
    /// A solver with an empty workspace (it grows on the first solve).
    pub fn new() -> Self {
        Self::default()
    }

    /// A workspace vector of the started system's size that nothing reads between
    /// [`BiCgStab::start`] and [`BiCgStab::finish`]: scratch for the preconditioner setup.
    pub fn setup_scratch(&mut self) -> &mut [f64] {
        &mut self.t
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

    /// Sets `r = b − A x` and the shadow `r̂ = r`; returns `‖r‖₂`.
    fn restart(&mut self, team: &Team<'_>, a: &impl LinOp, b: &[f64], x: &[f64]) -> f64 {
        residual(team, a, b, x, &mut self.r);
        let r = &self.r;
        team.rows(&mut self.r_hat, |i, h| *h = r[i]);
        team.norm(&self.r)
    }

    /// Solves `A x = b`, warm-started from the `x` passed in, with a preconditioner that is
    /// ready for `a`: [`BiCgStab::start`], then [`BiCgStab::finish`].
    ///
    /// # Errors
    /// As [`BiCgStab::start`] and [`BiCgStab::finish`].
    pub fn solve<A: LinOp, P: Precond<A>>(
        &mut self,
        a: &A,
        precond: &mut P,
        b: &[f64],
        x: &mut [f64],
        tol: &Tolerances,
    ) -> Result<SolveInfo, SolveError> {
        match self.start(a, b, x, tol)? {
            Start::Converged(info) => Ok(info),
            Start::Iterate(started) => self.finish(a, precond, b, x, tol, started),
        }
    }

    /// Starts a solve of `A x = b` from the `x` passed in: forms its true residual and says
    /// whether it already satisfies `‖b − A x‖₂ ≤ max(rel_tol ‖b‖₂, abs_tol)` (0 iterations).
    /// If `b = 0`, the answer is `x = 0` (residual 0), unless the initial `x` already satisfies
    /// `‖A x‖₂ ≤ abs_tol`, in which case it is kept.
    ///
    /// # Errors
    /// [`SolveError::NonFinite`] when `b` or the residual is not finite.
    ///
    /// # Panics
    /// If `b` or `x` does not have `a.n_rows()` entries.
    pub fn start(
        &mut self,
        a: &impl LinOp,
        b: &[f64],
        x: &mut [f64],
        tol: &Tolerances,
    ) -> Result<Start, SolveError> {
        let n = a.n_rows();
        assert_eq!(b.len(), n, "BiCgStab: b has the wrong length");
        assert_eq!(x.len(), n, "BiCgStab: x has the wrong length");
        self.resize(n);

        let b_norm = norm(b);
        if !b_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: 0 });
        }
        if b_norm == 0.0 {
            // The solution of A x = 0 (A regular) is x = 0: keep a warm start only if it is
            // already within abs_tol of it in residual.
            team::run(|t| t.rows(&mut self.r, |i, ri| *ri = a.row_dot(i, x)));
            let res = norm(&self.r);
            if res.is_finite() && res <= tol.abs_tol {
                return Ok(Start::Converged(SolveInfo {
                    iterations: 0,
                    residual: res,
                }));
            }
            x.par_iter_mut()
                .with_min_len(MIN_LEN)
                .for_each(|xi| *xi = 0.0);
            return Ok(Start::Converged(SolveInfo {
                iterations: 0,
                residual: 0.0,
            }));
        }

        let target = (tol.rel_tol * b_norm).max(tol.abs_tol);
        let r_norm = team::run(|t| self.restart(t, a, b, x));
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: 0 });
        }
        if r_norm <= target {
            return Ok(Start::Converged(SolveInfo {
                iterations: 0,
                residual: r_norm / b_norm,
            }));
        }
        Ok(Start::Iterate(Started {
            target,
            b_norm,
            r_norm,
            n,
        }))
    }

    /// Iterates a solve that [`BiCgStab::start`] started for the same `a`, `b` and `x`, with
    /// `precond` set up for `a`.
    ///
    /// # Errors
    /// [`SolveError::NotConverged`] after `max_iters` iterations, [`SolveError::Breakdown`] on a
    /// second breakdown (see the module documentation), [`SolveError::NonFinite`] when a NaN or
    /// infinity appears.
    ///
    /// # Panics
    /// If `a`, `b` or `x` is not of the started system's size.
    pub fn finish<A: LinOp, P: Precond<A>>(
        &mut self,
        a: &A,
        precond: &mut P,
        b: &[f64],
        x: &mut [f64],
        tol: &Tolerances,
        started: Started,
    ) -> Result<SolveInfo, SolveError> {
        assert!(
            a.n_rows() == started.n && b.len() == started.n && x.len() == started.n,
            "BiCgStab::finish: not the started system"
        );
        team::run(|t| self.iterate(t, a, precond, b, x, tol, started))
    }

    /// The BiCGSTAB loop of [`BiCgStab::finish`] from the residual `r` of the warm start, every
    /// kernel on `team`.
    #[allow(clippy::too_many_arguments)]
    fn iterate<A: LinOp, P: Precond<A>>(
        &mut self,
        team: &Team<'_>,
        a: &A,
        precond: &mut P,
        b: &[f64],
        x: &mut [f64],
        params: &Tolerances,
        started: Started,
    ) -> Result<SolveInfo, SolveError> {
        let Started {
            target,
            b_norm,
            mut r_norm,
            ..
        } = started;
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
            if let Some(d) = precond.diagonal_inverse() {
                team.rows2(&mut self.p, &mut self.phat, |i, p, ph| {
                    *p = direction(*p, r[i], v[i]);
                    *ph = d[i] * *p;
                });
            } else {
                team.rows(&mut self.p, |i, p| *p = direction(*p, r[i], v[i]));
                precond.apply(team, a, &self.p, &mut self.phat);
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
            let pointwise = precond.diagonal_inverse();
            let [s_s] = if let Some(d) = pointwise {
                team.rows2_sum(&mut self.r, &mut self.shat, |i, r, sh| {
                    *r -= alpha * v[i];
                    *sh = d[i] * *r;
                    [*r * *r]
                })
            } else {
                team.rows_sum(&mut self.r, |i, r| {
                    *r -= alpha * v[i];
                    [*r * *r]
                })
            };
            let pointwise = pointwise.is_some();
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
            if !pointwise {
                // ŝ = K⁻¹ s
                precond.apply(team, a, &self.r, &mut self.shat);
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
        residual(team, a, b, x, &mut self.r);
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
impl BiCgStab {
    /// Where each workspace vector lives (tests that nothing reallocates).
    pub(crate) fn workspace_ptrs(&self) -> [*const f64; 7] {
        [
            self.r.as_ptr(),
            self.r_hat.as_ptr(),
            self.p.as_ptr(),
            self.v.as_ptr(),
            self.t.as_ptr(),
            self.phat.as_ptr(),
            self.shat.as_ptr(),
        ]
    }
}
