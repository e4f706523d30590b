//! isph command-line front end: case files, run loop, output writers.

pub mod output;
