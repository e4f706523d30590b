//! isph command-line front end: case files, run loop, output writers.
#![warn(missing_docs)]

pub mod bench;
pub mod case;
pub mod check;
pub mod checkpoint;
pub mod console;
pub mod motion_table;
pub mod output;
pub mod reference;
pub mod run;
pub mod structures;
pub mod validate;
