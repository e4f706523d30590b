//! Sparse products of the AMG setup: the transpose `R = Pᵀ` and the Galerkin coarse operator
//! `A_c = R A P` (Vaněk, Mandel & Brezina 1996 eq. 3.5).
//!
//! Written here because our [`Csr`] keeps `u32` columns, unsorted rows and repeated entries (the
//! assembly's form), and the products must reuse their output buffers from one setup to the next
//! (no allocation once the hierarchy's shape has settled); the sparse crates we measured
//! (`../shared/docs/dependencies.md`) allocate their results.

use crate::pressure::csr::Csr;

/// `t = aᵀ` for an `a` with `n_cols` columns. Each row of `t` lists its entries in increasing
/// row index of `a` (repeated entries of `a` stay separate). `count` is scratch.
pub fn transpose(a: &Csr, n_cols: usize, t: &mut Csr, count: &mut Vec<usize>) {
    count.clear();
    count.resize(n_cols + 1, 0);
    for &j in &a.col {
        count[j as usize + 1] += 1;
    }
    for j in 0..n_cols {
        count[j + 1] += count[j];
    }
    t.row_ptr.clear();
    t.row_ptr.extend_from_slice(count);
    t.col.clear();
    t.col.resize(a.nnz(), 0);
    t.val.clear();
    t.val.resize(a.nnz(), 0.0);
    for i in 0..a.n_rows() {
        let (cols, vals) = a.row(i);
        for (&j, &v) in cols.iter().zip(vals) {
            let slot = &mut count[j as usize];
            t.col[*slot] = i as u32;
            t.val[*slot] = v;
            *slot += 1;
        }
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
/// (`n_cols × n`), `a` (`n × n`), `p` (`n × n_cols`).
///
/// Row `I` is formed in two sparse products (Gustavson's row-by-row method twice): first the row
/// `t = Σ_i r_Ii a_i·` of `R A` over the fine columns, then `c_I· = Σ_k t_k p_k·`. Forming `R (A P)`
/// instead would keep `A P`, a matrix with a row per fine row, as a setup buffer: it was the
/// largest buffer of the hierarchy (about 100 bytes a particle on the peer dam break, issue 5);
/// this way the only fine-sized scratch is one `u32` per row. Each row of `c` holds each column
/// once, in order of first appearance; the sums run in storage order, so the result does not
/// depend on the scratch's content.
pub fn galerkin(
    r: &Csr,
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
        let (r_cols, r_vals) = r.row(big_i);
        for (&i, &r_ii) in r_cols.iter().zip(r_vals) {
            let (a_cols, a_vals) = a.row(i as usize);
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
    use crate::math::testing::Lcg;
    use crate::pressure::csr::tests::to_dense as dense;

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
        let (mut r, mut c, mut count) = (Csr::new(), Csr::new(), Vec::new());
        transpose(&p, 12, &mut r, &mut count);
        let (da, dp, dr) = (dense(&a, 40), dense(&p, 12), dense(&r, 40));
        for i in 0..40 {
            for j in 0..12 {
                assert_eq!(dp[i][j], dr[j][i]);
            }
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
        let (mut rq, mut cq) = (Csr::new(), Csr::new());
        transpose(&q, 30, &mut rq, &mut count);
        galerkin(&rq, &a, &q, 30, &mut cq, &mut scratch);
        galerkin(&r, &a, &p, 12, &mut c, &mut scratch);
        assert_eq!(before, c);
    }
}
