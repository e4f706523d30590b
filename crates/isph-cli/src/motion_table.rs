//! Prescribed-motion time series read from a CSV file (wavemaker paddles, moving boundaries).
//!
//! # Format
//!
//! ```text
//! # piston wavemaker, stroke 0.1 m      <- comment lines start with `#`; blank lines are skipped
//! time, displacement                    <- header: `time` (or `t`), then the expected columns
//! 0.0, 0.0                              <- data rows: one number per column
//! 0.5, 0.02
//! 1.0, 0.05
//! ```
//!
//! * Lines whose first non-blank character is `#`, and blank lines, are comments anywhere in the
//!   file.
//! * The first non-comment line is the header: comma-separated column names, whitespace trimmed.
//!   The first column must be `time` (or `t`), in seconds; the others must be exactly the names
//!   the caller expects (e.g. `displacement` \[m\], `angle` \[rad\], or `x, z, angle`), in any order
//!   and each once.
//! * Every following non-comment line is a data row with one finite number per column.
//! * Times must be strictly increasing, and there must be at least 2 data rows.
//! * The first time may be greater than 0: before the first time the first row's values hold,
//!   after the last time the last row's values hold (see [`MotionTable::sample`]).
//!
//! Line numbers in error messages are 1-based and count every line of the file, comments
//! included, so that they match what an editor shows.

use std::path::{Path, PathBuf};

use isph::math::Real;

/// Names accepted for the first (time) column.
const TIME_NAMES: [&str; 2] = ["time", "t"];

/// A motion time series: strictly increasing times \[s\] and one or more value columns
/// (e.g. displacement \[m\] or angle \[rad\]).
///
/// Tables returned by [`load`] and [`parse`] have at least 2 rows, strictly increasing finite
/// times, finite values, and one value column per expected name, in the order of the names
/// passed to them.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionTable {
    /// Sample times \[s\], strictly increasing.
    pub times: Vec<Real>,
    /// Names of the value columns, in the order of `values` (the caller's `expected` order).
    pub columns: Vec<String>,
    /// Values, `values[column][row]`, each column as long as `times`.
    pub values: Vec<Vec<Real>>,
}

/// An error reading a motion table. Every message names the file, and where relevant the
/// 1-based line, the column, and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file is missing or could not be read (or is not UTF-8 text).
    #[error("{path}: cannot read the motion table: {cause}")]
    Io {
        /// Path of the file.
        path: PathBuf,
        /// Cause (shown in the message, so not chained a second time).
        cause: std::io::Error,
    },
    /// The file has no header line: it is empty or holds only comments and blank lines.
    #[error(
        "{path}: the motion table is empty (no header line); expected a header `time, {}` \
         followed by at least 2 data rows",
        .expected.join(", ")
    )]
    NoHeader {
        /// Path of the file.
        path: PathBuf,
        /// Expected value columns.
        expected: Vec<String>,
    },
    /// The first header column is not `time` (or `t`).
    #[error(
        "{path}:{line}: first column is `{found}`, but it must be `time` (or `t`); \
         expected header `time, {}`",
        .expected.join(", ")
    )]
    TimeColumn {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// Name found in the first column.
        found: String,
        /// Expected value columns.
        expected: Vec<String>,
    },
    /// A header column that is not one of the expected ones (or an empty name).
    #[error(
        "{path}:{line}: unknown column `{column}`; the columns after `time` must be exactly: {}",
        .expected.join(", ")
    )]
    UnknownColumn {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// The unknown column name.
        column: String,
        /// Expected value columns.
        expected: Vec<String>,
    },
    /// A header column given more than once.
    #[error(
        "{path}:{line}: column `{column}` appears more than once; the columns after `time` must \
         be exactly: {}, each once",
        .expected.join(", ")
    )]
    DuplicateColumn {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// The repeated column name.
        column: String,
        /// Expected value columns.
        expected: Vec<String>,
    },
    /// Expected columns absent from the header.
    #[error(
        "{path}:{line}: missing column(s) {}; the columns after `time` must be exactly: {}",
        .missing.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "),
        .expected.join(", ")
    )]
    MissingColumns {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// The expected columns not found.
        missing: Vec<String>,
        /// Expected value columns.
        expected: Vec<String>,
    },
    /// A data row with a number of fields different from the header's.
    #[error(
        "{path}:{line}: row has {found} field(s), but the header `{}` has {}",
        .header.join(", "),
        .header.len()
    )]
    FieldCount {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the row.
        line: usize,
        /// Number of fields found.
        found: usize,
        /// Header column names, in file order.
        header: Vec<String>,
    },
    /// A field that is not a number, or is infinite or NaN.
    #[error(
        "{path}:{line}: column `{column}`: `{text}` is not a finite number (allowed: decimal \
         numbers such as 0.5, -2, 1e-3)"
    )]
    BadValue {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the row.
        line: usize,
        /// Column name of the field.
        column: String,
        /// The field's text (trimmed).
        text: String,
    },
    /// A time not strictly greater than the previous row's.
    #[error(
        "{path}:{line}: column `time`: time {time} is not greater than time {previous_time} on \
         line {previous_line}; times must be strictly increasing"
    )]
    NotIncreasing {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the offending row.
        line: usize,
        /// Its time \[s\].
        time: Real,
        /// 1-based line of the previous data row.
        previous_line: usize,
        /// The previous row's time \[s\].
        previous_time: Real,
    },
    /// Fewer than 2 data rows.
    #[error(
        "{path}: the motion table has {rows} data row(s) after the header on line \
         {header_line}; at least 2 are required"
    )]
    TooFewRows {
        /// Path of the file.
        path: PathBuf,
        /// 1-based line of the header.
        header_line: usize,
        /// Number of data rows found.
        rows: usize,
    },
}

/// Reads the motion table at `path`, whose value columns (after `time`) must be exactly the
/// names in `expected`, in any order; see the [module documentation](self) for the format.
///
/// `values` of the result follow the order of `expected`.
///
/// # Errors
///
/// [`TableError::Io`] if the file cannot be read, otherwise any error of [`parse`].
pub fn load(path: &Path, expected: &[&str]) -> Result<MotionTable, TableError> {
    let text = std::fs::read_to_string(path).map_err(|cause| TableError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    parse(&text, path, expected)
}

/// Parses the text of a motion table; `path` is used only in error messages. The value
/// columns (after `time`) must be exactly the names in `expected`, in any order; `values` of
/// the result follow the order of `expected`. See the [module documentation](self) for the
/// format.
///
/// # Errors
///
/// Every violation of the format: no header, a wrong time column, unknown, repeated or missing
/// columns, a row with the wrong number of fields, a non-numeric or non-finite value, times not
/// strictly increasing, fewer than 2 data rows.
///
/// # Panics
///
/// If `expected` names a column twice or names `time`/`t` (a programming error).
pub fn parse(text: &str, path: &Path, expected: &[&str]) -> Result<MotionTable, TableError> {
    for (i, name) in expected.iter().enumerate() {
        assert!(
            !expected[..i].contains(name) && !TIME_NAMES.contains(name),
            "motion_table::parse: expected columns {expected:?} repeat `{name}` or name the time \
             column"
        );
    }
    let expected_owned = || expected.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let path_buf = || path.to_path_buf();

    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));

    // Header.
    let Some((header_line, header)) = lines.next() else {
        return Err(TableError::NoHeader {
            path: path_buf(),
            expected: expected_owned(),
        });
    };
    let header: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    if !TIME_NAMES.contains(&header[0].as_str()) {
        return Err(TableError::TimeColumn {
            path: path_buf(),
            line: header_line,
            found: header[0].clone(),
            expected: expected_owned(),
        });
    }
    // For each file column after time, its index in `expected`.
    let mut slot = Vec::with_capacity(header.len() - 1);
    for (k, name) in header.iter().enumerate().skip(1) {
        let Some(j) = expected.iter().position(|e| e == name) else {
            return Err(TableError::UnknownColumn {
                path: path_buf(),
                line: header_line,
                column: name.clone(),
                expected: expected_owned(),
            });
        };
        if header[1..k].contains(name) {
            return Err(TableError::DuplicateColumn {
                path: path_buf(),
                line: header_line,
                column: name.clone(),
                expected: expected_owned(),
            });
        }
        slot.push(j);
    }
    let missing: Vec<String> = expected
        .iter()
        .filter(|e| !header[1..].iter().any(|h| h == *e))
        .map(|e| e.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(TableError::MissingColumns {
            path: path_buf(),
            line: header_line,
            missing,
            expected: expected_owned(),
        });
    }

    // Data rows.
    let mut times = Vec::new();
    let mut values = vec![Vec::new(); expected.len()];
    let mut previous: Option<(usize, Real)> = None;
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != header.len() {
            return Err(TableError::FieldCount {
                path: path_buf(),
                line,
                found: fields.len(),
                header,
            });
        }
        let number = |k: usize| -> Result<Real, TableError> {
            match fields[k].parse::<Real>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(TableError::BadValue {
                    path: path_buf(),
                    line,
                    column: header[k].clone(),
                    text: fields[k].to_string(),
                }),
            }
        };
        let time = number(0)?;
        if let Some((previous_line, previous_time)) = previous {
            if time <= previous_time {
                return Err(TableError::NotIncreasing {
                    path: path_buf(),
                    line,
                    time,
                    previous_line,
                    previous_time,
                });
            }
        }
        for (k, &j) in slot.iter().enumerate() {
            values[j].push(number(k + 1)?);
        }
        times.push(time);
        previous = Some((line, time));
    }
    if times.len() < 2 {
        return Err(TableError::TooFewRows {
            path: path_buf(),
            header_line,
            rows: times.len(),
        });
    }
    Ok(MotionTable {
        times,
        columns: expected_owned(),
        values,
    })
}

impl MotionTable {
    /// Index of the value column called `name` (for [`sample`](Self::sample)), if any.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Value of column `column` (index into [`columns`](Self::columns)) at time `t` \[s\].
    ///
    /// Piecewise cubic Hermite interpolation with Catmull–Rom tangents: at an interior knot
    /// `i` the tangent is the finite difference `(y[i+1] − y[i−1]) / (t[i+1] − t[i−1])` (which
    /// handles non-uniform spacing), at the first and last knots the one-sided difference over
    /// the end interval. The result passes through every knot, reproduces linear data exactly
    /// (up to rounding), and is C¹ on `[t_0, t_last]`, so velocities and accelerations taken
    /// from it by finite differences are well defined.
    ///
    /// Outside `[t_0, t_last]` the value is held constant: the first value before `t_0`, the
    /// last after `t_last`. The derivative is therefore continuous at `t_0` (`t_last`) only if
    /// the data start (end) at rest, i.e. the first (last) two values are equal; otherwise the
    /// motion starts (stops) with a velocity jump there.
    ///
    /// A NaN `t` gives NaN. A table with a single row gives its value at every `t`.
    ///
    /// # Panics
    ///
    /// If `column` is out of range or the table has no rows.
    pub fn sample(&self, column: usize, t: Real) -> Real {
        let ts = &self.times;
        let ys = &self.values[column];
        let n = ts.len();
        assert!(
            n > 0 && ys.len() == n,
            "MotionTable::sample: empty or ragged table"
        );
        if t.is_nan() {
            return t;
        }
        if n == 1 || t <= ts[0] {
            return ys[0];
        }
        if t >= ts[n - 1] {
            return ys[n - 1];
        }
        // Interval [ts[i], ts[i + 1]) holding t; 0 <= i <= n - 2 since ts[0] < t < ts[n - 1].
        let i = ts.partition_point(|&x| x <= t) - 1;
        let tangent = |k: usize| -> Real {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (ys[b] - ys[a]) / (ts[b] - ts[a])
        };
        let (y0, y1) = (ys[i], ys[i + 1]);
        let h = ts[i + 1] - ts[i];
        let s = (t - ts[i]) / h;
        let (s2, s3) = (s * s, s * s * s);
        // Hermite basis: h00 = 1 − h01, h01 = 3s² − 2s³, h10 = s³ − 2s² + s, h11 = s³ − s².
        let h01 = 3.0 * s2 - 2.0 * s3;
        let h10 = s3 - 2.0 * s2 + s;
        let h11 = s3 - s2;
        y0 + (y1 - y0) * h01 + h * (h10 * tangent(i) + h11 * tangent(i + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("cases/paddle_motion.csv")
    }

    fn err(text: &str, expected: &[&str]) -> String {
        parse(text, p(), expected).unwrap_err().to_string()
    }

    fn assert_has(msg: &str, parts: &[&str]) {
        for part in parts {
            assert!(msg.contains(part), "message {msg:?} lacks {part:?}");
        }
    }

    #[test]
    fn parses_comments_order_and_whitespace() {
        let text = "\u{feff}# wavemaker\n\n  # indented comment\n t , angle,x ,z\r\n\
                    0.5, 0.1, 1, 2\n# mid comment\n\n1.0,0.2,3,4\n2.5 , -0.1 , 5e-1 , 6\n";
        let m = parse(text, p(), &["x", "z", "angle"]).unwrap();
        assert_eq!(m.times, vec![0.5, 1.0, 2.5]);
        assert_eq!(m.columns, vec!["x", "z", "angle"]);
        assert_eq!(m.values[0], vec![1.0, 3.0, 0.5]);
        assert_eq!(m.values[1], vec![2.0, 4.0, 6.0]);
        assert_eq!(m.values[2], vec![0.1, 0.2, -0.1]);
        assert_eq!(m.column("angle"), Some(2));
        assert_eq!(m.column("y"), None);
    }

    #[test]
    fn loads_a_file_and_reports_a_missing_one() {
        let dir = std::env::temp_dir().join(format!("isph_motion_table_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("stroke.csv");
        std::fs::write(&file, "time,displacement\n0,0\n1,0.1\n").unwrap();
        let m = load(&file, &["displacement"]).unwrap();
        assert_eq!(m.times, vec![0.0, 1.0]);
        assert_eq!(m.values, vec![vec![0.0, 0.1]]);

        let absent = dir.join("absent.csv");
        let e = load(&absent, &["displacement"]).unwrap_err();
        assert!(matches!(e, TableError::Io { .. }));
        assert_has(&e.to_string(), &["absent.csv", "cannot read"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_file_or_only_comments() {
        for text in ["", "\n\n", "# only\n  # comments\n\n"] {
            let m = err(text, &["displacement"]);
            assert_has(&m, &["paddle_motion.csv", "empty", "time, displacement"]);
        }
    }

    #[test]
    fn first_column_must_be_time() {
        let m = err("# c\nseconds, angle\n0,0\n1,1\n", &["angle"]);
        assert_has(
            &m,
            &[
                "paddle_motion.csv:2:",
                "`seconds`",
                "`time` (or `t`)",
                "angle",
            ],
        );
    }

    #[test]
    fn unknown_duplicate_and_missing_columns() {
        let m = err("time, x, y\n0,0,0\n1,1,1\n", &["x", "z", "angle"]);
        assert_has(
            &m,
            &["paddle_motion.csv:1:", "unknown column `y`", "x, z, angle"],
        );

        let m = err("\ntime, x, x\n0,0,0\n1,1,1\n", &["x"]);
        assert_has(&m, &["paddle_motion.csv:2:", "`x`", "more than once"]);

        let m = err("time, z\n0,0\n1,1\n", &["x", "z", "angle"]);
        assert_has(&m, &["paddle_motion.csv:1:", "`x`, `angle`", "x, z, angle"]);

        // An empty name (trailing comma) is an unknown column.
        let m = err("time, x,\n0,0,\n1,1,\n", &["x"]);
        assert_has(&m, &["paddle_motion.csv:1:", "unknown column ``"]);
    }

    #[test]
    fn wrong_number_of_fields() {
        let m = err(
            "time,displacement\n0,0\n# c\n1,0.1,7\n2,0.2\n",
            &["displacement"],
        );
        assert_has(
            &m,
            &[
                "paddle_motion.csv:4:",
                "3 field(s)",
                "time, displacement",
                "has 2",
            ],
        );
        let m = err("time,displacement\n0,0\n1\n", &["displacement"]);
        assert_has(&m, &["paddle_motion.csv:3:", "1 field(s)"]);
    }

    #[test]
    fn non_numeric_and_non_finite_values() {
        for bad in ["abc", "", "inf", "NaN", "-infinity", "1.0.0"] {
            let text = format!("time,angle\n0,0\n1,{bad}\n");
            let m = err(&text, &["angle"]);
            assert_has(
                &m,
                &[
                    "paddle_motion.csv:3:",
                    "column `angle`",
                    &format!("`{bad}`"),
                    "finite number",
                ],
            );
        }
        let m = err("time,angle\n0,0\nx,1\n", &["angle"]);
        assert_has(&m, &["paddle_motion.csv:3:", "column `time`", "`x`"]);
    }

    #[test]
    fn times_must_increase_strictly() {
        let m = err("time,angle\n0,0\n\n1.5,1\n# c\n1.5,2\n", &["angle"]);
        assert_has(
            &m,
            &[
                "paddle_motion.csv:6:",
                "column `time`",
                "time 1.5",
                "line 4",
                "strictly increasing",
            ],
        );
        let m = err("time,angle\n0,0\n2,1\n1,2\n", &["angle"]);
        assert_has(&m, &["paddle_motion.csv:4:", "time 1 ", "time 2 on line 3"]);
    }

    #[test]
    fn at_least_two_rows() {
        let m = err("time,angle\n", &["angle"]);
        assert_has(
            &m,
            &["paddle_motion.csv", "0 data row(s)", "line 1", "at least 2"],
        );
        let m = err("# c\ntime,angle\n0.3,1\n", &["angle"]);
        assert_has(
            &m,
            &["paddle_motion.csv", "1 data row(s)", "line 2", "at least 2"],
        );
    }

    #[test]
    #[should_panic(expected = "repeat")]
    fn repeated_expected_name_is_a_programming_error() {
        let _ = parse("time,x\n0,0\n1,1\n", p(), &["x", "x"]);
    }

    fn table(times: &[Real], ys: &[Real]) -> MotionTable {
        MotionTable {
            times: times.to_vec(),
            columns: vec!["y".into()],
            values: vec![ys.to_vec()],
        }
    }

    /// Non-uniform knots used by the interpolation tests.
    const T: [Real; 6] = [0.2, 0.5, 0.6, 1.3, 1.35, 2.0];

    #[test]
    fn reproduces_linear_data_exactly() {
        let ys: Vec<Real> = T.iter().map(|t| 0.7 - 1.9 * t).collect();
        let m = table(&T, &ys);
        for k in 0..=1000 {
            let t = 0.2 + 1.8 * k as Real / 1000.0;
            let exact = 0.7 - 1.9 * t;
            assert!((m.sample(0, t) - exact).abs() < 1e-14, "t = {t}");
        }
    }

    #[test]
    fn passes_through_the_knots_and_is_constant_outside() {
        let ys = [0.0, 0.3, -0.2, 0.8, 0.75, 0.1];
        let m = table(&T, &ys);
        for (t, y) in T.iter().zip(ys) {
            assert_eq!(m.sample(0, *t), y);
        }
        for t in [-5.0, 0.0, 0.1999] {
            assert_eq!(m.sample(0, t), 0.0);
        }
        for t in [2.0001, 3.0, 1e9] {
            assert_eq!(m.sample(0, t), 0.1);
        }
        assert!(m.sample(0, Real::NAN).is_nan());
        // Between knots it is a genuine cubic, not a straight line.
        let mid = m.sample(0, 0.35);
        assert!((mid - 0.15).abs() > 1e-3);
    }

    #[test]
    fn derivative_is_continuous_at_the_knots() {
        let ys = [0.0, 0.3, -0.2, 0.8, 0.75, 0.1];
        let m = table(&T, &ys);
        let h = 1e-7;
        for i in 1..T.len() - 1 {
            let t = T[i];
            let left = (m.sample(0, t) - m.sample(0, t - h)) / h;
            let right = (m.sample(0, t + h) - m.sample(0, t)) / h;
            let catmull_rom = (ys[i + 1] - ys[i - 1]) / (T[i + 1] - T[i - 1]);
            // One-sided differences err by O(h · y''), y'' being at most ~1e3 here.
            assert!((left - right).abs() < 1e-3, "knot {i}: {left} vs {right}");
            assert!(
                (left - catmull_rom).abs() < 1e-3,
                "knot {i}: {left} vs {catmull_rom}"
            );
        }
        // One-sided tangents at the ends.
        let d0 = (m.sample(0, T[0] + h) - m.sample(0, T[0])) / h;
        assert!((d0 - (ys[1] - ys[0]) / (T[1] - T[0])).abs() < 1e-3);
        let n = T.len() - 1;
        let dn = (m.sample(0, T[n]) - m.sample(0, T[n] - h)) / h;
        assert!((dn - (ys[n] - ys[n - 1]) / (T[n] - T[n - 1])).abs() < 1e-3);
    }

    #[test]
    fn two_rows_give_a_straight_line() {
        let m = table(&[1.0, 3.0], &[2.0, 6.0]);
        assert!((m.sample(0, 2.0) - 4.0).abs() < 1e-15);
        assert!((m.sample(0, 2.5) - 5.0).abs() < 1e-15);
        assert_eq!(m.sample(0, 0.0), 2.0);
        assert_eq!(m.sample(0, 4.0), 6.0);
    }
}
