//! Algebraic-multigrid preconditioning, with the hierarchy kept over several solves (isph's
//! docs/theory.md §6.5).
//!
//! Two hierarchies, selected by [`Coarsening`]: our smoothed aggregation
//! ([`hierarchy::SmoothedAggregation`]: parallel, allocation-free, the default) and the classical
//! Ruge–Stüben AMG of `algebra_linear` ([`ruge_stuben::RugeStuben`]: serial). One V-cycle
//! `z = M⁻¹ r` is the preconditioner of BiCGSTAB (applied on the right, as the Jacobi one is).
//!
//! **Reuse.** The setup costs about as much as a solve, while the PPE changes little from one
//! step to the next as long as every index stays the same particle. The hierarchy of an earlier
//! matrix is therefore kept as the preconditioner of later ones for `rebuild_interval` solves,
//! and rebuilt sooner when the system size changes or the caller says the numbering changed
//! ([`AmgPreconditioner::invalidate`], after a fluid re-order or a removal). A stale hierarchy
//! only costs iterations, never accuracy: BiCGSTAB still stops on the true residual of the
//! current matrix.

pub(crate) mod aggregation;
pub(crate) mod dense;
pub(crate) mod galerkin;
pub(crate) mod hierarchy;
pub(crate) mod ruge_stuben;
pub(crate) mod smoother;

use crate::csr::Csr;
use crate::team::Team;
use crate::{LinOp, Precond};
use hierarchy::SmoothedAggregation;
use ruge_stuben::RugeStuben;

/// Which AMG hierarchy preconditions the solve (the `coarsening` key of
/// `[solver] preconditioner.amg`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Coarsening {
    /// Our smoothed aggregation (Vaněk, Mandel & Brezina 1996) with a parallel hybrid
    /// Gauss–Seidel smoother ([`hierarchy`]).
    #[default]
    SmoothedAggregation,
    /// Classical Ruge–Stüben AMG from `algebra_linear` with serial Gauss–Seidel ([`ruge_stuben`]).
    RugeStuben,
}

/// The AMG preconditioner state: the hierarchy in use and its age.
#[derive(Debug, Default)]
pub struct AmgPreconditioner {
    aggregation: SmoothedAggregation,
    ruge_stuben: RugeStuben,
    /// The hierarchy that is built, if any.
    built: Option<Coarsening>,
    /// Rows of the matrix the hierarchy was built from.
    size: usize,
    /// Solves since the last setup.
    age: usize,
    /// Setups so far (for reports).
    setups: usize,
}

impl AmgPreconditioner {
    /// Drops the hierarchy: the next [`AmgPreconditioner::prepare`] builds a new one (call it when
    /// the particle numbering changes).
    pub fn invalidate(&mut self) {
        self.built = None;
    }

    /// Hierarchy setups so far.
    pub fn setups(&self) -> usize {
        self.setups
    }

    /// Rows and stored entries of each level of our smoothed-aggregation hierarchy, finest
    /// (`a`, the matrix of the solves) first; `None` while none is built or the Ruge–Stüben one
    /// is in use. For reports (`isph bench`).
    pub fn shape(&self, a: &Csr) -> Option<Vec<(usize, usize)>> {
        (self.built == Some(Coarsening::SmoothedAggregation) && self.size == a.n_rows())
            .then(|| self.aggregation.shape(a))
    }

    /// Makes the `coarsening` hierarchy ready for solves with `a`, which it takes: rebuilt from
    /// `a` if there is none (or one of the other kind), if its size differs from `a`'s, or if it
    /// has served `rebuild_interval` solves (`≥ 1`). Returns `a` as the finest level of the
    /// hierarchy holds it ([`Prepared`]): the same operator, each row's entries in the order
    /// our smoother reads them ([`smoother::Blocks`]). `work` (at least `a`'s rows) is scratch
    /// for the setup.
    ///
    /// # Errors
    /// `a` back, unchanged, with the setup's message when it fails (only the Ruge–Stüben crate
    /// reports failures).
    pub fn prepare(
        &mut self,
        mut a: Csr,
        rebuild_interval: usize,
        coarsening: Coarsening,
        work: &mut [f64],
    ) -> Result<Prepared, (Csr, String)> {
        let n = a.n_rows();
        let stale =
            self.built != Some(coarsening) || self.size != n || self.age >= rebuild_interval.max(1);
        if stale {
            self.built = None;
            match coarsening {
                Coarsening::SmoothedAggregation => self.aggregation.setup(&mut a, work),
                Coarsening::RugeStuben => {
                    if let Err(message) = self.ruge_stuben.setup(&a) {
                        return Err((a, message));
                    }
                }
            }
            self.built = Some(coarsening);
            self.size = n;
            self.age = 0;
            self.setups += 1;
        } else if coarsening == Coarsening::SmoothedAggregation {
            self.aggregation.refresh(&mut a);
        }
        self.age += 1;
        Ok(Prepared(a))
    }
}

/// A matrix as the finest level of an [`AmgPreconditioner`] holds it, made by
/// [`AmgPreconditioner::prepare`]: the operator it was given, with each row's entries in the
/// smoother's order. The V-cycle applies only to the operator it was prepared with.
#[derive(Debug)]
pub struct Prepared(Csr);

impl Prepared {
    /// The matrix (its rows in the smoother's order).
    pub fn matrix(&self) -> &Csr {
        &self.0
    }

    /// The matrix back, for the caller to refill (its buffers are kept).
    pub fn into_matrix(self) -> Csr {
        self.0
    }
}

impl LinOp for Prepared {
    fn n_rows(&self) -> usize {
        self.0.n_rows()
    }

    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        self.0.row_dot(i, x)
    }
}

impl Precond<Prepared> for AmgPreconditioner {
    /// `z = M⁻¹ r`: one V-cycle from `z = 0`.
    ///
    /// # Panics
    /// If [`AmgPreconditioner::prepare`] has not succeeded for a matrix of `a`'s size.
    fn apply(&mut self, team: &Team<'_>, a: &Prepared, r: &[f64], z: &mut [f64]) {
        match self.built.expect("AMG prepared before use") {
            Coarsening::SmoothedAggregation => self.aggregation.apply(team, &a.0, r, z),
            Coarsening::RugeStuben => self.ruge_stuben.apply(r, z),
        }
    }
}
