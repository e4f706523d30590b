//! The multigrid smoother: one Gauss–Seidel sweep, parallel over fixed blocks of rows.
//!
//! Each level's rows are split into at most [`BLOCKS`] blocks of consecutive rows of about equal
//! stored entries ([`Blocks`]).
//! Within a block the sweep is Gauss–Seidel,
//! `x_i ← x_i + (b_i − Σ_j a_ij x_j) / a_ii` in row order (reverse order for the backward sweep),
//! reading the block's own, already updated entries; entries of other blocks are read as they
//! were before the sweep (Jacobi between blocks). This is the "hybrid" Gauss–Seidel of parallel
//! AMG codes (Baker, Falgout, Kolev & Yang 2011, *SIAM J. Sci. Comput.* 33:2864–2887,
//! doi:10.1137/100798806). The blocks are fixed by the matrix, not by the threads, so the
//! result is bit-identical at any thread count. The price is convergence: the PPE rows couple
//! about 20 neighbours, and the rows near a block's edge see old values (see [`BLOCKS`]).
//! Repeated entries of a row add up, so the assembly's matrix is smoothed as it is.

use crate::csr::{sparse_dot, Csr};
use crate::reduce::{no_data, par_rows_mut};
use crate::team::Team;

/// Blocks per level of the hybrid sweep. More blocks let more threads work and cost iterations:
/// on the peer dam break at Δx = 0.01 m (24 832 unknowns, 2 threads) 1, 2, 4, 8 and 16 blocks
/// took 4.7, 5.3, 6.2, 7.4 and 8.2 BiCGSTAB iterations per step, at 100 k unknowns 1, 4 and 16
/// blocks 6.2, 6.9 and 10.9 (docs/theory.md §6.5). Over the whole 0.5 s at 2 threads, 2 / 4 / 8
/// blocks took 9.3 / 11.8 / 16.4 iterations per step and 23.1 / 27.9 / 29.6 s at Δx = 0.02 m,
/// and 2 / 4 blocks 17.7 / 18.6 iterations and 217 / 218–238 s at 0.01 m: four keeps work for
/// four threads at a small cost in iterations.
pub const BLOCKS: usize = 4;

/// Fewest rows in a block (smaller levels have fewer blocks).
pub const MIN_BLOCK: usize = 256;

/// A level with fewer stored entries than this is swept block after block on the calling
/// thread: waking a second thread costs more than the few microseconds such a sweep takes. The
/// result is the same either way (the blocks, not the threads, fix it). At Δx = 0.01 m (first
/// 40 steps, 2 threads, three alternated runs) the second level's sweeps (50–74 k entries) took
/// 0.13–0.15 s in parallel against 0.17–0.19 s on one thread with a bound of 10⁵.
pub const PARALLEL_ENTRIES: usize = 20_000;

/// Direction of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sweep {
    /// Rows in increasing order (pre-smoothing).
    Forward,
    /// Rows in decreasing order (post-smoothing: with a forward pre-sweep the cycle is symmetric
    /// for a symmetric matrix).
    Backward,
}

/// The blocks of one level's rows, and each row's entries inside its own block.
///
/// A level of `n` rows has `min(BLOCKS, ⌈n / MIN_BLOCK⌉)` blocks of consecutive rows, cut where
/// the stored entries reach equal shares of the total, so that each block is about the same
/// work (cutting by rows left the first block, which holds the cheap dummy and wall rows, with a
/// third of the others' entries: a quarter of the rows but 10 % of the work at Δx = 0.01 m).
/// [`Blocks::arrange`] also reorders every row of the matrix in place so that the entries whose
/// column lies in the row's block come first, those left of the diagonal leading (`RowSplit`).
/// The sweep then reads the block's own, updated values and the other blocks' old values in two
/// loops without a test per entry, and [`presmooth`] reads the left part in its sweep and the
/// rest in its residual. Reordering a row leaves the matrix the same; only the order of its sums
/// changes.
#[derive(Debug, Default)]
pub struct Blocks {
    /// First row of each block, then the row count (`count + 1` entries used).
    start: [usize; BLOCKS + 1],
    /// Blocks in use.
    count: usize,
    /// Where the parts of each arranged row end ([`RowSplit`]).
    split: Vec<RowSplit>,
}

/// Where the three parts of an arranged row `i` end: entries `..lower` lie in the row's own
/// block with column `j < i`, `lower..inner` in the own block with `j ≥ i` (the diagonal among
/// them), `inner..` in other blocks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct RowSplit {
    lower: u32,
    inner: u32,
}

impl Blocks {
    /// Cuts `a`'s rows into blocks and arranges each row, its own block's entries first (type
    /// documentation). Allocates only when `a` has more rows than any matrix before.
    pub fn arrange(&mut self, a: &mut Csr) {
        let n = a.n_rows();
        let nnz = a.nnz();
        self.count = n.div_ceil(MIN_BLOCK).clamp(1, BLOCKS);
        self.start = [n; BLOCKS + 1];
        self.start[0] = 0;
        for k in 1..self.count {
            let share = nnz * k / self.count;
            let cut = a.row_ptr[..=n].partition_point(|&p| p < share);
            self.start[k] = cut.clamp(self.start[k - 1], n);
        }
        self.split.clear();
        self.split.resize(n, RowSplit::default());
        let start = &self.start[..=self.count];
        let Csr { row_ptr, col, val } = a;
        par_rows_mut(
            &row_ptr[..],
            col,
            val,
            &mut self.split,
            &|i, cols, vals, split| {
                let block = start.partition_point(|&s| s <= i) - 1;
                let (lo, hi) = (start[block] as u32, start[block + 1] as u32);
                let inner = move_to_front(cols, vals, |j| (lo..hi).contains(&j));
                let (cols, vals) = (&mut cols[..inner], &mut vals[..inner]);
                let lower = move_to_front(cols, vals, |j| (j as usize) < i);
                *split = RowSplit {
                    lower: lower as u32,
                    inner: inner as u32,
                };
            },
        );
    }

    /// Rows of each block in use, in order.
    #[cfg(test)]
    fn ranges(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        self.start[..=self.count].windows(2).map(|w| w[0]..w[1])
    }
}

/// Moves the entries whose column passes `keep` to the front of the row, by swaps (a row
/// already arranged so stays as it is), and returns how many there are.
fn move_to_front(cols: &mut [u32], vals: &mut [f64], keep: impl Fn(u32) -> bool) -> usize {
    let mut k = 0;
    for e in 0..cols.len() {
        if keep(cols[e]) {
            cols.swap(k, e);
            vals.swap(k, e);
            k += 1;
        }
    }
    k
}

/// The system one level's smoother works on: `A x = b` with `a` arranged by `blocks`
/// ([`Blocks::arrange`]) and `inv_diag[i] = 1 / a_ii` (`0` skips the row).
#[derive(Clone, Copy, Debug)]
pub struct System<'a> {
    /// The level's operator.
    pub a: &'a Csr,
    /// Its row blocks.
    pub blocks: &'a Blocks,
    /// `1 / a_ii`, `0` where `a_ii = 0`.
    pub inv_diag: &'a [f64],
    /// The right-hand side.
    pub b: &'a [f64],
}

impl System<'_> {
    /// Whether the level is large enough to sweep its blocks in parallel
    /// ([`PARALLEL_ENTRIES`]).
    fn parallel(&self) -> bool {
        self.a.nnz() >= PARALLEL_ENTRIES
    }

    /// Runs `f(first_row, x_block, y_block)` for each block's rows of two row vectors: on the
    /// team for a large level, else block after block on this thread (the same result).
    fn each_block<T: Send, U: Send>(
        &self,
        team: &Team,
        x: &mut [T],
        y: &mut [U],
        f: impl Fn(usize, &mut [T], &mut [U]) + Sync,
    ) {
        let start = &self.blocks.start;
        let block = |c: usize| start[c]..start[c + 1];
        if self.parallel() {
            team.for_each2(x, y, self.blocks.count, block, |_, lo, xs, ys| {
                f(lo, xs, ys)
            });
        } else {
            for c in 0..self.blocks.count {
                f(start[c], &mut x[block(c)], &mut y[block(c)]);
            }
        }
    }

    /// Runs `f(i, &mut y[i])` for every row: on the team for a large level, else on this
    /// thread.
    fn each_row(&self, team: &Team, y: &mut [f64], f: impl Fn(usize, &mut f64) + Sync) {
        if self.parallel() {
            team.rows(y, f);
        } else {
            y.iter_mut().enumerate().for_each(|(i, v)| f(i, v));
        }
    }
}

/// One hybrid Gauss–Seidel sweep on `system` (module documentation) on `team`; `old` is
/// scratch of `x`'s length. Allocates nothing.
pub fn sweep(team: &Team, system: &System<'_>, x: &mut [f64], old: &mut [f64], dir: Sweep) {
    debug_assert_eq!(system.blocks.split.len(), system.a.n_rows());
    let x_now = &*x;
    system.each_row(team, old, |i, o| *o = x_now[i]);
    relax(team, system, x, old, dir);
}

/// The post-smoothing of a V-cycle: the coarse correction `x ← x + P x_c` and one backward
/// [`sweep`], with the sweep's copy of the old values made in the correction's pass (one pass
/// over `x` fewer). The same bits as `P`'s product added to `x`, then [`sweep`].
pub fn correct_and_postsmooth(
    team: &Team,
    system: &System<'_>,
    (p, coarse_x): (&Csr, &[f64]),
    x: &mut [f64],
    old: &mut [f64],
) {
    debug_assert_eq!(system.blocks.split.len(), system.a.n_rows());
    team.rows2(x, old, |i, x, o| {
        *x += p.row_dot(i, coarse_x);
        *o = *x;
    });
    relax(team, system, x, old, Sweep::Backward);
}

/// The relaxation of [`sweep`], with `old` holding `x` from before it.
fn relax(team: &Team, system: &System<'_>, x: &mut [f64], old: &[f64], dir: Sweep) {
    let System {
        a,
        blocks,
        inv_diag,
        b,
    } = *system;
    let relax_block = |lo: usize, xs: &mut [f64], _: &mut [()]| {
        let hi = lo + xs.len();
        let mut relax = |i: usize| {
            let (cols, vals) = a.row(i);
            let k = blocks.split[i].inner as usize;
            let own = sparse_dot(&cols[..k], &vals[..k], |j, a| a * xs[j as usize - lo]);
            let others = sparse_dot(&cols[k..], &vals[k..], |j, a| a * old[j as usize]);
            xs[i - lo] += (b[i] - (own + others)) * inv_diag[i];
        };
        match dir {
            Sweep::Forward => (lo..hi).for_each(&mut relax),
            Sweep::Backward => (lo..hi).rev().for_each(&mut relax),
        }
    };
    system.each_block(team, x, &mut no_data(old.len()), relax_block);
}

/// The pre-smoothing of a V-cycle: one forward hybrid sweep from `x = 0` ([`sweep`]) and the
/// residual `res = b − A x` after it, in one pass over `a`'s entries instead of the two of a
/// sweep and a residual. From `x = 0` the sweep of row `i` meets zeros everywhere but in the
/// left part of its own block, and that part's sum is kept for the residual:
/// ```text
/// t_i = b_i − Σ_{j<i, own block} a_ij x_j ,   x_i = t_i / a_ii ,
/// res_i = t_i − Σ_{j≥i in the own block, or j in another} a_ij x_j      (the new x)
/// ```
/// `res` is `b − A x` with the additions in another order, exactly so where `a_ii = 0` (the row
/// keeps `x_i = 0`). The blocks fix the result, so it is bit-identical at any thread count.
/// Allocates nothing.
pub fn presmooth(team: &Team, system: &System<'_>, x: &mut [f64], res: &mut [f64]) {
    let System {
        a,
        blocks,
        inv_diag,
        b,
    } = *system;
    debug_assert_eq!(blocks.split.len(), a.n_rows());
    system.each_block(team, x, res, |lo, xs, ts| {
        for k in 0..xs.len() {
            let i = lo + k;
            let (cols, vals) = a.row(i);
            let left = blocks.split[i].lower as usize;
            let t = b[i] - sparse_dot(&cols[..left], &vals[..left], |j, a| a * xs[j as usize - lo]);
            ts[k] = t;
            xs[k] = t * inv_diag[i];
        }
    });
    let x = &*x;
    system.each_row(team, res, |i, t| {
        let (cols, vals) = a.row(i);
        let left = blocks.split[i].lower as usize;
        *t -= sparse_dot(&cols[left..], &vals[left..], |j, a| a * x[j as usize]);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csr::tests::to_dense;

    /// One [`sweep`] of `x` on a team of its own.
    fn sweep_once(system: &System<'_>, x: &mut [f64], dir: Sweep) {
        let mut old = vec![0.0; x.len()];
        crate::team::run(|t| sweep(t, system, x, &mut old, dir));
    }

    /// [`presmooth`] from NaN-filled vectors (every value must be written).
    fn presmoothed(system: &System<'_>) -> (Vec<f64>, Vec<f64>) {
        let n = system.a.n_rows();
        let (mut x, mut res) = (vec![f64::NAN; n], vec![f64::NAN; n]);
        crate::team::run(|t| presmooth(t, system, &mut x, &mut res));
        (x, res)
    }

    /// A forward [`sweep`] from zero, then the residual in a pass of its own.
    fn sweep_then_residual(system: &System<'_>) -> (Vec<f64>, Vec<f64>) {
        let n = system.a.n_rows();
        let (mut x, mut old, mut res) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        crate::team::run(|t| {
            sweep(t, system, &mut x, &mut old, Sweep::Forward);
            crate::krylov::residual(t, system.a, system.b, &x, &mut res);
        });
        (x, res)
    }

    fn sys<'a>(a: &'a Csr, blocks: &'a Blocks, inv_diag: &'a [f64], b: &'a [f64]) -> System<'a> {
        System {
            a,
            blocks,
            inv_diag,
            b,
        }
    }

    /// The 1D Laplacian `[-1, 2, -1]` on `n` rows, each row's entries in column order.
    fn laplacian_1d(n: usize) -> Csr {
        let mut a = Csr::new();
        a.clear();
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                a.col.push(j as u32);
                a.val.push(if i == j { 2.0 } else { -1.0 });
            }
            a.finish_row();
        }
        a
    }

    #[test]
    fn within_one_block_the_sweep_is_serial_gauss_seidel() {
        // 3 × 3 system; one block, so the sweep must equal textbook Gauss–Seidel.
        let mut a = Csr::new();
        a.clear();
        for (cols, vals) in [
            (vec![0, 1], vec![4.0, -1.0]),
            (vec![0, 1, 2, 1], vec![-1.0, 2.0, -1.0, 2.0]), // repeated diagonal: 4 in all
            (vec![1, 2], vec![-1.0, 4.0]),
        ] {
            a.col.extend(cols);
            a.val.extend(vals);
            a.finish_row();
        }
        let mut blocks = Blocks::default();
        blocks.arrange(&mut a);
        assert_eq!(
            blocks
                .ranges()
                .map(|r| (r.start, r.end))
                .collect::<Vec<_>>(),
            [(0, 3)]
        );
        let inv = [0.25, 0.25, 0.25];
        let b = [1.0, 2.0, 3.0];
        let mut x = vec![0.0; 3];
        sweep_once(&sys(&a, &blocks, &inv, &b), &mut x, Sweep::Forward);
        let x0 = 0.25;
        let x1 = (2.0 + x0) / 4.0;
        let x2 = (3.0 + x1) / 4.0;
        assert_eq!(x, vec![x0, x1, x2]);
        sweep_once(&sys(&a, &blocks, &inv, &b), &mut x, Sweep::Backward);
        let y2 = (3.0 + x1) / 4.0;
        let y1 = (2.0 + x0 + y2) / 4.0;
        let y0 = (1.0 + y1) / 4.0;
        assert_eq!(x, vec![y0, y1, y2]);
    }

    #[test]
    fn blocks_are_coupled_by_the_values_before_the_sweep() {
        // The 1D Laplacian over two blocks: row B reads x_{B-1} from before the sweep.
        let n = 2 * MIN_BLOCK;
        let mut a = laplacian_1d(n);
        let mut blocks = Blocks::default();
        blocks.arrange(&mut a);
        let big = MIN_BLOCK;
        assert_eq!(
            blocks
                .ranges()
                .map(|r| (r.start, r.end))
                .collect::<Vec<_>>(),
            [(0, big), (big, n)]
        );
        let inv = vec![0.5; n];
        let b = vec![1.0; n];
        let mut x = vec![0.0; n];
        sweep_once(&sys(&a, &blocks, &inv, &b), &mut x, Sweep::Forward);
        assert_eq!(x[big], 0.5, "first row of block 2 sees zeros of block 1");
        assert_eq!(x[big + 1], (1.0 + 0.5) / 2.0);
        assert!(x[big - 1] > 0.9, "block 1 is serial Gauss–Seidel");
    }

    #[test]
    fn blocks_hold_equal_entries_and_rows_start_with_their_own_block() {
        // A first quarter of one-entry rows (as the PPE's dummy rows are), then 9-entry rows
        // spread over the whole matrix: cut by rows, the first block would hold a tenth of
        // the entries of each other block.
        let n = 4000;
        let mut a = Csr::new();
        a.clear();
        for i in 0..n {
            if i < n / 4 {
                a.col.push(i as u32);
                a.val.push(1.0);
            } else {
                for k in 0..9 {
                    a.col.push(((i + 449 * k) % n) as u32);
                    a.val.push(if k == 0 { 8.0 } else { -1.0 });
                }
            }
            a.finish_row();
        }
        let dense = to_dense(&a, n);
        let mut blocks = Blocks::default();
        blocks.arrange(&mut a);
        let ranges: Vec<_> = blocks.ranges().collect();
        assert_eq!(ranges.len(), BLOCKS);
        let entries: Vec<usize> = ranges
            .iter()
            .map(|r| a.row_ptr[r.end] - a.row_ptr[r.start])
            .collect();
        // Each cut falls at the first row boundary at or past its share, so each block is
        // within one row (9 entries) of a quarter of the entries.
        let share = a.nnz() / BLOCKS;
        assert!(
            entries.iter().all(|&e| e.abs_diff(share) <= 9),
            "entries per block {entries:?}, a quarter {share}"
        );
        assert_eq!(to_dense(&a, n), dense, "arranging keeps the matrix");
        for (b, rows) in ranges.iter().enumerate() {
            for i in rows.clone() {
                let (cols, _) = a.row(i);
                let RowSplit { lower, inner } = blocks.split[i];
                let (lower, inner) = (lower as usize, inner as usize);
                let own = |&j: &u32| rows.contains(&(j as usize));
                assert!(cols[..lower].iter().all(|&j| (j as usize) < i), "row {i}");
                assert!(
                    cols[lower..inner].iter().all(|&j| j as usize >= i),
                    "row {i}"
                );
                assert!(cols[..inner].iter().all(own), "block {b}, row {i}");
                assert!(!cols[inner..].iter().any(own), "block {b}, row {i}");
            }
        }
        // Arranging an arranged matrix changes nothing.
        let arranged = a.clone();
        blocks.arrange(&mut a);
        assert_eq!(a, arranged);
    }

    #[test]
    fn large_levels_sweep_the_same_bits_at_any_thread_count() {
        let n = PARALLEL_ENTRIES / 2;
        let mut a = laplacian_1d(n);
        let mut blocks = Blocks::default();
        blocks.arrange(&mut a);
        assert!(a.nnz() >= PARALLEL_ENTRIES, "the parallel path runs");
        let inv = vec![0.5; n];
        let b: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0)
            .collect();
        let run = |threads: usize| {
            crate::testing::in_pool(threads, || {
                let mut x = vec![0.0; n];
                sweep_once(&sys(&a, &blocks, &inv, &b), &mut x, Sweep::Forward);
                sweep_once(&sys(&a, &blocks, &inv, &b), &mut x, Sweep::Backward);
                x
            })
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(3));
    }

    #[test]
    fn presmoothing_is_a_sweep_from_zero_and_its_residual() {
        // A non-symmetric 2D-like matrix over four blocks (parallel path), its columns in no
        // order, one row with a zero diagonal (skipped, x_i = 0) and one with two diagonal
        // entries.
        let n = 4 * PARALLEL_ENTRIES / 9;
        let mut a = Csr::new();
        a.clear();
        for i in 0..n {
            if i == 7 {
                a.col.extend([3, 9]);
                a.val.extend([0.5, -0.25]);
            } else {
                for k in [0, 449, 1, n - 1, 97, n - 97, 2] {
                    let j = (i + k) % n;
                    a.col.push(j as u32);
                    a.val.push(if k == 0 {
                        9.0
                    } else {
                        -1.0 - 0.1 * (k % 3) as f64
                    });
                }
                if i == 11 {
                    a.col.push(11);
                    a.val.push(2.0);
                }
            }
            a.finish_row();
        }
        let mut blocks = Blocks::default();
        blocks.arrange(&mut a);
        assert_eq!(blocks.count, BLOCKS);
        assert!(a.nnz() >= PARALLEL_ENTRIES, "the parallel path runs");
        let inv: Vec<f64> = (0..n)
            .map(|i| match a.diagonal(i) {
                0.0 => 0.0,
                d => 1.0 / d,
            })
            .collect();
        let b: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 1000) as f64 / 500.0 - 1.0)
            .collect();
        let system = sys(&a, &blocks, &inv, &b);
        let on = |threads| crate::testing::in_pool(threads, || presmoothed(&system));
        let (x, res) = on(2);
        let (x_ref, res_ref) = sweep_then_residual(&system);
        assert_eq!(x, x_ref, "the sweep from zero");
        assert_eq!(x[7], 0.0);
        // The same sums in another order: rounding of the terms, about 10 of size 1 a row.
        let scale = b.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for i in 0..n {
            assert!(
                (res[i] - res_ref[i]).abs() <= 1e-14 * scale,
                "row {i}: {} against {}",
                res[i],
                res_ref[i]
            );
        }
        assert_eq!(res[7], res_ref[7], "a skipped row's residual");
        assert!(res.iter().any(|&r| r != 0.0));
        let one = on(1);
        assert_eq!(one, on(3));
        assert_eq!(one, (x, res));
        // Small levels run serially, with the same result.
        let m = 3 * MIN_BLOCK;
        let mut small = laplacian_1d(m);
        let mut small_blocks = Blocks::default();
        small_blocks.arrange(&mut small);
        assert!(small.nnz() < PARALLEL_ENTRIES);
        let (inv, b) = (vec![0.5; m], vec![1.0; m]);
        let system = sys(&small, &small_blocks, &inv, &b);
        let ((x, res), (x_ref, res_ref)) = (presmoothed(&system), sweep_then_residual(&system));
        assert_eq!(x, x_ref);
        assert!(res
            .iter()
            .zip(&res_ref)
            .all(|(r, q)| (r - q).abs() <= 1e-15));
    }
}
