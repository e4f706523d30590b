//! Sparse products of the AMG setup: the transpose `R = Pᵀ` and the Galerkin coarse operator
//! `A_c = R (A P)` (Vaněk, Mandel & Brezina 1996 eq. 3.5).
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

/// `c = a b` (Gustavson's row-by-row product), `b` with `n_cols` columns. Each row of `c` holds
/// each column once, in order of first appearance. `marker` is scratch of any content.
pub fn multiply(a: &Csr, b: &Csr, n_cols: usize, c: &mut Csr, marker: &mut Vec<usize>) {
    marker.clear();
    marker.resize(n_cols, usize::MAX);
    c.clear();
    for i in 0..a.n_rows() {
        let start = c.col.len();
        let (a_cols, a_vals) = a.row(i);
        for (&k, &a_ik) in a_cols.iter().zip(a_vals) {
            let (b_cols, b_vals) = b.row(k as usize);
            for (&j, &b_kj) in b_cols.iter().zip(b_vals) {
                let slot = &mut marker[j as usize];
                if *slot >= start && *slot < c.col.len() {
                    c.val[*slot] += a_ik * b_kj;
                } else {
                    *slot = c.col.len();
                    c.col.push(j);
                    c.val.push(a_ik * b_kj);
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
    fn transpose_and_product_match_dense_arithmetic() {
        let mut rng = Lcg(7);
        let a = random(40, 30, 5, &mut rng); // with repeated columns
        let b = random(30, 25, 4, &mut rng);
        let (mut t, mut c, mut scratch) = (Csr::new(), Csr::new(), Vec::new());
        transpose(&a, 30, &mut t, &mut scratch);
        let (da, dt) = (dense(&a, 30), dense(&t, 40));
        for i in 0..40 {
            for j in 0..30 {
                assert_eq!(da[i][j], dt[j][i]);
            }
        }
        multiply(&a, &b, 25, &mut c, &mut scratch);
        let (db, dc) = (dense(&b, 25), dense(&c, 25));
        for i in 0..40 {
            for j in 0..25 {
                let want: f64 = (0..30).map(|k| da[i][k] * db[k][j]).sum();
                assert!((dc[i][j] - want).abs() < 1e-13, "({i}, {j})");
            }
            let mut cols = c.row(i).0.to_vec();
            cols.sort_unstable();
            cols.dedup();
            assert_eq!(cols.len(), c.row(i).0.len(), "row {i} repeats a column");
        }
        // Reused buffers give the same result.
        let before = c.clone();
        multiply(&a, &b, 25, &mut c, &mut scratch);
        assert_eq!(before, c);
    }
}
