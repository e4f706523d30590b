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

pub use isph_linalg::reduce::{dot, no_data, par_rows_mut, sum_by, N_PARTIALS};

/// `a × b` in the x–z plane (axes 0 and `D − 1`; the counter-clockwise component) [units of a·b].
pub fn planar_cross<const D: usize>(a: &Vector<D>, b: &Vector<D>) -> Real {
    a[0] * b[D - 1] - a[D - 1] * b[0]
}

/// `x^n` by binary powering, inline: the algorithm of `f64::powi` (compiler-rt's `__powidf2`:
/// multiply into the result at each set bit of `|n|` while squaring `x`, and `1/r` for `n < 0`),
/// hence its bits. `powi` with an exponent known only at run time is a call into that function;
/// in a loop over pairs (the shifting's tensile term `(W/W(Δx))^n`) the call cost more than the
/// product.
#[inline]
pub fn int_pow(x: Real, n: i32) -> Real {
    let (mut a, mut b, mut r) = (x, n, 1.0);
    loop {
        if b & 1 != 0 {
            r *= a;
        }
        b /= 2;
        if b == 0 {
            break;
        }
        a *= a;
    }
    if n < 0 {
        1.0 / r
    } else {
        r
    }
}

/// Parallel maximum of `f(k)` over `0..n` (order-independent, hence deterministic); `0` for `n = 0`.
pub fn max_by<F>(n: usize, f: F) -> Real
where
    F: Fn(usize) -> Real + Sync + Send,
{
    (0..n).into_par_iter().map(f).reduce(|| 0.0, Real::max)
}

/// Serial in-place running sum `v[r] ← v[0] + … + v[r]`: turns `[0, c_0, c_1, …]` into the
/// offsets of rows of lengths `c_0, c_1, …` (the CSR offsets of the neighbour list and the PPE
/// matrix, `usize`; the cell starts of the grid, `u32`).
pub fn accumulate<T: Copy + Default + std::ops::AddAssign>(v: &mut [T]) {
    let mut acc = T::default();
    for x in v {
        acc += *x;
        *x = acc;
    }
}

/// Determinant and inverse of a small `D × D` matrix (`D` = 1, 2 or 3) by cofactors.
///
/// Written out because nalgebra's generic `determinant`/`try_inverse` need dimension bounds that
/// would spread to every signature generic over `D`. The inverse is `None` when `det = 0`.
pub fn det_inverse<const D: usize>(m: &Matrix<D>) -> (Real, Option<Matrix<D>>) {
    let mut inv = Matrix::<D>::zeros();
    let det = match D {
        1 => {
            let d = m[(0, 0)];
            if d != 0.0 {
                inv[(0, 0)] = 1.0 / d;
            }
            d
        }
        2 => {
            let d = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
            if d != 0.0 {
                inv[(0, 0)] = m[(1, 1)] / d;
                inv[(0, 1)] = -m[(0, 1)] / d;
                inv[(1, 0)] = -m[(1, 0)] / d;
                inv[(1, 1)] = m[(0, 0)] / d;
            }
            d
        }
        3 => {
            let c = |r: usize, k: usize| {
                let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
                let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
                m[(r1, k1)] * m[(r2, k2)] - m[(r1, k2)] * m[(r2, k1)]
            };
            let d = m[(0, 0)] * c(0, 0) + m[(0, 1)] * c(0, 1) + m[(0, 2)] * c(0, 2);
            if d != 0.0 {
                for r in 0..3 {
                    for k in 0..3 {
                        inv[(k, r)] = c(r, k) / d;
                    }
                }
            }
            d
        }
        _ => unreachable!("isph supports 1, 2 and 3 dimensions"),
    };
    (det, (det != 0.0).then_some(inv))
}

/// Test helpers shared by the unit tests of several modules.
/// Smallest eigenvalue of a symmetric `D × D` matrix, `D ≤ 3`, in closed form (the 3 × 3 case
/// by the trigonometric method of Smith 1961, Commun. ACM 4:168). Written here because
/// nalgebra's eigen-decomposition needs dimension bounds that a `const D` generic cannot state.
pub fn min_symmetric_eigenvalue<const D: usize>(m: &Matrix<D>) -> Real {
    match D {
        1 => m[(0, 0)],
        2 => {
            let (a, b, d) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
            0.5 * (a + d) - (0.25 * (a - d) * (a - d) + b * b).sqrt()
        }
        3 => {
            let q = m.trace() / 3.0;
            let off = m[(0, 1)].powi(2) + m[(0, 2)].powi(2) + m[(1, 2)].powi(2);
            let diag = (0..3).map(|k| (m[(k, k)] - q).powi(2)).sum::<Real>();
            let p = ((diag + 2.0 * off) / 6.0).sqrt();
            if p <= Real::EPSILON * q.abs().max(1.0) {
                return q;
            }
            let b = (m - Matrix::<D>::identity() * q) / p;
            let half_det: Real = (0.5 * det_inverse(&b).0).clamp(-1.0, 1.0);
            let phi = half_det.acos() / 3.0;
            q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
        }
        _ => panic!("min_symmetric_eigenvalue supports D ≤ 3, got {D}"),
    }
}

#[cfg(test)]
pub(crate) use isph_linalg::testing;

#[cfg(test)]
mod tests {
    #[test]
    fn int_pow_has_the_bits_of_powi() {
        let mut g = testing::Lcg(7);
        for _ in 0..2000 {
            let x = 4.0 * g.uniform() - 2.0;
            for n in -9..=12 {
                assert_eq!(
                    int_pow(x, n).to_bits(),
                    x.powi(std::hint::black_box(n)).to_bits()
                );
            }
        }
        assert_eq!(int_pow(0.0, 0), 1.0);
    }

    use super::*;

    #[test]
    fn min_symmetric_eigenvalue_matches_known_spectra() {
        let m2 = Matrix::<2>::new(2.0, 1.0, 1.0, 2.0);
        assert!((min_symmetric_eigenvalue(&m2) - 1.0).abs() < 1e-12);
        // Eigenvalues 1, 2, 4 rotated by an orthogonal matrix.
        let q = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let m3 = q * Matrix::<3>::from_diagonal(&Vector::<3>::new(4.0, 1.0, 2.0)) * q.transpose();
        assert!((min_symmetric_eigenvalue(&m3) - 1.0).abs() < 1e-10);
        assert_eq!(
            min_symmetric_eigenvalue(&(Matrix::<3>::identity() * 0.5)),
            0.5
        );
    }

    #[test]
    fn small_inverses_are_inverses() {
        let m2 = Matrix::<2>::new(2.0, 0.5, 0.3, 1.5);
        let (d2, i2) = det_inverse(&m2);
        assert!((d2 - (3.0 - 0.15)).abs() < 1e-14);
        assert!((m2 * i2.unwrap() - Matrix::<2>::identity()).norm() < 1e-14);
        let m3 = Matrix::<3>::new(2.0, 0.5, 0.1, 0.3, 1.5, -0.2, 0.4, 0.0, 3.0);
        let (d3, i3) = det_inverse(&m3);
        assert!((d3 - m3.lu().determinant()).abs() < 1e-12);
        assert!((m3 * i3.unwrap() - Matrix::<3>::identity()).norm() < 1e-13);
        assert!(det_inverse(&Matrix::<2>::zeros()).1.is_none());
    }

    #[test]
    fn reductions_do_not_depend_on_thread_count() {
        let a: Vec<Real> = (0..100_003)
            .map(|k| ((k * 7919) % 1000) as Real * 1e-3 + 0.1)
            .collect();
        let d1 = testing::in_pool(1, || dot(&a, &a));
        let d2 = testing::in_pool(2, || dot(&a, &a));
        assert_eq!(d1.to_bits(), d2.to_bits());
        let serial: Real = a.iter().map(|x| x * x).sum();
        assert!((d1 - serial).abs() < 1e-9 * serial);
    }
}
