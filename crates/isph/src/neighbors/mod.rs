//! Neighbour search: a uniform cell grid (counting sort by cell) and the compressed neighbour
//! list that caches the pair geometry read by every stage of a step.

mod grid;
mod list;

pub use grid::CellGrid;
pub use list::{NeighborList, PairGeometry, Row};
