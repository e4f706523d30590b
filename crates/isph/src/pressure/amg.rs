//! Algebraic-multigrid preconditioning of the PPE solve, with the hierarchy kept over several
//! steps.
//!
//! The hierarchy comes from `algebra_linear`'s AMG (a pure-Rust port of AMGCL, Demidov 2020,
//! doi:10.1016/j.simpa.2020.100037): Ruge–Stüben coarsening (classical C/F splitting with direct
//! interpolation; Ruge & Stüben 1987, in *Multigrid Methods*, SIAM, 73–130) and Galerkin coarse
//! operators `A_c = R A P`, `R = Pᵀ`, smoothed by one forward Gauss–Seidel sweep before and one
//! backward sweep after the coarse correction, with a dense LU on the coarsest level. One
//! V-cycle `z = M⁻¹ r` is the preconditioner of BiCGSTAB (applied on the right, as the Jacobi
//! one is).
//!
//! **Reuse.** The setup (coarsening and Galerkin products) costs about as much as a solve, while
//! the PPE changes little from one step to the next as long as every index stays the same
//! particle. The hierarchy of an earlier matrix is therefore kept as the preconditioner of later
//! ones for `rebuild_interval` solves, and rebuilt sooner when the system size changes or the
//! caller says the numbering changed ([`AmgPreconditioner::invalidate`], after a fluid re-order
//! or a removal). A stale hierarchy only costs iterations, never accuracy: BiCGSTAB still stops
//! on the true residual of the current matrix.
//!
//! **Allocation.** A setup allocates (the crate copies the matrix into its own levels), and so
//! does each V-cycle, once: the crate's finiteness check at its end collects a flag per chunk
//! into a `Vec` (measured by `tests/no_alloc.rs`). Our own buffers here are reused.

use algebra_linear::sparse::amgcl::{amg_setup, Amg, AmgParams, Parallelism};

use super::csr::Csr;

/// The AMG preconditioner state: the hierarchy and the buffers used to hand the matrix over.
#[derive(Debug, Default)]
pub struct AmgPreconditioner {
    hierarchy: Option<Amg>,
    /// Rows of the matrix the hierarchy was built from.
    size: usize,
    /// Solves since the last setup.
    age: usize,
    /// Setups so far (for reports).
    setups: usize,
    row_ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    /// One row's `(column, value)` pairs, sorted and merged.
    row: Vec<(u32, f64)>,
}

impl AmgPreconditioner {
    /// Drops the hierarchy: the next [`AmgPreconditioner::prepare`] builds a new one (call it when
    /// the particle numbering changes).
    pub fn invalidate(&mut self) {
        self.hierarchy = None;
    }

    /// Hierarchy setups so far.
    pub fn setups(&self) -> usize {
        self.setups
    }

    /// Makes the hierarchy ready for a solve with `a`: rebuilt from `a` if there is none, if its
    /// size differs from `a`'s, or if it has served `rebuild_interval` solves (`≥ 1`).
    ///
    /// # Errors
    /// The crate's message when the setup fails (e.g. a non-finite entry).
    pub fn prepare(&mut self, a: &Csr, rebuild_interval: usize) -> Result<(), String> {
        let n = a.n_rows();
        let stale =
            self.hierarchy.is_none() || self.size != n || self.age >= rebuild_interval.max(1);
        if stale {
            self.copy_merged(a);
            let params = AmgParams {
                parallelism: Parallelism::new(1),
                ..AmgParams::default()
            };
            self.hierarchy = None;
            let hierarchy = amg_setup(&self.row_ptr, &self.col, &self.val, Some(params))
                .map_err(|e| format!("AMG setup failed: {e}"))?;
            self.hierarchy = Some(hierarchy);
            self.size = n;
            self.age = 0;
            self.setups += 1;
        }
        self.age += 1;
        Ok(())
    }

    /// `z = M⁻¹ r`: one V-cycle from `z = 0`.
    ///
    /// # Panics
    /// If [`AmgPreconditioner::prepare`] has not succeeded, or the lengths differ from its size.
    pub fn apply(&mut self, r: &[f64], z: &mut [f64]) {
        self.hierarchy
            .as_mut()
            .expect("AMG prepared before use")
            .apply(r, z)
            .expect("AMG V-cycle on a prepared hierarchy");
    }

    /// Copies `a` into the crate's CSR form: columns sorted and repeated entries merged within
    /// each row (our assembly pushes one entry per pair; the crate's coarsening expects one per
    /// column).
    fn copy_merged(&mut self, a: &Csr) {
        self.row_ptr.clear();
        self.col.clear();
        self.val.clear();
        self.row_ptr.push(0);
        for i in 0..a.n_rows() {
            let (cols, vals) = a.row(i);
            self.row.clear();
            self.row
                .extend(cols.iter().copied().zip(vals.iter().copied()));
            self.row.sort_unstable_by_key(|e| e.0);
            let mut last = None;
            for &(c, v) in &self.row {
                if last == Some(c) {
                    *self
                        .val
                        .last_mut()
                        .expect("a value was pushed for this column") += v;
                } else {
                    self.col.push(c as usize);
                    self.val.push(v);
                    last = Some(c);
                }
            }
            self.row_ptr.push(self.col.len());
        }
    }
}
