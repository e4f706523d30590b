//! Uniform cell grid built by a counting sort of particles by cell.
//!
//! Written in-house rather than taken from a crate: in the project's measurements (2 cores,
//! 250 k particles) a counting-sort cell list built and queried faster than kiddo, rstar and
//! hoomd-spatial, it is O(N) in about a hundred lines, and its sort also yields the cell-order
//! permutation used to re-order particles for locality. Cells are also the unit of the later
//! domain decomposition (MPI halos), which no crate provides.

use crate::math::{Real, Vector};
use nalgebra::SVector;
use rayon::prelude::*;

/// Particles binned into cubic cells of edge `cell_size` covering their bounding box.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    origin: [Real; D],
    cell_size: Real,
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c` (`u32` as the particle
    /// indices: the grid spans the whole tank, 24 k cells at Δx = 0.01 m in the peer dam break,
    /// and two `usize` arrays over them were 15 bytes a particle).
    cell_start: Vec<u32>,
    /// Particle indices ordered by cell, then by index (stable counting sort).
    sorted: Vec<u32>,
    /// Cell of each particle (`u32`: a grid of more cells would not fit in memory anyway).
    cell_of: Vec<u32>,
    /// The positions in cell order, rounded to f32: `sorted_positions[k]` is
    /// `positions[sorted[k]]`. A search reads its candidates from a few contiguous runs of them
    /// ([`Self::for_each_run`]); 8 bytes a particle in 2D (issue 5 keeps a particle under 1 KiB).
    sorted_positions: Vec<SVector<f32, D>>,
}

impl<const D: usize> Default for CellGrid<D> {
    fn default() -> Self {
        Self {
            origin: [0.0; D],
            cell_size: 1.0,
            dims: [1; D],
            cell_start: vec![0, 0],
            sorted: Vec::new(),
            cell_of: Vec::new(),
            sorted_positions: Vec::new(),
        }
    }
}

impl<const D: usize> CellGrid<D> {
    /// Bins `positions` into cells of edge `cell_size` \[m\] (at least the search radius).
    pub fn build(&mut self, positions: &[Vector<D>], cell_size: Real) {
        let (lo, hi) = bounding_box(positions);
        self.cell_size = cell_size;
        for c in 0..D {
            self.origin[c] = lo[c] - 1e-9 * cell_size.max(1.0);
            self.dims[c] = (((hi[c] - self.origin[c]) / cell_size).floor() as usize) + 1;
        }
        let n_cells: usize = self.dims.iter().product();
        assert!(
            u32::try_from(n_cells).is_ok(),
            "cell grid of {n_cells} cells: more than 2^32"
        );
        let (origin, dims) = (self.origin, self.dims);
        self.cell_of.resize(positions.len(), 0);
        self.cell_of
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(cell, p)| {
                *cell = linear_index(&cell_coords(p, &origin, cell_size, &dims), &dims) as u32
            });
        // Counting sort in `cell_start` alone: the counts go to `cell_start[c + 1]` and are
        // summed into the cell starts; the scatter advances `cell_start[c]` past each particle
        // it places, so that it ends as the start of cell `c + 1`, and one shift puts every
        // start back in its place.
        let cell_start = &mut self.cell_start;
        cell_start.clear();
        cell_start.resize(n_cells + 1, 0);
        for &c in &self.cell_of {
            cell_start[c as usize + 1] += 1;
        }
        crate::math::accumulate(cell_start);
        self.sorted.resize(positions.len(), 0);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let next = &mut cell_start[c as usize];
            self.sorted[*next as usize] = i as u32;
            *next += 1;
        }
        cell_start.copy_within(0..n_cells, 1);
        cell_start[0] = 0;
        self.sorted_positions
            .resize(positions.len(), SVector::<f32, D>::zeros());
        self.sorted_positions
            .par_iter_mut()
            .zip(self.sorted.par_iter())
            .for_each(|(p, &k)| *p = positions[k as usize].cast::<f32>());
    }

    /// The positions of the last build in cell order, rounded to f32 (`sorted()[k]` was at
    /// `sorted_positions()[k]`).
    pub fn sorted_positions(&self) -> &[SVector<f32, D>] {
        &self.sorted_positions
    }

    /// Particle indices in cell order (the order of the counting sort).
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// Calls `f(j)` for every particle in the 3^D cells around `point` (a superset of those
    /// within one cell size of it), in a fixed order.
    pub fn for_each_candidate<F: FnMut(usize)>(&self, point: &Vector<D>, mut f: F) {
        self.for_each_run(point, |run| {
            for &j in &self.sorted[run] {
                f(j as usize);
            }
        });
    }

    /// Calls `f(run)` for the runs of [`Self::sorted`] (and [`Self::sorted_positions`]) that
    /// hold the particles of the 3^D cells around `point`: the cells that differ only in the
    /// first coordinate are consecutive in cell order, so 3^(D−1) runs cover them, in the order
    /// of [`Self::for_each_candidate`].
    pub fn for_each_run<F: FnMut(std::ops::Range<usize>)>(&self, point: &Vector<D>, mut f: F) {
        let base = cell_coords_signed(point, &self.origin, self.cell_size);
        let (x_lo, x_hi) = (
            (base[0] - 1).max(0),
            (base[0] + 1).min(self.dims[0] as i64 - 1),
        );
        if x_lo > x_hi {
            return;
        }
        let n_rows = 3usize.pow(D as u32 - 1);
        'rows: for k in 0..n_rows {
            let mut rem = k;
            let mut cell = [0usize; D];
            for c in 1..D {
                let v = base[c] + (rem % 3) as i64 - 1;
                rem /= 3;
                if v < 0 || v >= self.dims[c] as i64 {
                    continue 'rows;
                }
                cell[c] = v as usize;
            }
            cell[0] = x_lo as usize;
            let first = linear_index(&cell, &self.dims);
            cell[0] = x_hi as usize;
            let last = linear_index(&cell, &self.dims);
            f(self.cell_start[first] as usize..self.cell_start[last + 1] as usize);
        }
    }
}

fn bounding_box<const D: usize>(positions: &[Vector<D>]) -> ([Real; D], [Real; D]) {
    let init = || ([Real::INFINITY; D], [Real::NEG_INFINITY; D]);
    let (lo, hi) = positions
        .par_iter()
        .fold(init, |(mut lo, mut hi), p| {
            for c in 0..D {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
            (lo, hi)
        })
        .reduce(init, |(mut lo, mut hi), (l2, h2)| {
            for c in 0..D {
                lo[c] = lo[c].min(l2[c]);
                hi[c] = hi[c].max(h2[c]);
            }
            (lo, hi)
        });
    if positions.is_empty() {
        ([0.0; D], [0.0; D])
    } else {
        (lo, hi)
    }
}

fn cell_coords_signed<const D: usize>(p: &Vector<D>, origin: &[Real; D], size: Real) -> [i64; D] {
    let mut c = [0i64; D];
    for k in 0..D {
        c[k] = ((p[k] - origin[k]) / size).floor() as i64;
    }
    c
}

fn cell_coords<const D: usize>(
    p: &Vector<D>,
    origin: &[Real; D],
    size: Real,
    dims: &[usize; D],
) -> [usize; D] {
    let s = cell_coords_signed(p, origin, size);
    let mut c = [0usize; D];
    for k in 0..D {
        c[k] = s[k].clamp(0, dims[k] as i64 - 1) as usize;
    }
    c
}

fn linear_index<const D: usize>(cell: &[usize; D], dims: &[usize; D]) -> usize {
    let mut idx = 0;
    for k in (0..D).rev() {
        idx = idx * dims[k] + cell[k];
    }
    idx
}
