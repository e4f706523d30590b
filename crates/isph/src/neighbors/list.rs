//! Compressed (CSR) neighbour list with cached pair geometry.

use super::CellGrid;
use crate::math::{accumulate, no_data, par_rows_mut, Real, Vector};
use crate::sph::kernel::Kernel;
use rayon::prelude::*;
use std::ops::Range;

/// Geometry of one pair `(i, j)` as the operators read it (theory.md §1): `r_ij = r_i − r_j`,
/// `W_ij`, and the factor `F_ij = (dW/dr)/r` so that `∇_i W_ij = F_ij r_ij`.
///
/// Made on the fly by [`Row::iter`]: `r_ij` is the f64 difference of the positions the list was
/// last evaluated at (so `r_ji = −r_ij` exactly), `W_ij` and `F_ij` come from the list's f32
/// store. Only the kernel values are stored, 8 bytes a pair in any dimension: storing `r_ij` too
/// took 16 bytes a pair in 2D, and the pairs are the largest array of a run (about 19 a
/// particle, issue 5), while the positions cost 16 bytes a particle. The relative error of `W_ij`
/// and `F_ij` is at most 2⁻²⁴ ≈ 6·10⁻⁸ (docs/theory.md §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGeometry<const D: usize> {
    /// `r_ij = r_i − r_j` [m].
    r_ij: Vector<D>,
    /// Kernel value `W_ij` [m⁻ᴰ] (zero beyond the support `2h`, i.e. inside the skin).
    w: Real,
    /// `F_ij = W'(r_ij)/r_ij` [m⁻ᴰ⁻²].
    f: Real,
}

impl<const D: usize> PairGeometry<D> {
    /// `r_ij = r_i − r_j` \[m\].
    #[inline]
    pub fn r_ij(&self) -> Vector<D> {
        self.r_ij
    }

    /// Kernel value `W_ij` [m⁻ᴰ].
    #[inline]
    pub fn w(&self) -> Real {
        self.w
    }

    /// `F_ij = W'(r_ij)/r_ij` [m⁻ᴰ⁻²]; `∇_i W_ij = F_ij r_ij`.
    #[inline]
    pub fn f(&self) -> Real {
        self.f
    }

    /// Kernel gradient `∇_i W_ij` [m⁻ᴰ⁻¹].
    #[inline]
    pub fn grad(&self) -> Vector<D> {
        self.r_ij * self.f
    }

    /// Squared distance `r_ij²` \[m²\].
    #[inline]
    pub fn r2(&self) -> Real {
        self.r_ij.norm_squared()
    }
}

/// The stored part of a pair: `W_ij` and `F_ij` rounded to f32 ([`PairGeometry`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct KernelValues {
    w: f32,
    f: f32,
}

impl KernelValues {
    /// `W(r)` and `W'(r)/r` of `kernel` at the separation `r_ij` [m].
    fn new<const D: usize>(kernel: &Kernel<D>, r_ij: &Vector<D>) -> Self {
        let (w, f) = kernel.value_and_factor(r_ij.norm());
        Self {
            w: w as f32,
            f: f as f32,
        }
    }
}

/// The pairs of one particle `i` ([`NeighborList::row`]).
#[derive(Clone, Copy, Debug)]
pub struct Row<'a, const D: usize> {
    i: usize,
    js: &'a [u32],
    values: &'a [KernelValues],
    at: &'a [Vector<D>],
}

impl<'a, const D: usize> Row<'a, D> {
    /// The neighbours `j`, in the list's order.
    pub fn js(&self) -> &'a [u32] {
        self.js
    }

    /// Each neighbour `j` with the pair's geometry, in the list's order.
    #[inline]
    pub fn iter(&self) -> impl Iterator<Item = (usize, PairGeometry<D>)> + 'a {
        let (r_i, at) = (self.at[self.i], self.at);
        self.js.iter().zip(self.values).map(move |(&j, v)| {
            let j = j as usize;
            let geometry = PairGeometry {
                r_ij: r_i - at[j],
                w: Real::from(v.w),
                f: Real::from(v.f),
            };
            (j, geometry)
        })
    }

    /// Number of neighbours.
    pub fn len(&self) -> usize {
        self.js.len()
    }

    /// Whether the particle has no neighbour.
    pub fn is_empty(&self) -> bool {
        self.js.is_empty()
    }
}

/// Neighbours `j ≠ i` within the search radius `2h + skin` of every particle `i`, in CSR form.
///
/// Rows are filled per particle (gather), in the fixed cell order of the grid, so the list is the
/// same at any thread count. The pair geometry can be re-evaluated at other positions (`r*`,
/// `r^{n+1}`) without a new search while no particle has moved half the skin since the search:
/// then no pair that was farther apart than `2h + skin` can have come within `2h`. [`Self::evaluate`]
/// checks that (Verlet's displacement criterion) and searches again where it fails.
#[derive(Clone, Debug, Default)]
pub struct NeighborList<const D: usize> {
    offsets: Vec<usize>,
    j: Vec<u32>,
    values: Vec<KernelValues>,
    /// The positions of the last evaluation (or search): `r_ij = at[i] − at[j]`.
    at: Vec<Vector<D>>,
    grid: CellGrid<D>,
    radius: Real,
    /// The kernel support `2h` of the last search [m]; `radius − support` is the skin.
    support: Real,
    /// Searches [`Self::evaluate`] had to repeat because a particle moved too far.
    guard_searches: usize,
}

impl<const D: usize> NeighborList<D> {
    /// Searches all pairs within `radius` \[m\] at `positions` and evaluates their geometry there.
    pub fn build(&mut self, kernel: &Kernel<D>, positions: &[Vector<D>], radius: Real) {
        self.radius = radius;
        self.support = kernel.support();
        assert!(radius > 0.0, "neighbour search radius {radius} m");
        self.grid.build(positions, radius);
        let r2max = radius * radius;
        let grid = &self.grid;
        // Pair counts into `offsets[1..]`, then summed in place into the row offsets. The
        // candidates are read in runs of the grid's cell-ordered f32 positions `a`, and a pair
        // is one when `|a_i − a_j| < radius` (in f64, on the rounded positions: the same test
        // both ways, and the one the guard of `evaluate` is measured against); `i` itself, at
        // distance 0, is one of the candidates, unless its position is not a number (then no
        // distance passes the test, and the particle has no pairs; the step's checks name it).
        let sorted = grid.sorted();
        let at = grid.sorted_positions();
        self.offsets.clear();
        self.offsets.resize(positions.len() + 1, 0);
        self.offsets[1..]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, c)| {
                let a_i = rounded(&positions[i]);
                let mut n = 0;
                grid.for_each_run(&positions[i], |run| {
                    n += at[run]
                        .iter()
                        .filter(|a_j| (a_i - a_j.cast::<Real>()).norm_squared() < r2max)
                        .count();
                });
                *c = n.saturating_sub(1);
            });
        accumulate(&mut self.offsets);
        let nnz = *self.offsets.last().unwrap_or(&0);
        self.j.resize(nnz, 0);
        self.values.resize(nnz, KernelValues::default());
        self.at.clear();
        self.at.extend_from_slice(positions);
        par_rows_mut(
            &self.offsets,
            &mut self.j,
            &mut self.values,
            &mut no_data(positions.len()),
            &|i, js, values, _| {
                // Every candidate is written at the next free place and kept only if it is a
                // pair, so the loop has no branch on the geometry (once the particles have left
                // their lattice, such a branch is mispredicted often); the kernel values follow
                // in a loop of their own.
                let a_i = rounded(&positions[i]);
                let mut k = 0;
                grid.for_each_run(&positions[i], |run| {
                    for (&j, a_j) in sorted[run.clone()].iter().zip(&at[run]) {
                        let pair =
                            ((a_i - a_j.cast::<Real>()).norm_squared() < r2max) & (j as usize != i);
                        if k < js.len() {
                            js[k] = j;
                        }
                        k += usize::from(pair);
                    }
                });
                for (v, &j) in values.iter_mut().zip(js.iter()) {
                    *v = KernelValues::new(kernel, &(positions[i] - positions[j as usize]));
                }
            },
        );
    }

    /// Re-evaluates `r_ij`, `W_ij`, `F_ij` of every cached pair at `positions`, the same particles
    /// as the last search. If a particle has moved by `skin / 2` or more since then, the list
    /// could miss a pair within `2h`, so it is searched again at `positions` (same radius) and
    /// `true` is returned. The rows then change; callers evaluate before they read them.
    pub fn evaluate(&mut self, kernel: &Kernel<D>, positions: &[Vector<D>]) -> bool {
        debug_assert_eq!(positions.len(), self.grid.sorted().len());
        // The largest move since the search, from the rounded positions `a` the search tested:
        // two particles within 2h now were within 2h + |r_i − a_i| + |r_j − a_j| of each other
        // there, under the radius while every move is under half the skin.
        let (sorted, searched) = (self.grid.sorted(), self.grid.sorted_positions());
        // The largest squared move, then one square root (monotonic, so the same value as the
        // largest move).
        let moved = sorted
            .par_iter()
            .zip(searched.par_iter())
            .map(|(&k, a)| (positions[k as usize] - a.cast::<Real>()).norm_squared())
            .reduce(|| 0.0, Real::max)
            .sqrt();
        let half_skin = 0.5 * (self.radius - self.support);
        if moved >= half_skin {
            self.guard_searches += 1;
            self.build(kernel, positions, self.radius);
            return true;
        }
        self.at.copy_from_slice(positions);
        par_rows_mut(
            &self.offsets,
            &mut self.j,
            &mut self.values,
            &mut no_data(positions.len()),
            &|i, js, values, _| {
                for (v, &j) in values.iter_mut().zip(js.iter()) {
                    *v = KernelValues::new(kernel, &(positions[i] - positions[j as usize]));
                }
            },
        );
        false
    }

    /// Searches that [`Self::evaluate`] repeated because a particle had moved half the skin.
    pub fn guard_searches(&self) -> usize {
        self.guard_searches
    }

    /// Search radius of the last build \[m\].
    pub fn radius(&self) -> Real {
        self.radius
    }

    /// The neighbours of particle `i` and their pair geometry.
    #[inline]
    pub fn row(&self, i: usize) -> Row<'_, D> {
        let r = self.offsets[i]..self.offsets[i + 1];
        Row {
            i,
            js: &self.j[r.clone()],
            values: &self.values[r],
            at: &self.at,
        }
    }

    /// Number of rows (particles).
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether the list has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row offsets (CSR): row `i` is `offsets()[i]..offsets()[i + 1]`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Total number of stored pairs (both `(i, j)` and `(j, i)` are stored).
    pub fn n_pairs(&self) -> usize {
        self.j.len()
    }

    /// The cell grid of the last build (for point queries by probes).
    pub fn grid(&self) -> &CellGrid<D> {
        &self.grid
    }

    /// Writes into `order` the cell order of the particles in `range`, as indices local to the
    /// range (the permutation for [`crate::particles::Particles::reorder_fluid`]).
    pub fn cell_order(&self, range: Range<usize>, order: &mut Vec<u32>) {
        order.clear();
        order.extend(
            self.grid
                .sorted()
                .iter()
                .filter(|&&k| range.contains(&(k as usize)))
                .map(|&k| k - range.start as u32),
        );
    }
}

/// `r` rounded to f32, as the grid stores it, back in f64 (exactly).
fn rounded<const D: usize>(r: &Vector<D>) -> Vector<D> {
    r.cast::<f32>().cast::<Real>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, Knuth's constants).
    fn lcg(state: &mut u64) -> Real {
        let mut g = crate::math::testing::Lcg(*state);
        let v = g.uniform();
        *state = g.0;
        v
    }

    fn brute_force<const D: usize>(positions: &[Vector<D>], radius: Real) -> Vec<Vec<u32>> {
        (0..positions.len())
            .map(|i| {
                (0..positions.len())
                    .filter(|&j| j != i && (positions[i] - positions[j]).norm() < radius)
                    .map(|j| j as u32)
                    .collect()
            })
            .collect()
    }

    fn check<const D: usize>(positions: &[Vector<D>], radius: Real) {
        let kernel = Kernel::<D>::new(radius / 2.0);
        let mut list = NeighborList::<D>::default();
        list.build(&kernel, positions, radius);
        let expected = brute_force(positions, radius);
        for (i, exp) in expected.iter().enumerate() {
            let mut got = list.row(i).js().to_vec();
            got.sort_unstable();
            assert_eq!(&got, exp, "row {i}");
            for (j, g) in list.row(i).iter() {
                let r_ij = positions[i] - positions[j];
                assert_eq!(g.r_ij(), r_ij);
                assert_eq!(g.w(), Real::from(kernel.value(r_ij.norm()) as f32));
                let (_, back) = list.row(j).iter().find(|&(k, _)| k == i).unwrap();
                assert_eq!(back.r_ij(), -g.r_ij(), "r_ji = -r_ij exactly");
                assert_eq!((back.w(), back.f()), (g.w(), g.f()));
            }
        }
    }

    fn random_positions<const D: usize>(n: usize, extent: Real, seed: u64) -> Vec<Vector<D>> {
        let mut s = seed;
        (0..n)
            .map(|_| Vector::<D>::from_fn(|_, _| extent * lcg(&mut s)))
            .collect()
    }

    #[test]
    fn list_equals_brute_force_in_2d_and_3d() {
        check(&random_positions::<2>(600, 1.0, 7), 0.09);
        check(&random_positions::<3>(500, 1.0, 11), 0.2);
    }

    /// A position that is not a number has no pairs (every distance to it fails the test) and
    /// takes none from the others: the list is the brute-force one without it.
    #[test]
    fn a_non_finite_position_has_no_pairs() {
        let mut positions = random_positions::<2>(600, 1.0, 7);
        positions[42].y = Real::NAN;
        check(&positions, 0.09);
    }

    #[test]
    fn list_equals_brute_force_after_reordering() {
        let mut positions = random_positions::<2>(700, 1.0, 3);
        let kernel = Kernel::<2>::new(0.04);
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &positions, 0.08);
        let mut order = Vec::new();
        list.cell_order(0..positions.len(), &mut order);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(
            seen,
            (0..700).collect::<Vec<u32>>(),
            "cell order is a permutation"
        );
        positions = order.iter().map(|&k| positions[k as usize]).collect();
        check(&positions, 0.08);
    }

    #[test]
    fn a_move_of_half_the_skin_searches_again() {
        let positions = random_positions::<2>(400, 1.0, 8);
        let kernel = Kernel::<2>::new(0.05); // support 0.1, skin 0.02
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &positions, 0.12);
        let mut moved = positions.clone();
        moved[17].x += 0.0099;
        assert!(
            !list.evaluate(&kernel, &moved),
            "under half the skin: no search"
        );
        moved[17].x += 0.0002;
        assert!(
            list.evaluate(&kernel, &moved),
            "half the skin: searched again"
        );
        assert_eq!(list.guard_searches(), 1);
        // Particle 17 moved 0.0101 and another could move as far towards it: only a new
        // search is sure to hold every pair within 2h.
        let expected = brute_force(&moved, 0.12);
        let mut got = list.row(17).js().to_vec();
        got.sort_unstable();
        assert_eq!(got, expected[17]);
    }

    #[test]
    fn evaluate_matches_a_fresh_build_at_moved_positions() {
        let positions = random_positions::<2>(400, 1.0, 5);
        let kernel = Kernel::<2>::new(0.05);
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &positions, 0.12);
        let mut s = 99;
        let moved: Vec<Vector<2>> = positions
            .iter()
            .map(|p| p + Vector::<2>::from_fn(|_, _| 0.005 * (lcg(&mut s) - 0.5)))
            .collect();
        list.evaluate(&kernel, &moved);
        for i in 0..moved.len() {
            for (j, g) in list.row(i).iter() {
                let r_ij = moved[i] - moved[j];
                assert_eq!(g.r_ij(), r_ij);
                assert_eq!(g.f(), Real::from(KernelValues::new(&kernel, &r_ij).f));
            }
        }
    }

    #[test]
    fn a_list_evaluated_over_many_moves_holds_every_pair_within_the_support() {
        // Random walks of 0.004 per move against a half skin of 0.01: the list is evaluated for a
        // few moves, searched again when the guard fails, and never misses a pair within 2h.
        let mut positions = random_positions::<2>(400, 1.0, 3);
        let kernel = Kernel::<2>::new(0.05); // support 0.1, skin 0.02
        let mut list = NeighborList::<2>::default();
        list.build(&kernel, &positions, 0.12);
        let mut s = 41;
        let mut searched = 0;
        for _ in 0..40 {
            for p in positions.iter_mut() {
                *p += Vector::<2>::from_fn(|_, _| 0.004 * (lcg(&mut s) - 0.5));
            }
            searched += usize::from(list.evaluate(&kernel, &positions));
            let within = brute_force(&positions, kernel.support());
            for (i, exp) in within.iter().enumerate() {
                let got = list.row(i).js();
                assert!(exp.iter().all(|j| got.contains(j)), "row {i} misses a pair");
            }
        }
        assert!(
            searched > 0 && searched < 40,
            "{searched} searches in 40 moves"
        );
        assert_eq!(list.guard_searches(), searched);
    }
}
