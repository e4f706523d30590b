//! Compressed-sparse-row storage of a sparse matrix (the pressure Poisson matrix of isph), and
//! its parallel product.
//!
//! Row `i` of the matrix holds the entries `col[k]`, `val[k]` for
//! `k ∈ row_ptr[i] .. row_ptr[i + 1]`; `row_ptr` has `n_rows + 1` entries and starts with `0`
//! (or is empty: a matrix that has never held a row, as made by [`Csr::new`], has zero rows).
//! Columns within a row need not be sorted, and a column may appear more than once: repeated
//! entries add up (both in [`Csr::mul_vec`] and in [`Csr::diagonal`]), which lets the assembly
//! push one entry per neighbour pair without merging them.
//!
//! The caller keeps one `Csr` for the whole run and refills it every step ([`Csr::clear`], then
//! push onto `col`/`val` and close each row with [`Csr::finish_row`]), so that after the first
//! few steps the three vectors have reached their working capacity and nothing reallocates.

use crate::team::{self, Team};
use crate::LinOp;

/// Partial sums of [`sparse_dot`].
const LANES: usize = 4;

/// `Σ_k term(index[k], value[k])`: one sparse row times a vector, the row given as two parallel
/// slices (columns and values, or columns and positions of the values) and `term` forming each
/// product.
///
/// Entry `k` goes to partial sum `k mod 4`, and the partials are added as `(s₀ + s₁) + (s₂ + s₃)`.
/// One running sum would make every addition wait for the one before it (a chain of about 17
/// dependent additions a PPE row, 30 a restriction row, four cycles each); four independent
/// chains let the processor overlap them (the residual took 23 % less time at Δx = 0.01 m). The
/// order depends on the row alone, so the result is the same at any thread count.
#[inline(always)]
pub(crate) fn sparse_dot<I: Copy, V: Copy>(
    index: &[I],
    value: &[V],
    term: impl Fn(I, V) -> f64,
) -> f64 {
    debug_assert_eq!(index.len(), value.len());
    let mut s = [0.0; LANES];
    let (mut i4, mut v4) = (index.chunks_exact(LANES), value.chunks_exact(LANES));
    for (i, v) in (&mut i4).zip(&mut v4) {
        for l in 0..LANES {
            s[l] += term(i[l], v[l]);
        }
    }
    for (l, (&i, &v)) in i4.remainder().iter().zip(v4.remainder()).enumerate() {
        s[l] += term(i, v);
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// A sparse matrix in compressed-sparse-row form (see the [module documentation](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Csr {
    /// Start of each row in `col`/`val`, plus one final entry equal to `nnz` (`n_rows + 1` entries;
    /// empty before the first row of a new matrix).
    pub row_ptr: Vec<usize>,
    /// Column index of each stored entry.
    pub col: Vec<u32>,
    /// Value of each stored entry.
    pub val: Vec<f64>,
}

impl Default for Csr {
    fn default() -> Self {
        Self::new()
    }
}

impl Csr {
    /// An empty matrix: zero rows, zero entries (`row_ptr` empty).
    ///
    /// It allocates nothing, so that a default [`Csr`] costs nothing: isph's step swaps its
    /// assembly (which holds one) out with `std::mem::take` every step, and `row_ptr: vec![0]`
    /// here was the one heap allocation left in a warmed-up step (isph's tests/no_alloc.rs).
    pub const fn new() -> Self {
        Self {
            row_ptr: Vec::new(),
            col: Vec::new(),
            val: Vec::new(),
        }
    }

    /// Empties the matrix to zero rows, keeping the capacity of the three vectors.
    pub fn clear(&mut self) {
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.col.clear();
        self.val.clear();
    }

    /// Closes the row being filled: the entries pushed onto `col`/`val` since the previous call
    /// (or since [`Csr::clear`]) become the next row.
    pub fn finish_row(&mut self) {
        debug_assert_eq!(self.col.len(), self.val.len());
        if self.row_ptr.is_empty() {
            self.row_ptr.push(0);
        }
        self.row_ptr.push(self.col.len());
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.row_ptr.len().saturating_sub(1)
    }

    /// Number of stored entries (repeated entries counted separately).
    pub fn nnz(&self) -> usize {
        self.row_ptr.last().copied().unwrap_or(0)
    }

    /// Column indices and values of row `i`.
    ///
    /// # Panics
    /// If `i >= n_rows()`.
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (lo, hi) = (self.row_ptr[i], self.row_ptr[i + 1]);
        (&self.col[lo..hi], &self.val[lo..hi])
    }

    /// The diagonal entry `a_ii`: the sum of the entries of row `i` in column `i`, `0` if none.
    pub fn diagonal(&self, i: usize) -> f64 {
        let (cols, vals) = self.row(i);
        cols.iter()
            .zip(vals)
            .filter(|(&j, _)| j as usize == i)
            .map(|(_, &a)| a)
            .sum()
    }

    /// `Σ_k a_ik x_k` over the stored entries of row `i` ([`sparse_dot`]'s summation order).
    #[inline]
    pub(crate) fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (cols, vals) = self.row(i);
        sparse_dot(cols, vals, |j, a| a * x[j as usize])
    }

    /// Matrix–vector product `y = A x` on the calling thread's team.
    ///
    /// Parallel over the rows of `y`; every `y_i` is written by the one chunk that owns it and is
    /// summed in `sparse_dot`'s order, so the result is bit-identical at any thread count.
    /// Allocates nothing.
    ///
    /// # Panics
    /// If `y.len() != n_rows()`, or a column index is out of range of `x`.
    pub(crate) fn mul_vec_in(&self, team: &Team<'_>, x: &[f64], y: &mut [f64]) {
        assert_eq!(
            y.len(),
            self.n_rows(),
            "Csr::mul_vec: y has the wrong length"
        );
        debug_assert_eq!(self.col.len(), self.nnz());
        debug_assert_eq!(self.val.len(), self.nnz());
        team.rows(y, |i, yi| *yi = self.row_dot(i, x));
    }

    /// [`Csr::mul_vec_in`] with a team of its own.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        team::run(|t| self.mul_vec_in(t, x, y));
    }

    /// Residual `r = b − A x`, in one parallel pass on a team of its own (same row ownership
    /// and summation order as [`Csr::mul_vec`], hence equally deterministic; the residual of
    /// the solver, `krylov::residual`). Allocates nothing.
    ///
    /// # Panics
    /// If `b.len()` or `r.len()` differs from `n_rows()`, or a column index is out of range of `x`.
    pub fn residual(&self, b: &[f64], x: &[f64], r: &mut [f64]) {
        team::run(|t| crate::krylov::residual(t, self, b, x, r));
    }
}

impl LinOp for Csr {
    fn n_rows(&self) -> usize {
        Csr::n_rows(self)
    }

    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        Csr::row_dot(self, i, x)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    use crate::testing::Lcg;

    /// Random `n × n` sparse matrix with 0..=max_per_row entries per row (so some rows are empty),
    /// unsorted columns and occasional repeated columns.
    fn random_csr(n: usize, max_per_row: usize, rng: &mut Lcg) -> Csr {
        let mut a = Csr::new();
        for _ in 0..n {
            for _ in 0..rng.below(max_per_row + 1) {
                a.col.push(rng.below(n) as u32);
                a.val.push(2.0 * rng.uniform() - 1.0);
            }
            a.finish_row();
        }
        a
    }

    /// `a` as dense rows of `n_cols` columns (repeated entries added up).
    pub(crate) fn to_dense(a: &Csr, n_cols: usize) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; n_cols]; a.n_rows()];
        for (i, row) in d.iter_mut().enumerate() {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                row[j as usize] += x;
            }
        }
        d
    }

    #[test]
    fn empty_matrix() {
        let a = Csr::new();
        assert_eq!(a.n_rows(), 0);
        assert_eq!(a.nnz(), 0);
        let mut y: [f64; 0] = [];
        a.mul_vec(&[], &mut y);
        assert_eq!(Csr::default(), a);
    }

    #[test]
    fn accessors_and_clear() {
        // [[2, 0, 1], [0, 0, 0], [3, 4, 5]] with the (2, 2) entry split as 2 + 3.
        let mut a = Csr::new();
        a.col.extend([2, 0]);
        a.val.extend([1.0, 2.0]);
        a.finish_row();
        a.finish_row();
        a.col.extend([2, 0, 1, 2]);
        a.val.extend([2.0, 3.0, 4.0, 3.0]);
        a.finish_row();
        assert_eq!(a.n_rows(), 3);
        assert_eq!(a.nnz(), 6);
        assert_eq!(a.row(0), (&[2u32, 0][..], &[1.0, 2.0][..]));
        assert_eq!(a.row(1), (&[][..], &[][..]));
        assert_eq!(a.diagonal(0), 2.0);
        assert_eq!(a.diagonal(1), 0.0);
        assert_eq!(a.diagonal(2), 5.0);
        let mut y = [0.0; 3];
        // Small integers: every product and sum is exact, so equality is exact.
        a.mul_vec(&[1.0, 2.0, 3.0], &mut y);
        assert_eq!(y, [5.0, 0.0, 26.0]);
        let mut r = [0.0; 3];
        a.residual(&[5.0, 1.0, 20.0], &[1.0, 2.0, 3.0], &mut r);
        assert_eq!(r, [0.0, 1.0, -6.0]);

        let cap = (a.row_ptr.capacity(), a.col.capacity(), a.val.capacity());
        a.clear();
        assert_eq!((a.n_rows(), a.nnz()), (0, 0));
        assert_eq!(
            cap,
            (a.row_ptr.capacity(), a.col.capacity(), a.val.capacity())
        );
    }

    #[test]
    fn mul_vec_matches_dense_product() {
        let mut rng = Lcg(0x5eed);
        let n = 3000; // large enough that the product is split over several rayon tasks
        let a = random_csr(n, 12, &mut rng);
        let x: Vec<f64> = (0..n).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let d = to_dense(&a, n);
        let mut y = vec![f64::NAN; n];
        a.mul_vec(&x, &mut y);
        for i in 0..n {
            let dense: f64 = d[i].iter().zip(&x).map(|(a, x)| a * x).sum();
            // Both sides add the same m = nnz(row) products, in a different order (storage
            // order here; column order, with repeated entries merged first, in the dense copy).
            // Recursive summation of m terms errs by at most γ_m Σ|a_ik x_k|, γ_m ≈ m ε (Higham,
            // Accuracy and Stability, §4.2); zero dense terms add exactly. Two sides: 2 m ε Σ|·|.
            let abs_sum: f64 = d[i].iter().zip(&x).map(|(a, x)| (a * x).abs()).sum();
            let (c, v) = a.row(i);
            let abs_sum_csr: f64 = c
                .iter()
                .zip(v)
                .map(|(&j, a)| (a * x[j as usize]).abs())
                .sum();
            let m = c.len() as f64;
            let tol = 2.0 * m * f64::EPSILON * abs_sum.max(abs_sum_csr);
            assert!(
                (y[i] - dense).abs() <= tol,
                "row {i}: csr {} vs dense {dense} (tol {tol})",
                y[i]
            );
        }
    }

    #[test]
    fn mul_vec_is_bit_identical_across_thread_counts() {
        let mut rng = Lcg(42);
        let n = 20_000;
        let a = random_csr(n, 20, &mut rng);
        let x: Vec<f64> = (0..n).map(|_| rng.uniform() - 0.5).collect();
        let run = |threads: usize| {
            crate::testing::in_pool(threads, || {
                let mut y = vec![0.0; n];
                a.mul_vec(&x, &mut y);
                y.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            })
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(4));
    }
}
