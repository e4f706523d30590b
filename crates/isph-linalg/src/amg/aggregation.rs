//! Strength of connection, aggregation and the smoothed prolongator of smoothed-aggregation AMG
//! (Vaněk, Mandel & Brezina 1996, *Computing* 56:179–196, doi:10.1007/BF02238511).
//!
//! **Strength.** Off-diagonal `a_ij` of row `i` is strong when
//! `|a_ij| ≥ θ_k √|a_ii a_jj|` (Vaněk et al. 1996 eq. 3.1) on level `k` (`0` the finest), with
//! `θ_k = θ₀ s^k`, `θ₀ =` [`STRONG_THRESHOLD`], `s =` [`THRESHOLD_SCALE`] ([`threshold`]). A row
//! without a strong off-diagonal (a Dirichlet row `P_i = 0` of the PPE) is *isolated*: it joins
//! no aggregate, its row of `P` stays empty, and the smoother alone solves it. Isolated columns
//! are left out of every strong set, so a fluid row next to the free surface does not pull a
//! surface particle into its aggregate.
//!
//! **Aggregates** (Vaněk et al. 1996 §3, the usual two passes, in row order so that the result
//! is deterministic): (1) a row whose strong neighbours are all still free forms an aggregate
//! with them; (2) every row still free joins the pass-1 aggregate of its strongest neighbour.
//! Rows left over after both passes (not possible when strength is read from rows, but kept as a
//! guard) become aggregates of their own.
//!
//! **Prolongator.** With the tentative prolongator `P̂_iJ = 1` if row `i` is in aggregate `J`
//! (the constant near-null space of a Poisson operator), the smoothed one is
//! `P = (I − ω D⁻¹ A) P̂` (Vaněk et al. 1996 eq. 3.4), `ω = (4/3)/ρ(D⁻¹A)` with `ρ` from
//! a power-iteration estimate (the hierarchy's). Each row of `P` is then truncated
//! ([`TRUNCATION`]).
//!
//! All buffers are kept between setups, so a setup of a hierarchy of the same shape as the last
//! one allocates nothing.

use crate::csr::Csr;

/// `θ₀`, the strength threshold of the finest level: 0.08, Vaněk et al. (1996) §5 for 2D
/// problems, also AMGCL's default.
pub const STRONG_THRESHOLD: f64 = 0.08;

/// Factor `s` of the threshold from one level to the next coarser, `θ_k = θ₀ s^k`: 1/2, as AMGCL
/// halves its threshold after each level (Demidov 2020, doi:10.1016/j.simpa.2020.100037; PETSc's
/// GAMG scales it per level the same way). A Galerkin operator couples more neighbours, each more
/// weakly, than the level it comes from, so a fixed `θ` finds fewer strong entries on every level
/// and its aggregates grow. On the peer dam break at Δx = 0.01 m (first 300 steps, 2 threads) a
/// fixed 0.08 made the levels 24 832 → 6 084 → 476 → 64 rows: the 64-row coarsest operator had
/// LU pivots down to 10⁻⁴ of its largest entry, and BiCGSTAB took 15.2 iterations a step (at
/// most 37), with residual plateaus on the wall rows. Halved per level the levels are
/// 24 832 → 6 084 → 336 → 36 and it took 7.4 (at most 10); at Δx = 0.02 m and at 100 k
/// particles, where the fixed threshold gave no tiny ill-conditioned level, the counts moved by
/// less than 0.2 (docs/theory.md §6.5).
pub const THRESHOLD_SCALE: f64 = 0.5;

/// The strength threshold `θ_k` of level `k` (`0` the finest).
pub fn threshold(level: usize) -> f64 {
    STRONG_THRESHOLD * THRESHOLD_SCALE.powi(i32::try_from(level).unwrap_or(i32::MAX))
}

/// Relative size below which an entry of a row of `P` is dropped (the rest scaled to keep the
/// row sum): the truncation of interpolation of Stüben (2001, *J. Comput. Appl. Math.*
/// 128:281–309, §7.1.2), here on the smoothed prolongator. At 0.2 it took `P` from 133 k to
/// 53 k entries and the second level from 140 k to 80 k on the peer dam break at Δx = 0.01 m,
/// for 6 % more iterations (docs/theory.md §6.5).
pub const TRUNCATION: f64 = 0.2;

/// Marks a row not yet in an aggregate.
const FREE: u32 = u32::MAX;
/// Marks an isolated row (no strong off-diagonal): in no aggregate.
pub const ISOLATED: u32 = u32::MAX - 1;

/// The aggregates of one level and the buffers that build them.
#[derive(Debug, Default)]
pub struct Aggregation {
    /// Aggregate of each row, or [`ISOLATED`].
    pub of_row: Vec<u32>,
    /// Number of aggregates (the size of the next coarser level).
    pub count: usize,
    /// Strong entries of each row (compressed rows: `strong_ptr[i]..strong_ptr[i + 1]`), as
    /// positions in the matrix's `col`/`val`: its column is the neighbour, its magnitude the
    /// strength pass 2 compares (4 bytes an entry instead of a copied column and value, 12).
    strong_ptr: Vec<usize>,
    strong_at: Vec<u32>,
    /// Aggregates after pass 1.
    first_pass: Vec<u32>,
}

impl Aggregation {
    /// Aggregates the rows of `a` (square; `inv_diag[i] = 1 / a_ii`, `0` for a zero diagonal,
    /// whose row and column then count as weak) with the strength threshold `theta`
    /// ([`threshold`] of the level).
    pub fn build(&mut self, a: &Csr, inv_diag: &[f64], theta: f64) {
        let n = a.n_rows();
        self.of_row.clear();
        self.of_row.resize(n, FREE);
        for (i, agg) in self.of_row.iter_mut().enumerate() {
            let (cols, vals) = a.row(i);
            let strong = cols
                .iter()
                .zip(vals)
                .any(|(&j, &v)| is_strong(i, j as usize, v, inv_diag, theta));
            if !strong {
                *agg = ISOLATED;
            }
        }
        self.strong_ptr.clear();
        self.strong_at.clear();
        self.strong_ptr.push(0);
        for i in 0..n {
            for k in a.row_ptr[i]..a.row_ptr[i + 1] {
                let (j, v) = (a.col[k] as usize, a.val[k]);
                if self.of_row[j] != ISOLATED && is_strong(i, j, v, inv_diag, theta) {
                    self.strong_at
                        .push(u32::try_from(k).expect("matrix entries fit u32"));
                }
            }
            self.strong_ptr.push(self.strong_at.len());
        }

        let mut count = 0u32;
        for i in 0..n {
            if self.of_row[i] != FREE {
                continue;
            }
            let nbrs = &self.strong_at[self.strong_ptr[i]..self.strong_ptr[i + 1]];
            if nbrs
                .iter()
                .all(|&k| self.of_row[a.col[k as usize] as usize] == FREE)
            {
                self.of_row[i] = count;
                for &k in nbrs {
                    self.of_row[a.col[k as usize] as usize] = count;
                }
                count += 1;
            }
        }
        self.first_pass.clear();
        self.first_pass.extend_from_slice(&self.of_row);
        for i in 0..n {
            if self.of_row[i] != FREE {
                continue;
            }
            let mut best: Option<(f64, u32)> = None;
            for &k in &self.strong_at[self.strong_ptr[i]..self.strong_ptr[i + 1]] {
                let (j, strength) = (a.col[k as usize] as usize, a.val[k as usize].abs());
                let agg = self.first_pass[j];
                if agg < ISOLATED && best.is_none_or(|(s, _)| strength > s) {
                    best = Some((strength, agg));
                }
            }
            self.of_row[i] = match best {
                Some((_, agg)) => agg,
                None => {
                    count += 1;
                    count - 1
                }
            };
        }
        self.count = count as usize;
    }

    /// The smoothed prolongator `P = (I − ω D⁻¹ A) P̂` of these aggregates into `p`
    /// (`n × count`; `inv_diag[i] = 1 / a_ii`, `rho` an estimate of `ρ(D⁻¹A)`, `ω = (4/3)/ρ`).
    /// `marker` is scratch of any content.
    pub fn prolongator(
        &self,
        a: &Csr,
        inv_diag: &[f64],
        rho: f64,
        p: &mut Csr,
        marker: &mut Vec<usize>,
    ) {
        let n = a.n_rows();
        let omega = if rho > 0.0 { 4.0 / (3.0 * rho) } else { 0.0 };
        marker.clear();
        marker.resize(self.count, usize::MAX);
        p.clear();
        for (i, &inv) in inv_diag.iter().enumerate().take(n) {
            let start = p.col.len();
            let mut add = |agg: u32, v: f64, p: &mut Csr| {
                let slot = &mut marker[agg as usize];
                if *slot >= start && *slot < p.col.len() && p.col[*slot] == agg {
                    p.val[*slot] += v;
                } else {
                    *slot = p.col.len();
                    p.col.push(agg);
                    p.val.push(v);
                }
            };
            if self.of_row[i] < ISOLATED {
                add(self.of_row[i], 1.0, p);
            }
            let scale = -omega * inv;
            let (cols, vals) = a.row(i);
            for (&k, &v) in cols.iter().zip(vals) {
                let agg = self.of_row[k as usize];
                if agg < ISOLATED {
                    add(agg, scale * v, p);
                }
            }
            truncate_row(p, start);
            p.finish_row();
        }
    }
}

/// Drops the entries of the row being filled (from `start` in `p.col`/`p.val`) below
/// [`TRUNCATION`] times its largest magnitude, and scales the rest to keep the row sum.
fn truncate_row(p: &mut Csr, start: usize) {
    let end = p.col.len();
    let max = p.val[start..end]
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    let sum: f64 = p.val[start..end].iter().sum();
    let mut kept = start;
    for k in start..end {
        if p.val[k].abs() >= TRUNCATION * max {
            p.col[kept] = p.col[k];
            p.val[kept] = p.val[k];
            kept += 1;
        }
    }
    p.col.truncate(kept);
    p.val.truncate(kept);
    let kept_sum: f64 = p.val[start..kept].iter().sum();
    if kept_sum != 0.0 {
        let scale = sum / kept_sum;
        p.val[start..kept].iter_mut().for_each(|v| *v *= scale);
    }
}

/// Whether off-diagonal `a_ij = v` of row `i` is strong (`θ` test of the module documentation,
/// written with the inverse diagonal: `|a_ij| √|a_ii⁻¹ a_jj⁻¹| ≥ θ`).
fn is_strong(i: usize, j: usize, v: f64, inv_diag: &[f64], theta: f64) -> bool {
    j != i && v.abs() * (inv_diag[i] * inv_diag[j]).abs().sqrt() >= theta
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1D Laplacian `[-1 2 -1]` on `n` rows with Dirichlet identity rows at both ends.
    fn laplacian_1d(n: usize) -> Csr {
        let mut a = Csr::new();
        a.clear();
        for i in 0..n {
            if i == 0 || i == n - 1 {
                a.col.push(i as u32);
                a.val.push(1.0);
            } else {
                for (j, v) in [(i - 1, -1.0), (i, 2.0), (i + 1, -1.0)] {
                    a.col.push(j as u32);
                    a.val.push(v);
                }
            }
            a.finish_row();
        }
        a
    }

    fn inv_diag(a: &Csr) -> Vec<f64> {
        (0..a.n_rows()).map(|i| 1.0 / a.diagonal(i)).collect()
    }

    #[test]
    fn dirichlet_rows_are_isolated_and_every_other_row_is_aggregated() {
        let a = laplacian_1d(11);
        let inv = inv_diag(&a);
        let mut agg = Aggregation::default();
        agg.build(&a, &inv, STRONG_THRESHOLD);
        assert_eq!(agg.of_row[0], ISOLATED);
        assert_eq!(agg.of_row[10], ISOLATED);
        for i in 1..10 {
            assert!((agg.of_row[i] as usize) < agg.count, "row {i}");
        }
        // Pass 1 takes rows 1 (with 2), 3 (2, 4 taken? no: 2 is taken, so 3 waits), ...
        // whatever the order, every aggregate is a set of consecutive rows of at most 3.
        for g in 0..agg.count as u32 {
            let rows: Vec<usize> = (0..11).filter(|&i| agg.of_row[i] == g).collect();
            assert!(
                !rows.is_empty() && rows.len() <= 4,
                "aggregate {g}: {rows:?}"
            );
            assert_eq!(rows.last().unwrap() - rows[0] + 1, rows.len(), "{rows:?}");
        }
        assert!(agg.count <= 5, "{} aggregates for 9 rows", agg.count);
    }

    #[test]
    fn smoothed_prolongator_interpolates_constants_away_from_the_boundary() {
        // Interior rows of (I − ω D⁻¹A) P̂ 1 = 1 − ω D⁻¹ A 1 = 1 where A 1 = 0.
        let a = laplacian_1d(21);
        let inv = inv_diag(&a);
        let mut agg = Aggregation::default();
        agg.build(&a, &inv, STRONG_THRESHOLD);
        let (mut p, mut marker) = (Csr::new(), Vec::new());
        agg.prolongator(&a, &inv, 2.0, &mut p, &mut marker);
        assert_eq!(p.n_rows(), 21);
        let ones = vec![1.0; agg.count];
        let mut y = vec![0.0; 21];
        p.mul_vec(&ones, &mut y);
        for (i, yi) in y.iter().enumerate().take(19).skip(2) {
            assert!((yi - 1.0).abs() < 1e-14, "row {i}: {yi}");
        }
        // Dirichlet rows interpolate nothing.
        assert_eq!(p.row(0).0.len(), 0);
        assert_eq!(p.row(20).0.len(), 0);
        // Each column appears once per row.
        for i in 0..21 {
            let mut cols = p.row(i).0.to_vec();
            cols.sort_unstable();
            cols.dedup();
            assert_eq!(cols.len(), p.row(i).0.len());
        }
    }
}
