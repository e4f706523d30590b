//! Exact solve on the coarsest AMG level: dense LU with partial pivoting (Golub & Van Loan 2013,
//! *Matrix Computations*, 4th ed., Alg. 3.4.1), `P A = L U`.
//!
//! Written here because the coarsest level has at most [`super::hierarchy::COARSE_SIZE`] rows
//! and the factors must be refilled in place at every setup; a pivot below `10⁻¹³` of the largest
//! entry (a singular coarse operator, e.g. a closed tank without a free surface) is treated as
//! zero and its unknown set to `0`, which solves the consistent part of the system.

use crate::csr::Csr;

/// Relative size below which a pivot counts as zero.
const SINGULAR_PIVOT: f64 = 1e-13;

/// The factors of one coarse operator.
#[derive(Debug, Default)]
pub struct DenseLu {
    n: usize,
    /// `L` (unit diagonal, below) and `U` (on and above), row-major.
    lu: Vec<f64>,
    /// Row `i` of `P A` is row `perm[i]` of `A`.
    perm: Vec<usize>,
    /// Pivots treated as zero.
    zero_pivot: Vec<bool>,
}

impl DenseLu {
    /// Factors the square matrix `a` (repeated entries add up).
    pub fn factor(&mut self, a: &Csr) {
        let n = a.n_rows();
        self.n = n;
        self.lu.clear();
        self.lu.resize(n * n, 0.0);
        for i in 0..n {
            let (cols, vals) = a.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                self.lu[i * n + j as usize] += v;
            }
        }
        let scale = self.lu.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        self.perm.clear();
        self.perm.extend(0..n);
        self.zero_pivot.clear();
        self.zero_pivot.resize(n, false);
        let lu = &mut self.lu;
        for k in 0..n {
            let p = (k..n)
                .max_by(|&x, &y| lu[x * n + k].abs().total_cmp(&lu[y * n + k].abs()))
                .unwrap_or(k);
            if p != k {
                for j in 0..n {
                    lu.swap(k * n + j, p * n + j);
                }
                self.perm.swap(k, p);
            }
            let pivot = lu[k * n + k];
            if pivot.abs() <= SINGULAR_PIVOT * scale {
                self.zero_pivot[k] = true;
                for i in k + 1..n {
                    lu[i * n + k] = 0.0;
                }
                continue;
            }
            for i in k + 1..n {
                let l = lu[i * n + k] / pivot;
                lu[i * n + k] = l;
                if l != 0.0 {
                    for j in k + 1..n {
                        lu[i * n + j] -= l * lu[k * n + j];
                    }
                }
            }
        }
    }

    /// `x = A⁻¹ b` with the factors of [`DenseLu::factor`].
    pub fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let row = &self.lu[i * n..i * n + i];
            x[i] = b[self.perm[i]] - row.iter().zip(&x[..i]).map(|(l, y)| l * y).sum::<f64>();
        }
        for i in (0..n).rev() {
            if self.zero_pivot[i] {
                x[i] = 0.0;
                continue;
            }
            let row = &self.lu[i * n + i + 1..(i + 1) * n];
            let s: f64 = row.iter().zip(&x[i + 1..]).map(|(u, v)| u * v).sum();
            x[i] = (x[i] - s) / self.lu[i * n + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        // [[0, 2, 1], [1, 1, 0], [3, 0, 1]] x = b for x = (1, −2, 3).
        let rows: [&[(u32, f64)]; 3] = [
            &[(1, 2.0), (2, 1.0)],
            &[(0, 1.0), (1, 0.5), (1, 0.5)],
            &[(0, 3.0), (2, 1.0)],
        ];
        let mut a = Csr::new();
        a.clear();
        for row in rows {
            for &(j, v) in row {
                a.col.push(j);
                a.val.push(v);
            }
            a.finish_row();
        }
        let want = [1.0, -2.0, 3.0];
        let b = [2.0 * -2.0 + 3.0, 1.0 - 2.0, 3.0 + 3.0];
        let mut lu = DenseLu::default();
        lu.factor(&a);
        let mut x = [0.0; 3];
        lu.solve(&b, &mut x);
        for (got, want) in x.iter().zip(want) {
            assert!((got - want).abs() < 1e-14, "{x:?}");
        }
    }

    #[test]
    fn a_singular_operator_gives_a_finite_solution_of_the_consistent_part() {
        // The pure-Neumann 1D Laplacian (rows sum to zero) with a consistent right-hand side.
        let mut a = Csr::new();
        a.clear();
        let n: usize = 4;
        for i in 0..n {
            let mut d = 0.0;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    a.col.push(j as u32);
                    a.val.push(-1.0);
                    d += 1.0;
                }
            }
            a.col.push(i as u32);
            a.val.push(d);
            a.finish_row();
        }
        let b = [1.0, 0.0, 0.0, -1.0];
        let mut lu = DenseLu::default();
        lu.factor(&a);
        let mut x = [0.0; 4];
        lu.solve(&b, &mut x);
        let mut r = [0.0; 4];
        a.residual(&b, &x, &mut r);
        assert!(r.iter().all(|v| v.abs() < 1e-12), "{x:?} leaves {r:?}");
    }
}
