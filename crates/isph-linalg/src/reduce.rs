//! Deterministic parallel reductions and row loops, shared by the solver and the physics.
//!
//! Every global sum of isph goes through [`sum_by`] or [`dot`] (or the team's sums, which use
//! the same blocks), so that a result does not depend on the number of threads.

use rayon::prelude::*;

/// The one floating-point type of the crate.
type Real = f64;

/// Number of partial sums of every parallel reduction.
///
/// A reduction over `n` items splits them into `N_PARTIALS` contiguous blocks, sums each block
/// serially, then adds the partials in block order. The split depends on `n` only, so a reduction
/// gives the same bits at any thread count (a plain `par_iter().sum()` follows work stealing and
/// does not), and the partials live on the stack, so it allocates nothing.
pub const N_PARTIALS: usize = 64;

/// Deterministic parallel map-reduce over `0..n`: `Σ_k f(k)` in fixed block order
/// (see [`N_PARTIALS`]).
pub fn sum_by<F>(n: usize, f: F) -> Real
where
    F: Fn(usize) -> Real + Sync,
{
    let block = n.div_ceil(N_PARTIALS).max(1);
    let mut partial = [0.0; N_PARTIALS];
    partial.par_iter_mut().enumerate().for_each(|(c, p)| {
        let lo = (c * block).min(n);
        let hi = (lo + block).min(n);
        *p = (lo..hi).map(&f).sum::<Real>();
    });
    partial.iter().sum()
}

/// Deterministic parallel dot product `Σ_k a_k b_k` (fixed block order, see [`N_PARTIALS`]).
pub fn dot(a: &[Real], b: &[Real]) -> Real {
    debug_assert_eq!(a.len(), b.len());
    sum_by(a.len(), |k| a[k] * b[k])
}

/// `n` units, to fill a per-element slot that a kernel does not need (the per-row data of
/// [`par_rows_mut`], the second slice of a two-slice team phase): `()` takes no memory, so this
/// allocates nothing.
pub fn no_data(n: usize) -> Vec<()> {
    vec![(); n]
}

/// Runs `f(row, a_row, b_row, per_row)` in parallel over the rows of two arrays laid out in
/// compressed-row form (`offsets[r]..offsets[r + 1]` is row `r`), handing each row its own
/// disjoint mutable slices and its own element of `per_row`. Rows are split recursively with
/// `rayon::join`, so nothing is allocated and each row is written by exactly one task (gather,
/// never scatter).
pub fn par_rows_mut<A, B, C, F>(
    offsets: &[usize],
    a: &mut [A],
    b: &mut [B],
    per_row: &mut [C],
    f: &F,
) where
    A: Send,
    B: Send,
    C: Send,
    F: Fn(usize, &mut [A], &mut [B], &mut C) + Sync,
{
    struct Rows<'s, A, B, C> {
        a: &'s mut [A],
        b: &'s mut [B],
        c: &'s mut [C],
    }
    fn split<A: Send, B: Send, C: Send, F: Fn(usize, &mut [A], &mut [B], &mut C) + Sync>(
        offsets: &[usize],
        lo: usize,
        hi: usize,
        rows: Rows<'_, A, B, C>,
        f: &F,
    ) {
        const SERIAL_ROWS: usize = 256;
        if hi - lo <= SERIAL_ROWS {
            let (mut a, mut b) = (rows.a, rows.b);
            for (r, c) in (lo..hi).zip(rows.c.iter_mut()) {
                let len = offsets[r + 1] - offsets[r];
                let (ra, rest_a) = a.split_at_mut(len);
                let (rb, rest_b) = b.split_at_mut(len);
                f(r, ra, rb, c);
                a = rest_a;
                b = rest_b;
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let cut = offsets[mid] - offsets[lo];
        let (a_lo, a_hi) = rows.a.split_at_mut(cut);
        let (b_lo, b_hi) = rows.b.split_at_mut(cut);
        let (c_lo, c_hi) = rows.c.split_at_mut(mid - lo);
        rayon::join(
            || {
                split(
                    offsets,
                    lo,
                    mid,
                    Rows {
                        a: a_lo,
                        b: b_lo,
                        c: c_lo,
                    },
                    f,
                )
            },
            || {
                split(
                    offsets,
                    mid,
                    hi,
                    Rows {
                        a: a_hi,
                        b: b_hi,
                        c: c_hi,
                    },
                    f,
                )
            },
        );
    }
    let n_rows = offsets.len().saturating_sub(1);
    if n_rows == 0 {
        return;
    }
    let len = offsets[n_rows] - offsets[0];
    let rows = Rows {
        a: &mut a[..len],
        b: &mut b[..len],
        c: &mut per_row[..n_rows],
    };
    split(offsets, 0, n_rows, rows, f);
}
