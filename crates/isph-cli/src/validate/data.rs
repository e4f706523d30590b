//! CSV tables: the embedded reference data of `validation/*/reference/` and a run's
//! `probes.csv` and `diagnostics.csv`.

use anyhow::{bail, Context, Result};
use isph::math::Real;
use std::path::Path;

/// A numeric CSV table: `#` comment lines and blank lines are skipped, the first other line is
/// the header, and a field that is not a number (e.g. `dt_limit`, or an empty field) reads NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, in order.
    pub columns: Vec<String>,
    /// Rows, one value per column.
    pub rows: Vec<Vec<Real>>,
}

impl Table {
    /// Parses CSV text; `what` names the source in errors.
    pub fn parse(text: &str, what: &str) -> Result<Self> {
        let mut lines = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'));
        let Some(header) = lines.next() else {
            bail!("{what}: no header line");
        };
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        let rows = lines
            .map(|l| {
                let mut row: Vec<Real> = l
                    .split(',')
                    .map(|f| f.trim().parse().unwrap_or(Real::NAN))
                    .collect();
                row.resize(columns.len(), Real::NAN);
                row
            })
            .collect();
        Ok(Self { columns, rows })
    }

    /// Reads and parses a CSV file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    fn index(&self, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("no column `{name}` (columns: {})", self.columns.join(", ")))
    }

    /// The series `(x, y)` of two columns, by name.
    pub fn series(&self, x: &str, y: &str) -> Result<Vec<(Real, Real)>> {
        let (i, j) = (self.index(x)?, self.index(y)?);
        Ok(self.rows.iter().map(|r| (r[i], r[j])).collect())
    }

    /// The series `(x, y)` of the rows whose column `key` equals `value`.
    pub fn series_where(
        &self,
        key: &str,
        value: Real,
        x: &str,
        y: &str,
    ) -> Result<Vec<(Real, Real)>> {
        let (k, i, j) = (self.index(key)?, self.index(x)?, self.index(y)?);
        Ok(self
            .rows
            .iter()
            .filter(|r| r[k] == value)
            .map(|r| (r[i], r[j]))
            .collect())
    }

    /// The band `(x, lower, upper)` of three columns, by name.
    pub fn band(&self, x: &str, lower: &str, upper: &str) -> Result<Vec<(Real, Real, Real)>> {
        let (i, j, k) = (self.index(x)?, self.index(lower)?, self.index(upper)?);
        Ok(self.rows.iter().map(|r| (r[i], r[j], r[k])).collect())
    }
}

/// Zhou et al. (1999) / Buchner (2002) sensor P1, TrixiParticles.jl digitisation (`t*`, `p*`).
pub const BUCHNER_P1: &str =
    include_str!("../../../../validation/buchner_2002/reference/buchner_2002_pressure_P1.csv");
/// The same sensor, independent PySPH digitisation (`t*`, `p*`).
pub const BUCHNER_P1_PYSPH: &str = include_str!(
    "../../../../validation/buchner_2002/reference/buchner_2002_pressure_P1_pysph.csv"
);
/// Lobovsky et al. (2014), H = 300 mm, sensor 2 percentiles (`tstar, p2p5, median, p97p5`).
pub const LOBOVSKY_S2: &str = include_str!(
    "../../../../validation/lobovsky_2014/reference/lobovsky_2014_H300_sensor2_percentiles.csv"
);
/// Lobovsky et al. (2014), H = 300 mm, sensors 1, 3, 4 (`sensor, tstar, pstar`).
pub const LOBOVSKY_SENSORS: &str = include_str!(
    "../../../../validation/lobovsky_2014/reference/lobovsky_2014_H300_sensors_pysph.csv"
);

/// Sundsdal et al. (2025), the section's decay-test natural periods (`mode, period_s, omega`).
pub const SUNDSDAL_DECAY_PERIODS: &str =
    include_str!("../../../../validation/sundsdal_2025/reference/decay_periods.csv");

/// Parses an embedded reference table (a failure is a build defect, reported as an error).
pub fn embedded(text: &str, name: &str) -> Result<Table> {
    Table::parse(text, name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_comments_header_and_non_numbers() {
        let t = Table::parse("# note\n\na,b,c\n1,2,x\n3,,5\n4\n", "test").unwrap();
        assert_eq!(t.columns, ["a", "b", "c"]);
        assert_eq!(t.rows.len(), 3);
        assert!(t.rows[0][2].is_nan() && t.rows[1][1].is_nan() && t.rows[2][1].is_nan());
        assert_eq!(t.series("a", "c").unwrap()[1], (3.0, 5.0));
        assert!(t.series("a", "zz").unwrap_err().to_string().contains("zz"));
        assert!(Table::parse("# only\n", "x").is_err());
    }

    #[test]
    fn embedded_references_have_their_documented_rows() {
        // Row counts from the validation README's table.
        let p1 = embedded(BUCHNER_P1, "P1").unwrap();
        assert_eq!(p1.rows.len(), 98);
        assert_eq!(embedded(BUCHNER_P1_PYSPH, "P1").unwrap().rows.len(), 86);
        let s2 = embedded(LOBOVSKY_S2, "S2").unwrap();
        assert_eq!(s2.rows.len(), 2501);
        let sensors = embedded(LOBOVSKY_SENSORS, "S").unwrap();
        assert_eq!(sensors.rows.len(), 238);
        let s1 = sensors
            .series_where("sensor", 1.0, "tstar", "pstar")
            .unwrap();
        // S1 maximum 2.84 at t* = 2.45 (README §3, rounded; the file has 2.843).
        let max = s1
            .iter()
            .fold((0.0, 0.0), |a, &p| if p.1 > a.1 { p } else { a });
        assert_eq!(max, (2.45, 2.843));
    }
}
