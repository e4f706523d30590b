//! The Jacobi preconditioner `K = diag(A)`.

use rayon::prelude::*;

use crate::csr::Csr;
use crate::team::Team;
use crate::{LinOp, Precond};

/// Elements handed to one rayon task at least (work split only: the result is element-wise).
const MIN_LEN: usize = 1024;

/// `K⁻¹ = diag(1 / a_ii)`, with `1` where `a_ii` is zero or missing (such a row is left
/// unscaled rather than divided by zero). No setup beyond the diagonal: iterations grow with
/// the resolution.
#[derive(Debug, Default)]
pub struct Jacobi {
    diag_inv: Vec<f64>,
}

impl Jacobi {
    /// Takes the diagonal of `a` (allocates only when `a` has more rows than any before).
    pub fn setup(&mut self, a: &Csr) {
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

    /// `1 / a_ii` of the last setup, by row.
    pub fn diag_inv(&self) -> &[f64] {
        &self.diag_inv
    }
}

impl<A: LinOp> Precond<A> for Jacobi {
    fn apply(&mut self, team: &Team<'_>, _a: &A, r: &[f64], z: &mut [f64]) {
        let d = &self.diag_inv;
        team.rows(z, |i, z| *z = d[i] * r[i]);
    }

    fn diagonal_inverse(&self) -> Option<&[f64]> {
        Some(&self.diag_inv)
    }
}
