//! Scalar and vector types, and the deterministic reductions every global sum uses.
//!
//! Pair convention used throughout the crate (docs/theory.md §1): `r_ij = r_i − r_j`,
//! `u_ij = u_i − u_j`; `i` is the particle being updated, `j` its neighbour.

use rayon::prelude::*;

/// The one floating-point type of isph (f64: the PPE residual needs it).
pub type Real = f64;

/// A spatial vector in `D` dimensions [m, m s⁻¹, …].
pub type Vector<const D: usize> = nalgebra::SVector<Real, D>;

/// A `D × D` matrix (moment matrices of the corrected gradient).
pub type Matrix<const D: usize> = nalgebra::SMatrix<Real, D, D>;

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

/// Parallel maximum of `f(k)` over `0..n` (order-independent, hence deterministic); `0` for `n = 0`.
pub fn max_by<F>(n: usize, f: F) -> Real
where
    F: Fn(usize) -> Real + Sync,
{
    (0..n).into_par_iter().map(f).reduce(|| 0.0, Real::max)
}
