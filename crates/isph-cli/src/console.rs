//! Messages to stdout and stderr that a closed or full stream cannot turn into a failure.
//!
//! `println!` panics when stdout is a closed pipe (`isph check CASE | head -1`) or a full
//! device. What isph prints is a report of work that is already done and saved in files, so
//! a message that cannot be delivered is dropped instead: the command's outcome and exit
//! status stay those of the work. Use [`say!`](crate::say) and [`tell!`](crate::tell) instead
//! of `println!` and `eprintln!`.

use std::fmt;
use std::io::{self, Write};

/// Writes `args` (and a newline if `newline`) to stdout, dropping it if stdout is gone.
pub fn stdout(args: fmt::Arguments<'_>, newline: bool) {
    let mut out = io::stdout().lock();
    let _ = out.write_fmt(args);
    if newline {
        let _ = out.write_all(b"\n");
    }
    let _ = out.flush();
}

/// Writes `args` (and a newline if `newline`) to stderr, dropping it if stderr is gone.
pub fn stderr(args: fmt::Arguments<'_>, newline: bool) {
    let mut err = io::stderr().lock();
    let _ = err.write_fmt(args);
    if newline {
        let _ = err.write_all(b"\n");
    }
}

/// `println!` to stdout that never panics ([`stdout`]); `say!(raw: …)` without the newline.
#[macro_export]
macro_rules! say {
    () => { $crate::console::stdout(format_args!(""), true) };
    (raw: $($arg:tt)*) => { $crate::console::stdout(format_args!($($arg)*), false) };
    ($($arg:tt)*) => { $crate::console::stdout(format_args!($($arg)*), true) };
}

/// `eprintln!` to stderr that never panics ([`stderr`]); `tell!(raw: …)` without the newline.
#[macro_export]
macro_rules! tell {
    () => { $crate::console::stderr(format_args!(""), true) };
    (raw: $($arg:tt)*) => { $crate::console::stderr(format_args!($($arg)*), false) };
    ($($arg:tt)*) => { $crate::console::stderr(format_args!($($arg)*), true) };
}
