//! Experimental reference data embedded in the binary, with their provenance.

use isph::math::Real;

/// Martin & Moyce (1952), Part IV, surge front of a collapsing column with n² = 2
/// (Phil. Trans. R. Soc. Lond. A 244:312–324, doi:10.1098/rsta.1952.0006), as transcribed in
/// `validation/martin_moyce_1952/reference/martin_moyce_1952_front.csv` (copied from the
/// project's shared validation folder; its header gives the transcription sources).
const MARTIN_MOYCE_CSV: &str =
    include_str!("../../../validation/martin_moyce_1952/reference/martin_moyce_1952_front.csv");

/// The Martin & Moyce (1952) front table as `(T, Z)` with `T = t√(2g/a)`, `Z = z/a`, excluding
/// the initial condition row (0, 1), which is not a measurement.
pub fn martin_moyce_front() -> Vec<(Real, Real)> {
    let mut rows = MARTIN_MOYCE_CSV
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',');
            let t = f.next()?.trim().parse::<Real>().ok()?;
            let z = f.next()?.trim().parse::<Real>().ok()?;
            Some((t, z))
        })
        .collect::<Vec<_>>();
    rows.retain(|&(t, _)| t > 0.0);
    rows
}

/// Linear interpolation of a time series `(t, y)` sorted by `t` at time `t`; `None` outside it.
pub fn interpolate(series: &[(Real, Real)], t: Real) -> Option<Real> {
    let k = series.partition_point(|&(ts, _)| ts < t);
    if k == 0 {
        return (series.first()?.0 == t).then(|| series[0].1);
    }
    let (t0, y0) = series[k - 1];
    let (t1, y1) = *series.get(k)?;
    Some(y0 + (y1 - y0) * (t - t0) / (t1 - t0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn martin_moyce_table_is_read_whole() {
        let rows = martin_moyce_front();
        assert_eq!(rows.len(), 15, "16 data rows minus the initial condition");
        assert_eq!(rows[0], (0.41, 1.11));
        assert_eq!(*rows.last().unwrap(), (3.33, 4.11));
        assert!(rows.windows(2).all(|w| w[1].0 > w[0].0));
    }

    #[test]
    fn interpolation_is_linear_and_bounded() {
        let s = [(0.0, 0.0), (1.0, 2.0), (3.0, 4.0)];
        assert_eq!(interpolate(&s, 0.5), Some(1.0));
        assert_eq!(interpolate(&s, 2.0), Some(3.0));
        assert_eq!(interpolate(&s, 0.0), Some(0.0));
        assert_eq!(interpolate(&s, 3.5), None);
        assert_eq!(interpolate(&s, -1.0), None);
    }
}
