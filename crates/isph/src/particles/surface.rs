//! The piece of a solid's surface that a wall particle stands for, kept as first moments about the
//! particle so that a body's load is exact for a pressure that varies linearly over each piece
//! (docs/theory.md §12.2, eq. 12.2b).
//!
//! A wall particle at `r_w` stands for surface pieces `k` of size `ΔA_k` (a length in 2D), outward
//! unit normal `n_k` and centre `r_w + d_k`. With the pressure carried from the particle to each
//! centre by the wall's momentum balance, `P_k = P_w + ρ0 a·d_k` (`a = g − U̇`), the midpoint rule
//! on each piece gives the force and the moment about a point `c`
//!
//! ```text
//! F_w = −Σ_k ΔA_k n_k P_k = −P_w s − ρ0 T a,
//! M_w = Σ_k (r_w + d_k − c) × (−ΔA_k n_k P_k) = (r_w − c) × F_w − P_w q − ρ0 a·Q,
//! s = Σ_k ΔA_k n_k,  T = Σ_k ΔA_k n_k d_kᵀ,  q = Σ_k ΔA_k d_k × n_k,  Q = Σ_k ΔA_k (d_k × n_k) d_k,
//! ```
//!
//! exact for hydrostatics when the pieces tile the surface. `×` is the planar cross product of
//! the x–z components (bodies move in that plane). One piece centred half a spacing outward,
//! `d = (Δx/2) n`, has `q = 0` and `Q = 0`; a corner particle's pieces on its two faces do not.

use crate::math::{planar_cross as cross, Matrix, Real, Vector};

/// First moments of a wall particle's surface pieces about the particle (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceMoments<const D: usize> {
    /// `T = Σ_k ΔA_k n_k d_kᵀ` [m^D].
    pub first: Matrix<D>,
    /// `q = Σ_k ΔA_k d_k × n_k` [m^D].
    pub twist: Real,
    /// `Q = Σ_k ΔA_k (d_k × n_k) d_k` [m^(D+1)].
    pub twist_arm: Vector<D>,
}

impl<const D: usize> Default for SurfaceMoments<D> {
    fn default() -> Self {
        Self {
            first: Matrix::<D>::zeros(),
            twist: 0.0,
            twist_arm: Vector::<D>::zeros(),
        }
    }
}

impl<const D: usize> SurfaceMoments<D> {
    /// Adds a piece of size `area` [m^(D−1)], outward unit normal `normal`, centred at `offset`
    /// \[m\] from the particle.
    pub fn add(&mut self, area: Real, normal: &Vector<D>, offset: &Vector<D>) {
        let twist = area * cross(offset, normal);
        self.first += normal * offset.transpose() * area;
        self.twist += twist;
        self.twist_arm += offset * twist;
    }

    /// The moments of one piece of `area` with `normal`, centred half a spacing `dx` outward.
    pub fn face(area: Real, normal: &Vector<D>, dx: Real) -> Self {
        let mut m = Self::default();
        m.add(area, normal, &(normal * (0.5 * dx)));
        m
    }

    /// The moments turned by `rotation` (a rotation matrix): `R T Rᵀ`, `q`, `R Q`.
    pub fn rotated(&self, rotation: &Matrix<D>) -> Self {
        Self {
            first: rotation * self.first * rotation.transpose(),
            twist: self.twist,
            twist_arm: rotation * self.twist_arm,
        }
    }

    /// The same moments in `D2` dimensions, the x–z plane mapped to axes 0 and `D2 − 1`.
    pub fn lift<const D2: usize>(&self) -> SurfaceMoments<D2> {
        let axis = |c: usize, d: usize| if c == 0 { 0 } else { d - 1 };
        let mut out = SurfaceMoments::<D2>::default();
        for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            out.first[(axis(i, D2), axis(j, D2))] = self.first[(axis(i, D), axis(j, D))];
        }
        out.twist = self.twist;
        out.twist_arm[0] = self.twist_arm[0];
        out.twist_arm[D2 - 1] = self.twist_arm[D - 1];
        out
    }

    /// Pressure force and its moment about the particle of the pieces under the pressure
    /// `P_w` \[Pa\] at the particle, carried to each piece by `ρ0 a`: `(−P_w s − ρ0 T a,
    /// −P_w q − ρ0 a·Q)` for the surface vector `s` \[N/m^(3−D), N m/m^(3−D)\].
    pub fn load(
        &self,
        surface: &Vector<D>,
        pressure: Real,
        rest_density: Real,
        a: &Vector<D>,
    ) -> (Vector<D>, Real) {
        (
            -surface * pressure - self.first * a * rest_density,
            -pressure * self.twist - rest_density * a.dot(&self.twist_arm),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of side `l` as four faces of one particle at its centre: a linear pressure gives
    /// the exact force (buoyancy `ρ g l²`) and no moment about the centre; a square corner piece
    /// pair reproduces the force and moment of its two faces under a linear field.
    #[test]
    fn pieces_integrate_a_linear_pressure_exactly() {
        let (l, rho, g) = (0.3, 1000.0, 9.81);
        let a = Vector::<2>::new(0.0, -g);
        let mut m = SurfaceMoments::<2>::default();
        let mut s = Vector::<2>::zeros();
        for n in [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]] {
            let n = Vector::<2>::new(n[0], n[1]);
            m.add(l, &n, &(n * (0.5 * l)));
            s += n * l;
        }
        let (f, moment) = m.load(&s, 2000.0, rho, &a);
        assert!(
            (f - Vector::<2>::new(0.0, rho * g * l * l)).norm() < 1e-9,
            "{f}"
        );
        assert!(moment.abs() < 1e-12);
        // Two faces of a corner, pieces of length 1 centred at (0.5, 0) on the bottom (normal −z)
        // and (0, 0.5) on the side (normal −x), about the corner: under P = 1 + z (a = (0, 1)
        // with ρ0 = 1) the bottom carries F = (0, 1) at x = 0.5, the side F = (1.5, 0) at
        // z = 0.5 (its mean pressure), so M = 0.5 · 1 − 0.5 · 1.5 = −0.25.
        let mut c = SurfaceMoments::<2>::default();
        let (down, left) = (Vector::<2>::new(0.0, -1.0), Vector::<2>::new(-1.0, 0.0));
        c.add(1.0, &down, &Vector::<2>::new(0.5, 0.0));
        c.add(1.0, &left, &Vector::<2>::new(0.0, 0.5));
        let (f, moment) = c.load(&(down + left), 1.0, 1.0, &Vector::<2>::new(0.0, 1.0));
        assert!((f - Vector::<2>::new(1.5, 1.0)).norm() < 1e-12, "{f}");
        assert!((moment + 0.25).abs() < 1e-12, "{moment}");
    }

    #[test]
    fn rotation_and_lift_keep_the_load() {
        let mut m = SurfaceMoments::<2>::default();
        m.add(
            0.02,
            &Vector::<2>::new(0.0, -1.0),
            &Vector::<2>::new(0.004, -0.01),
        );
        m.add(
            0.01,
            &Vector::<2>::new(-1.0, 0.0),
            &Vector::<2>::new(-0.01, 0.003),
        );
        let s = Vector::<2>::new(-0.01, -0.02);
        let a = Vector::<2>::new(0.3, -9.81);
        let (t, c) = (0.3_f64.sin(), 0.3_f64.cos());
        let r = Matrix::<2>::new(c, -t, t, c);
        let (f, moment) = m.load(&s, 150.0, 1000.0, &a);
        let (fr, mr) = m.rotated(&r).load(&(r * s), 150.0, 1000.0, &(r * a));
        assert!((fr - r * f).norm() < 1e-9 && (mr - moment).abs() < 1e-9);
        let l = m.lift::<3>();
        let (f3, m3) = l.load(
            &Vector::<3>::new(s[0], 0.0, s[1]),
            150.0,
            1000.0,
            &Vector::<3>::new(a[0], 0.0, a[1]),
        );
        assert!((f3[0] - f[0]).abs() < 1e-12 && (f3[2] - f[1]).abs() < 1e-12);
        assert!((m3 - moment).abs() < 1e-12);
    }
}
