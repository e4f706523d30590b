//! Sparse products of the AMG setup: the transpose `R = Pᵀ` and the Galerkin coarse operator
//! `A_c = R A P` (Vaněk, Mandel & Brezina 1996 eq. 3.5).
//!
//! Written here because our [`Csr`] keeps `u32` columns, unsorted rows and repeated entries (the
//! assembly's form), and the products must reuse their output buffers from one setup to the next
//! (no allocation once the hierarchy's shape has settled); the sparse crates we measured
//! (the project's dependency study) allocate their results.

use crate::csr::{sparse_dot, Csr};
use crate::team::Team;

/// The restriction `R = Pᵀ`, kept as positions in `P`: row `J` lists the entries of column `J`
/// of `P` in increasing row of `P` (repeated entries stay separate), each as that row and the
/// entry's index in `P`'s `col`/`val`. The values are read from `P`, so an entry takes 8 bytes
/// instead of a copied value's 12 (issue 5).
#[derive(Debug, Default)]
pub struct Transpose {
    row_ptr: Vec<usize>,
    col: Vec<u32>,
    at: Vec<u32>,
}

impl Transpose {
    /// Builds the transpose of `p` (`n_cols` columns). `count` is scratch.
    pub fn build(&mut self, p: &Csr, n_cols: usize, count: &mut Vec<usize>) {
        count.clear();
        count.resize(n_cols + 1, 0);
        for &j in &p.col {
            count[j as usize + 1] += 1;
        }
        for j in 0..n_cols {
            count[j + 1] += count[j];
        }
        self.row_ptr.clear();
        self.row_ptr.extend_from_slice(count);
        self.col.clear();
        self.col.resize(p.nnz(), 0);
        self.at.clear();
        self.at.resize(p.nnz(), 0);
        for i in 0..p.n_rows() {
            for k in p.row_ptr[i]..p.row_ptr[i + 1] {
                let slot = &mut count[p.col[k] as usize];
                self.col[*slot] = i as u32;
                self.at[*slot] = u32::try_from(k).expect("prolongator entries fit u32");
                *slot += 1;
            }
        }
    }

    /// Number of rows (columns of `P`).
    pub fn n_rows(&self) -> usize {
        self.row_ptr.len().saturating_sub(1)
    }

    /// Row `big_j` of `R` as `(column, value)`, the values read from `p` (the matrix it was built
    /// from).
    #[inline]
    pub fn row<'a>(&'a self, p: &'a Csr, big_j: usize) -> impl Iterator<Item = (usize, f64)> + 'a {
        let r = self.row_ptr[big_j]..self.row_ptr[big_j + 1];
        self.col[r.clone()]
            .iter()
            .zip(&self.at[r])
            .map(|(&i, &k)| (i as usize, p.val[k as usize]))
    }

    /// `y = R x = Pᵀ x` on `team`, parallel over the rows of `y`, each summed in the order of
    /// `sparse_dot` (bit-identical at any thread count). Allocates nothing.
    pub fn mul_vec(&self, team: &Team, p: &Csr, x: &[f64], y: &mut [f64]) {
        assert_eq!(
            y.len(),
            self.n_rows(),
            "Transpose::mul_vec: y has the wrong length"
        );
        team.rows(y, |big_j, y| {
            let r = self.row_ptr[big_j]..self.row_ptr[big_j + 1];
            *y = sparse_dot(&self.col[r.clone()], &self.at[r], |i, k| {
                p.val[k as usize] * x[i as usize]
            });
        });
    }
}

/// Work space of [`galerkin`]: sparse accumulators for one row of `R A` (over the fine columns)
/// and for one row of the product (over the coarse columns). Any content is valid between calls.
#[derive(Debug, Default)]
pub struct GalerkinScratch {
    /// Position in `ra_cols` of each fine column of the current row of `R A`.
    fine: Vec<u32>,
    /// Position in the output's `col` of each coarse column of the current row.
    coarse: Vec<usize>,
    /// The current row of `R A`.
    ra_cols: Vec<u32>,
    ra_vals: Vec<f64>,
}

/// The Galerkin operator `c = r a p` (Vaněk, Mandel & Brezina 1996 eq. 3.5), `r = pᵀ`
/// (`n_cols × n`, built from `p`), `a` (`n × n`), `p` (`n × n_cols`).
///
/// Row `I` is formed in two sparse products (Gustavson's row-by-row method twice): first the row
/// `t = Σ_i r_Ii a_i·` of `R A` over the fine columns, then `c_I· = Σ_k t_k p_k·`. Forming `R (A P)`
/// instead would keep `A P`, a matrix with a row per fine row, as a setup buffer: it was the
/// largest buffer of the hierarchy (about 100 bytes a particle on the peer dam break, issue 5);
/// this way the only fine-sized scratch is one `u32` per row. Each row of `c` holds each column
/// once, in order of first appearance; the sums run in storage order, so the result does not
/// depend on the scratch's content.
pub fn galerkin(
    r: &Transpose,
    a: &Csr,
    p: &Csr,
    n_cols: usize,
    c: &mut Csr,
    scratch: &mut GalerkinScratch,
) {
    let GalerkinScratch {
        fine,
        coarse,
        ra_cols,
        ra_vals,
    } = scratch;
    fine.resize(a.n_rows(), 0);
    coarse.resize(n_cols, 0);
    c.clear();
    for big_i in 0..r.n_rows() {
        ra_cols.clear();
        ra_vals.clear();
        for (i, r_ii) in r.row(p, big_i) {
            let (a_cols, a_vals) = a.row(i);
            for (&k, &a_ik) in a_cols.iter().zip(a_vals) {
                let slot = &mut fine[k as usize];
                let pos = *slot as usize;
                if pos < ra_cols.len() && ra_cols[pos] == k {
                    ra_vals[pos] += r_ii * a_ik;
                } else {
                    *slot = u32::try_from(ra_cols.len()).expect("a row of R A fits u32");
                    ra_cols.push(k);
                    ra_vals.push(r_ii * a_ik);
                }
            }
        }
        let start = c.col.len();
        for (&k, &t_k) in ra_cols.iter().zip(ra_vals.iter()) {
            let (p_cols, p_vals) = p.row(k as usize);
            for (&j, &p_kj) in p_cols.iter().zip(p_vals) {
                let slot = &mut coarse[j as usize];
                if *slot >= start && *slot < c.col.len() && c.col[*slot] == j {
                    c.val[*slot] += t_k * p_kj;
                } else {
                    *slot = c.col.len();
                    c.col.push(j);
                    c.val.push(t_k * p_kj);
                }
            }
        }
        c.finish_row();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csr::tests::to_dense as dense;
    use crate::testing::Lcg;

    fn random(rows: usize, cols: usize, per_row: usize, rng: &mut Lcg) -> Csr {
        let mut a = Csr::new();
        a.clear();
        for _ in 0..rows {
            for _ in 0..per_row {
                a.col.push(rng.below(cols) as u32);
                a.val.push(rng.uniform() - 0.5);
            }
            a.finish_row();
        }
        a
    }

    #[test]
    fn transpose_and_galerkin_product_match_dense_arithmetic() {
        let mut rng = Lcg(7);
        let a = random(40, 40, 5, &mut rng); // with repeated columns
        let p = random(40, 12, 3, &mut rng);
        let (mut r, mut c, mut count) = (Transpose::default(), Csr::new(), Vec::new());
        r.build(&p, 12, &mut count);
        let (da, dp) = (dense(&a, 40), dense(&p, 12));
        let mut dr = vec![vec![0.0; 40]; 12];
        for (big_j, row) in dr.iter_mut().enumerate() {
            let rows: Vec<usize> = r.row(&p, big_j).map(|(i, _)| i).collect();
            assert!(
                rows.windows(2).all(|w| w[0] <= w[1]),
                "row {big_j}: {rows:?}"
            );
            for (i, v) in r.row(&p, big_j) {
                row[i] += v;
            }
        }
        for i in 0..40 {
            for j in 0..12 {
                assert_eq!(dp[i][j], dr[j][i]);
            }
        }
        // R x against the dense transpose, summed in the same order.
        let x: Vec<f64> = (0..40).map(|i| (i as f64 * 0.7).cos()).collect();
        let mut y = vec![0.0; 12];
        crate::team::run(|t| r.mul_vec(t, &p, &x, &mut y));
        for (big_j, &y) in y.iter().enumerate() {
            let want: f64 = (0..40).map(|i| dr[big_j][i] * x[i]).sum();
            assert!((y - want).abs() < 1e-13, "row {big_j}");
        }
        let mut scratch = GalerkinScratch::default();
        galerkin(&r, &a, &p, 12, &mut c, &mut scratch);
        let dc = dense(&c, 12);
        for big_i in 0..12 {
            for big_j in 0..12 {
                let want: f64 = (0..40)
                    .flat_map(|i| (0..40).map(move |k| (i, k)))
                    .map(|(i, k)| dp[i][big_i] * da[i][k] * dp[k][big_j])
                    .sum();
                assert!(
                    (dc[big_i][big_j] - want).abs() < 1e-13,
                    "({big_i}, {big_j})"
                );
            }
            let mut cols = c.row(big_i).0.to_vec();
            cols.sort_unstable();
            cols.dedup();
            assert_eq!(
                cols.len(),
                c.row(big_i).0.len(),
                "row {big_i} repeats a column"
            );
        }
        // Scratch of any content (here: left from a product of another shape) gives the same
        // result.
        let before = c.clone();
        let q = random(40, 30, 4, &mut rng);
        let (mut rq, mut cq) = (Transpose::default(), Csr::new());
        rq.build(&q, 30, &mut count);
        galerkin(&rq, &a, &q, 30, &mut cq, &mut scratch);
        galerkin(&r, &a, &p, 12, &mut c, &mut scratch);
        assert_eq!(before, c);
    }
}
