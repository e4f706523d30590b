//! `isph validate`: runs the validation cases of `validation/` (embedded in the binary),
//! compares them with their reference data, and reports a table of metrics with tolerances
//! (`summary.md`, one `metrics.csv` per case, PNG plots). `--ablation` runs the stabilisation
//! ablation and writes `docs/validation.md`.

pub mod ablation;
pub mod cases;
pub mod convergence;
pub mod data;
pub mod floating;
pub mod gates;
pub mod metrics;
pub mod sloshing;
pub mod suite;
pub mod sundsdal;
pub mod vtu;
pub mod waves;

use anyhow::{bail, Context, Result};
use cases::CaseId;
use isph::math::Real;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `isph validate`.
#[derive(Clone, Debug)]
pub struct Options {
    /// Output folder; case `<name>` writes into `<out>/<name>/`.
    pub out: PathBuf,
    /// Coarse resolutions (minutes in total) instead of the full ones.
    pub quick: bool,
}

/// How a metric is judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate {
    /// `|simulated − reference| ≤ tol`.
    Abs(Real),
    /// `|simulated − reference| ≤ tol · |reference|`.
    Rel(Real),
    /// `simulated ≤ limit`.
    AtMost(Real),
    /// `simulated ≥ limit`.
    AtLeast(Real),
    /// Reported, not judged.
    Report,
}

/// How a value is printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fmt {
    /// Fixed point with this many decimals.
    Fixed(usize),
    /// As a percentage (value × 100) with this many decimals.
    Percent(usize),
    /// Scientific notation, three significant digits.
    Sci,
}

impl Fmt {
    /// The value as text.
    pub fn show(self, v: Real) -> String {
        if !v.is_finite() {
            return format!("{v}");
        }
        match self {
            Fmt::Fixed(d) => format!("{v:.d$}"),
            Fmt::Percent(d) => format!("{:.d$} %", 100.0 * v),
            Fmt::Sci => format!("{v:.2e}"),
        }
    }
}

/// Outcome of a metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Within tolerance.
    Pass,
    /// Outside tolerance, not computable, or the run failed.
    Fail,
    /// Reported only.
    Info,
}

impl Status {
    fn label(self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Info => "info",
        }
    }
}

/// One line of the report.
#[derive(Clone, Debug)]
pub struct Row {
    /// Case name (with the resolution where a case runs several).
    pub case: String,
    /// What is measured, with its unit or normalisation.
    pub metric: String,
    /// The simulated value, or why there is none.
    pub simulated: Result<Real, String>,
    /// The reference value, if there is one.
    pub reference: Option<Real>,
    /// How it is judged.
    pub gate: Gate,
    /// How the values are printed.
    pub fmt: Fmt,
}

impl Row {
    /// A metric row; `None` reads "not computable".
    pub fn new(
        case: &str,
        metric: &str,
        simulated: Option<Real>,
        reference: Option<Real>,
        gate: Gate,
        fmt: Fmt,
    ) -> Self {
        Self {
            case: case.to_string(),
            metric: metric.to_string(),
            simulated: simulated
                .filter(|v| v.is_finite())
                .ok_or_else(|| "n/a".to_string()),
            reference,
            gate,
            fmt,
        }
    }

    /// The row of a run that stopped with an error.
    pub fn failed_run(case: &str, error: &str) -> Self {
        Self {
            case: case.to_string(),
            metric: "run completed".to_string(),
            simulated: Err(format!("error: {error}")),
            reference: None,
            gate: Gate::AtLeast(1.0),
            fmt: Fmt::Fixed(0),
        }
    }

    /// PASS, FAIL or info.
    pub fn status(&self) -> Status {
        let Ok(v) = self.simulated else {
            return if self.gate == Gate::Report {
                Status::Info
            } else {
                Status::Fail
            };
        };
        let r = self.reference;
        let pass = match self.gate {
            Gate::Report => return Status::Info,
            Gate::Abs(tol) => r.is_some_and(|r| (v - r).abs() <= tol),
            Gate::Rel(tol) => r.is_some_and(|r| (v - r).abs() <= tol * r.abs()),
            Gate::AtMost(limit) => v <= limit,
            Gate::AtLeast(limit) => v >= limit,
        };
        if pass {
            Status::Pass
        } else {
            Status::Fail
        }
    }

    fn cells(&self) -> [String; 6] {
        let simulated = match &self.simulated {
            Ok(v) => self.fmt.show(*v),
            Err(e) => e.clone(),
        };
        let reference = self.reference.map_or("—".into(), |r| self.fmt.show(r));
        let tolerance = match self.gate {
            Gate::Abs(t) => format!("± {}", trim(self.fmt.show(t))),
            Gate::Rel(t) => format!("± {}", trim(Fmt::Percent(1).show(t))),
            Gate::AtMost(t) => format!("≤ {}", trim(self.fmt.show(t))),
            Gate::AtLeast(t) => format!("≥ {}", trim(self.fmt.show(t))),
            Gate::Report => "report".into(),
        };
        [
            self.case.clone(),
            self.metric.clone(),
            simulated,
            reference,
            tolerance,
            self.status().label().into(),
        ]
    }
}

/// Drops trailing zeros of a decimal (`0.100` → `0.1`, `2.0 %` → `2 %`).
fn trim(s: String) -> String {
    let (number, unit) = match s.split_once(' ') {
        Some((n, u)) => (n.to_string(), format!(" {u}")),
        None => (s, String::new()),
    };
    let number = if number.contains('.') && !number.contains('e') {
        number
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        number
    };
    number + &unit
}

/// What one case reported.
#[derive(Clone, Debug)]
pub struct CaseReport {
    /// Case name.
    pub name: String,
    /// Resolution and duration, in words.
    pub setup: String,
    /// Metric rows.
    pub rows: Vec<Row>,
    /// Extra markdown (e.g. a convergence table), may be empty.
    pub notes: String,
    /// Wall-clock time of the case's runs \[s\].
    pub wall_seconds: Real,
}

const HEADER: [&str; 6] = [
    "case",
    "metric",
    "simulated",
    "reference",
    "tolerance",
    "result",
];

/// The rows as a markdown table.
pub fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|", header.join(" | "));
    s += &"---|".repeat(header.len());
    s.push('\n');
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    s
}

/// The rows as an aligned plain-text table.
pub fn text_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: Vec<&str>| {
        let padded: Vec<String> = cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c}{}", " ".repeat(w - c.chars().count())))
            .collect();
        padded.join("  ").trim_end().to_string() + "\n"
    };
    let mut s = line(header.to_vec());
    s += &line(
        widths
            .iter()
            .map(|w| "-".repeat(*w))
            .collect::<Vec<_>>()
            .iter()
            .map(String::as_str)
            .collect(),
    );
    for r in rows {
        s += &line(r.iter().map(String::as_str).collect());
    }
    s
}

fn metric_cells(reports: &[CaseReport]) -> Vec<Vec<String>> {
    reports
        .iter()
        .flat_map(|r| r.rows.iter().map(|row| row.cells().to_vec()))
        .collect()
}

fn wall_cells(reports: &[CaseReport]) -> Vec<Vec<String>> {
    reports
        .iter()
        .map(|r| {
            let fails = r.rows.iter().filter(|x| x.status() == Status::Fail).count();
            vec![
                r.name.clone(),
                r.setup.clone(),
                format!("{:.1}", r.wall_seconds),
                if fails == 0 {
                    "all gates pass".into()
                } else {
                    format!("{fails} FAIL")
                },
            ]
        })
        .collect()
}

const WALL_HEADER: [&str; 4] = ["case", "set-up", "wall time [s]", "result"];

/// Writes `metrics.csv` (one line per row) into `dir`.
pub fn write_metrics_csv(dir: &Path, rows: &[Row]) -> Result<()> {
    let mut s = String::from("case,metric,simulated,reference,tolerance,result\n");
    for r in rows {
        let c = r.cells().map(|c| format!("\"{}\"", c.replace('"', "'")));
        s += &c.join(",");
        s.push('\n');
    }
    let path = dir.join("metrics.csv");
    std::fs::write(&path, s).with_context(|| format!("cannot write {}", path.display()))
}

fn summary_markdown(reports: &[CaseReport], options: &Options) -> String {
    let mut s = format!(
        "# isph validate: summary\n\nGenerated by `{}` ({} resolution). Tolerances are indicative \
         (validation/<case>/README.md defines each metric, validation/<case>/gates.toml gives its tolerance and why); `info` rows are reported, not judged.\n\n",
        command_line(),
        if options.quick { "quick" } else { "full" }
    );
    s += &markdown_table(&HEADER, &metric_cells(reports));
    s += "\n## Runs\n\n";
    s += &markdown_table(&WALL_HEADER, &wall_cells(reports));
    for r in reports.iter().filter(|r| !r.notes.is_empty()) {
        let _ = write!(s, "\n## {}\n\n{}", r.name, r.notes);
    }
    s
}

/// The command line of this process, for generated files.
pub fn command_line() -> String {
    let mut args: Vec<String> = std::env::args().collect();
    if let Some(first) = args.first_mut() {
        *first = "isph".into();
    }
    args.join(" ")
}

/// Resolves the case names of the command line (all when empty); an unknown name is an error
/// listing the allowed ones.
pub fn parse_names(names: &[String], allowed: &[CaseId]) -> Result<Vec<CaseId>> {
    if names.is_empty() {
        return Ok(allowed.to_vec());
    }
    let list = allowed
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ");
    names
        .iter()
        .map(|n| match CaseId::from_name(n) {
            Some(id) if allowed.contains(&id) => Ok(id),
            _ => bail!("unknown validation case `{n}`; allowed: {list}"),
        })
        .collect()
}

/// Runs the validation suite: each case into `<out>/<name>/`, then prints the table and writes
/// `<out>/summary.md`. Fails only if a case cannot be loaded or an output cannot be written; a
/// run that blows up is a FAIL row.
pub fn validate(ids: &[CaseId], options: &Options) -> Result<Vec<CaseReport>> {
    // Load everything first, so that a broken case file stops before hours of running.
    for id in ids {
        id.load()?;
    }
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("cannot create {}", options.out.display()))?;
    let mut reports = Vec::new();
    for &id in ids {
        let dir = options.out.join(id.name());
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        crate::tell!("validate: running {} ...", id.name());
        let report = suite::run_case(id, options.quick, &dir)?;
        write_metrics_csv(&dir, &report.rows)?;
        crate::tell!(
            "validate: {} done in {:.1} s",
            report.name,
            report.wall_seconds
        );
        reports.push(report);
    }
    crate::say!(raw: "{}", text_table(&HEADER, &metric_cells(&reports)));
    crate::say!();
    crate::say!(raw: "{}", text_table(&WALL_HEADER, &wall_cells(&reports)));
    let path = options.out.join("summary.md");
    std::fs::write(&path, summary_markdown(&reports, options))
        .with_context(|| format!("cannot write {}", path.display()))?;
    crate::say!("summary written to {}", path.display());
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gates_judge_values() {
        let row = |sim: Option<Real>, r: Option<Real>, gate| {
            Row::new("c", "m", sim, r, gate, Fmt::Fixed(2)).status()
        };
        assert_eq!(row(Some(2.55), Some(2.49), Gate::Abs(0.1)), Status::Pass);
        assert_eq!(row(Some(2.65), Some(2.49), Gate::Abs(0.1)), Status::Fail);
        assert_eq!(row(Some(0.50), Some(0.54), Gate::Rel(0.1)), Status::Pass);
        assert_eq!(row(Some(0.48), Some(0.54), Gate::Rel(0.1)), Status::Fail);
        assert_eq!(row(Some(2.5), None, Gate::AtMost(2.0)), Status::Fail);
        assert_eq!(row(Some(0.6), None, Gate::AtLeast(0.5)), Status::Pass);
        assert_eq!(row(None, Some(1.0), Gate::Abs(1.0)), Status::Fail);
        assert_eq!(row(None, None, Gate::Report), Status::Info);
        assert_eq!(row(Some(1.0), None, Gate::Report), Status::Info);
        assert_eq!(Row::failed_run("c", "boom").status(), Status::Fail);
    }

    #[test]
    fn cells_format_values_and_tolerances() {
        let r = Row::new(
            "c",
            "m",
            Some(0.0123),
            Some(0.0),
            Gate::AtMost(0.01),
            Fmt::Percent(2),
        );
        let c = r.cells();
        assert_eq!(
            (c[2].as_str(), c[4].as_str(), c[5].as_str()),
            ("1.23 %", "≤ 1 %", "FAIL")
        );
        let r = Row::new(
            "c",
            "m",
            Some(4900.0),
            Some(4905.0),
            Gate::Rel(0.02),
            Fmt::Fixed(0),
        );
        assert_eq!(r.cells()[4], "± 2 %");
        assert_eq!(trim("0.100".into()), "0.1");
    }

    #[test]
    fn unknown_names_list_the_allowed_ones() {
        let err = parse_names(&["nonsense".into()], &CaseId::ALL).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("nonsense") && msg.contains("lobovsky_2014"),
            "{msg}"
        );
        assert_eq!(parse_names(&[], &CaseId::ALL).unwrap(), CaseId::ALL);
        let two = parse_names(&["buchner_2002".into()], &CaseId::ALL).unwrap();
        assert_eq!(two, [CaseId::Buchner2002]);
    }

    #[test]
    fn tables_have_one_line_per_row() {
        let rows = vec![vec!["a".to_string(), "b|c".to_string()]];
        let md = markdown_table(&["x", "y"], &rows);
        assert_eq!(md, "| x | y |\n|---|---|\n| a | b\\|c |\n");
        let text = text_table(&["x", "yy"], &rows);
        assert_eq!(text.lines().count(), 3);
    }
}
