//! Output writers: VTK particle files, plots.

pub mod plot;
pub mod vtk;
