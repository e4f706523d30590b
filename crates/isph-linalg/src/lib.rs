//! isph-linalg: the sparse linear algebra of isph.
//!
//! - [`csr::Csr`]: compressed-sparse-row storage with repeated entries allowed, refilled in
//!   place every step;
//! - [`LinOp`] and [`Precond`]: the operator and preconditioner seams of the Krylov solver
//!   (in the manner of faer's `LinOp`/`Precond`); a distributed operator plugs in here;
//! - [`krylov::BiCgStab`]: right-preconditioned BiCGSTAB, its setup ([`krylov::BiCgStab::start`])
//!   apart from its iteration ([`krylov::BiCgStab::finish`]);
//! - [`jacobi::Jacobi`] and [`amg::AmgPreconditioner`] (our smoothed aggregation, or the
//!   Ruge–Stüben AMG of `algebra_linear`);
//! - [`solver::Solver`]: the three put together as a case file selects them
//!   ([`solver::SolverParams`]);
//! - [`reduce`]: the fixed-block parallel reductions that make every result bit-identical at any
//!   thread count.
//!
//! The parallel kernels of a solve run on a spinning work team, private to this crate; its
//! leader handle [`Team`] is what [`Precond::apply`] receives.
#![warn(missing_docs)]

pub mod amg;
pub mod csr;
pub mod jacobi;
pub mod krylov;
pub mod reduce;
pub mod solver;
mod team;
pub mod testing;

pub use team::Team;

/// A square linear operator `A`, applied one row at a time.
///
/// `row_dot(i, x)` must depend on row `i` and `x` alone and sum in a fixed order: the solver
/// computes each row of a product on whichever thread owns it, and relies on this for results
/// that are bit-identical at any thread count.
pub trait LinOp: Sync {
    /// Rows (and columns) of `A`.
    fn n_rows(&self) -> usize;
    /// `(A x)_i`.
    fn row_dot(&self, i: usize, x: &[f64]) -> f64;
}

/// A preconditioner `K ≈ A` for the operator type `A`, applied as `z = K⁻¹ r`. Each
/// preconditioner type has its own setup, run by the caller before the iteration
/// ([`krylov::BiCgStab::finish`]); applying it never changes the operator.
pub trait Precond<A: LinOp + ?Sized>: Send {
    /// `z = K⁻¹ r` for the operator `a` being solved, its parallel loops on `team`.
    fn apply(&mut self, team: &Team<'_>, a: &A, r: &[f64], z: &mut [f64]);

    /// `Some(d)` when `K⁻¹ = diag(d)`: BiCGSTAB then applies it inside its own vector updates
    /// (the same values as [`Precond::apply`], one pass over the vectors fewer).
    fn diagonal_inverse(&self) -> Option<&[f64]> {
        None
    }
}
