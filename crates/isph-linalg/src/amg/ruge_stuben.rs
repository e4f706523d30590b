//! The Ruge–Stüben alternative: the hierarchy of `algebra_linear`'s AMG (a pure-Rust port of
//! AMGCL, Demidov 2020, doi:10.1016/j.simpa.2020.100037): classical C/F splitting with direct
//! interpolation (Ruge & Stüben 1987, in *Multigrid Methods*, SIAM, 73–130), Galerkin coarse
//! operators `A_c = R A P`, `R = Pᵀ`, one forward Gauss–Seidel sweep before and one backward sweep
//! after the coarse correction, dense LU on the coarsest level.
//!
//! Its smoother is serial, and the crate allocates in every setup (it copies the matrix into its
//! own levels) and in every V-cycle (its finiteness check collects a flag per chunk into a `Vec`;
//! measured by `tests/no_alloc.rs`); the hierarchy is stale in all of its levels, the finest
//! included, until the next setup.

use algebra_linear::sparse::amgcl::{amg_setup, Amg, AmgParams, Parallelism};

use crate::csr::Csr;

/// The crate's hierarchy and the buffers used to hand the matrix over.
#[derive(Debug, Default)]
pub struct RugeStuben {
    hierarchy: Option<Amg>,
    row_ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    /// One row's `(column, value)` pairs, sorted and merged.
    row: Vec<(u32, f64)>,
}

impl RugeStuben {
    /// Builds the hierarchy of `a`.
    ///
    /// # Errors
    /// The crate's message when the setup fails (e.g. a non-finite entry).
    pub fn setup(&mut self, a: &Csr) -> Result<(), String> {
        self.copy_merged(a);
        let params = AmgParams {
            parallelism: Parallelism::new(1),
            ..AmgParams::default()
        };
        self.hierarchy = None;
        let hierarchy = amg_setup(&self.row_ptr, &self.col, &self.val, Some(params))
            .map_err(|e| format!("AMG setup failed: {e}"))?;
        self.hierarchy = Some(hierarchy);
        Ok(())
    }

    /// `z = M⁻¹ r`: one V-cycle from `z = 0`.
    ///
    /// # Panics
    /// If [`RugeStuben::setup`] has not succeeded, or the lengths differ from its size.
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
