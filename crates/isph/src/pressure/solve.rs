//! The PPE solver: the case file's `[solver]` settings and the solver of `isph-linalg`
//! (BiCGSTAB with the Jacobi or AMG preconditioner) that the step runs with them.

pub use isph_linalg::krylov::{SolveError, SolveInfo};
pub use isph_linalg::solver::{Preconditioner, Solved, Solver, SolverParams};
