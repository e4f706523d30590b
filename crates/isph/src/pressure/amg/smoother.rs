//! The multigrid smoother: one Gauss–Seidel sweep, parallel over fixed blocks of rows.
//!
//! Each level's rows are split into [`BLOCKS`] blocks of consecutive rows ([`block_size`]).
//! Within a block the sweep is Gauss–Seidel,
//! `x_i ← x_i + (b_i − Σ_j a_ij x_j) / a_ii` in row order (reverse order for the backward sweep),
//! reading the block's own, already updated entries; entries of other blocks are read as they
//! were before the sweep (Jacobi between blocks). This is the "hybrid" Gauss–Seidel of parallel
//! AMG codes (Baker, Falgout, Kolev & Yang 2011, *SIAM J. Sci. Comput.* 33:2864–2887,
//! doi:10.1137/100798806). The blocks are fixed by the row count, not by the threads, so the
//! result is bit-identical at any thread count. The price is convergence: the PPE rows couple
//! about 20 neighbours, and the rows near a block's edge see old values (see [`BLOCKS`]).
//! Repeated entries of a row add up, so the assembly's matrix is smoothed as it is.

use crate::pressure::csr::Csr;
use rayon::prelude::*;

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

/// Rows per block for a level of `n` rows: `n` split into [`BLOCKS`], at least [`MIN_BLOCK`].
pub fn block_size(n: usize) -> usize {
    n.div_ceil(BLOCKS).max(MIN_BLOCK)
}
/// Direction of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sweep {
    /// Rows in increasing order (pre-smoothing).
    Forward,
    /// Rows in decreasing order (post-smoothing: with a forward pre-sweep the cycle is symmetric
    /// for a symmetric matrix).
    Backward,
}

/// One hybrid Gauss–Seidel sweep on `A x = b` (module documentation); `inv_diag[i] = 1 / a_ii`
/// (`0` skips the row), `old` is scratch of `x`'s length. Allocates nothing.
pub fn sweep(a: &Csr, inv_diag: &[f64], b: &[f64], x: &mut [f64], old: &mut [f64], dir: Sweep) {
    let block = block_size(x.len());
    old.par_chunks_mut(block)
        .zip(x.par_chunks(block))
        .for_each(|(o, v)| o.copy_from_slice(v));
    let old = &*old;
    x.par_chunks_mut(block).enumerate().for_each(|(index, xs)| {
        let lo = index * block;
        let hi = lo + xs.len();
        let mut relax = |i: usize| {
            let (cols, vals) = a.row(i);
            let mut s = 0.0;
            for (&j, &v) in cols.iter().zip(vals) {
                let j = j as usize;
                s += v * if (lo..hi).contains(&j) {
                    xs[j - lo]
                } else {
                    old[j]
                };
            }
            xs[i - lo] += (b[i] - s) * inv_diag[i];
        };
        match dir {
            Sweep::Forward => (lo..hi).for_each(&mut relax),
            Sweep::Backward => (lo..hi).rev().for_each(&mut relax),
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let inv = [0.25, 0.25, 0.25];
        let b = [1.0, 2.0, 3.0];
        let mut x = vec![0.0; 3];
        let mut old = vec![0.0; 3];
        sweep(&a, &inv, &b, &mut x, &mut old, Sweep::Forward);
        let x0 = 0.25;
        let x1 = (2.0 + x0) / 4.0;
        let x2 = (3.0 + x1) / 4.0;
        assert_eq!(x, vec![x0, x1, x2]);
        sweep(&a, &inv, &b, &mut x, &mut old, Sweep::Backward);
        let y2 = (3.0 + x1) / 4.0;
        let y1 = (2.0 + x0 + y2) / 4.0;
        let y0 = (1.0 + y1) / 4.0;
        assert_eq!(x, vec![y0, y1, y2]);
    }

    #[test]
    fn blocks_are_coupled_by_the_values_before_the_sweep() {
        // The 1D Laplacian over two blocks: row B reads x_{B-1} from before the sweep.
        let n = 2 * MIN_BLOCK;
        let big = block_size(n);
        assert_eq!(big, MIN_BLOCK);
        let mut a = Csr::new();
        a.clear();
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                a.col.push(j as u32);
                a.val.push(if i == j { 2.0 } else { -1.0 });
            }
            a.finish_row();
        }
        let inv = vec![0.5; n];
        let b = vec![1.0; n];
        let mut x = vec![0.0; n];
        let mut old = vec![0.0; n];
        sweep(&a, &inv, &b, &mut x, &mut old, Sweep::Forward);
        assert_eq!(x[big], 0.5, "first row of block 2 sees zeros of block 1");
        assert_eq!(x[big + 1], (1.0 + 0.5) / 2.0);
        assert!(x[big - 1] > 0.9, "block 1 is serial Gauss–Seidel");
    }
}
