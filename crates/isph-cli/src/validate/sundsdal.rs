//! `sundsdal_2025`: free decays of the 2D ship section of Sundsdal, Greco, Hanssen & Lugni (2025)
//! in still water (`validation/sundsdal_2025/case.toml`, a heave decay, and a roll decay made from
//! it): the heave and roll periods against the experiment's decay tests
//! (`reference/decay_periods.csv`), with the decrements, the mean pose and the body–pressure
//! coupling reported. Metric functions are pure, so that the tests use the
//! same definitions as the report.

use super::cases::{execute, revalidate, CaseId, RunRecord};
use super::data::{embedded, Table, SUNDSDAL_DECAY_PERIODS};
use super::floating::coupling_stats;
use super::gates;
use super::metrics::time_mean;
use super::suite::prepare;
use super::waves::chart;
use super::{CaseReport, Fmt, Gate, Row};
use crate::case::{Case, LoadedCase};
use crate::output::plot::{Series, Style};
use crate::structures::StructureMotion;
use anyhow::{Context, Result};
use isph::math::Real;
use isph::waves::analysis::{half_cycles, log_decrement, period_from_crossings};
use std::path::Path;

/// Name of the floating section in the case (`bodies.csv` columns `section_*`).
pub const BODY: &str = "section";
/// Half cycles whose extreme is below this fraction of the largest excursion after the release
/// are noise: the decay is taken to have ended there.
pub const EXTREME_FRACTION: Real = 0.2;
/// At most this many complete half cycles are used (four periods): later ones carry the waves
/// that the damping zones did not absorb.
pub const MAX_HALF_CYCLES: usize = 8;
/// Spacing \[m\] and end time \[s\] of `--quick`: 4 s after the release, about three periods.
pub const QUICK: (Real, Real) = (0.02, 6.0);

/// A decay record of one degree of freedom.
#[derive(Clone, Debug, PartialEq)]
pub struct Decay {
    /// Time mean of the record from the release to its end (the crossing level).
    pub level: Real,
    /// Damped natural period from the crossings of complete half cycles \[s\].
    pub period: Option<Real>,
    /// Logarithmic decrement per period from the half cycles' extremes.
    pub log_decrement: Option<Real>,
    /// Complete half cycles used.
    pub half_cycles: usize,
}

/// The decay of `series` (time, value) after `release` \[s\]: crossings of its mean after the
/// release, over complete half cycles while their extreme is at least [`EXTREME_FRACTION`] of the
/// largest excursion, at most [`MAX_HALF_CYCLES`]. `None` if the record does not reach past the
/// release.
pub fn decay(series: &[(Real, Real)], release: Real) -> Option<Decay> {
    let after: Vec<(Real, Real)> = series
        .iter()
        .copied()
        .filter(|&(t, _)| t >= release)
        .collect();
    let (start, end) = (after.first()?.0, after.last()?.0);
    let level = time_mean(&after, start, end)?;
    let largest = after
        .iter()
        .map(|&(_, y)| (y - level).abs())
        .fold(0.0, Real::max);
    let (mut times, mut extremes) = half_cycles(&after, level, EXTREME_FRACTION * largest);
    extremes.truncate(MAX_HALF_CYCLES);
    times.truncate(extremes.len() + 1);
    Some(Decay {
        level,
        period: period_from_crossings(&times),
        log_decrement: log_decrement(&extremes),
        half_cycles: extremes.len(),
    })
}

/// The measured decay periods (heave, roll) \[s\] of `reference/decay_periods.csv`.
pub fn measured_periods() -> Result<(Real, Real)> {
    let table = embedded(SUNDSDAL_DECAY_PERIODS, "sundsdal_2025 decay periods")?;
    let period = |mode: Real| -> Result<Real> {
        table
            .series("mode", "period_s")?
            .iter()
            .find(|p| p.0 == mode)
            .map(|p| p.1)
            .with_context(|| format!("decay_periods.csv: no row for mode {mode}"))
    };
    Ok((period(1.0)?, period(2.0)?))
}

/// The release time of the section \[s\], if it floats and is released.
pub fn release_time(case: &Case) -> Option<Real> {
    let s = case.structure.iter().find(|s| s.name == BODY)?;
    match &s.motion {
        StructureMotion::Floating(f) => f.release.as_ref().map(|r| r.time),
        _ => None,
    }
}

/// Heel of the roll decay's release \[rad\].
pub const ROLL_HEEL: Real = 0.1;

/// The roll decay made from the case (a heave decay): released heeled by [`ROLL_HEEL`] at its
/// draft, where the solver floats it (P = 0 on the surface, docs/theory.md eq. 6.3b), at the same
/// time.
pub fn roll_decay(loaded: &LoadedCase) -> Result<LoadedCase> {
    let mut case = loaded.case.clone();
    let s = case
        .structure
        .iter_mut()
        .find(|s| s.name == BODY)
        .context("the case has no structure `section`")?;
    let StructureMotion::Floating(f) = &mut s.motion else {
        anyhow::bail!("the section does not float");
    };
    let release = f.release.as_mut().context("the section is not released")?;
    release.angle = ROLL_HEEL;
    release.offset = None;
    revalidate(loaded, case, "roll decay")
}

/// What a decay run measured.
#[derive(Clone, Debug)]
pub struct DecayMetrics {
    /// Heave (`section_z`).
    pub heave: Option<Decay>,
    /// Roll (`section_angle`).
    pub roll: Option<Decay>,
    /// The reference point's height at rest (where the case puts it: the 0.20 m draft) \[m\].
    pub rest_height: Option<Real>,
    /// Steps whose coupling did not converge, of all steps.
    pub unconverged: Option<(usize, usize)>,
}

/// The decay metrics of a run of the case or of its [`roll_decay`].
pub fn decay_metrics(case: &Case, record: &RunRecord) -> DecayMetrics {
    let bodies = Table::read(&record.dir.join("bodies.csv")).ok();
    let series = |column: &str| -> Vec<(Real, Real)> {
        bodies
            .as_ref()
            .and_then(|t| t.series("time", &format!("{BODY}_{column}")).ok())
            .unwrap_or_default()
    };
    let of = |column: &str| release_time(case).and_then(|t| decay(&series(column), t));
    let rest_height = case
        .structure
        .iter()
        .find(|s| s.name == BODY)
        .and_then(|s| s.reference_point.as_ref())
        .and_then(|p| p.last().copied());
    let unconverged = std::fs::read_to_string(record.dir.join("diagnostics.csv"))
        .ok()
        .and_then(|t| coupling_stats(&t))
        .map(|c| (c.unconverged, c.steps));
    DecayMetrics {
        heave: of("z"),
        roll: of("angle"),
        rest_height,
        unconverged,
    }
}

/// Runs the heave decay (the case) and the roll decay made from it into `dir/heave` and
/// `dir/roll` (full: Δx = 0.0125 m to 8 s; quick: [`QUICK`]).
pub fn sundsdal_2025(quick: bool, dir: &Path) -> Result<CaseReport> {
    let id = CaseId::Sundsdal2025;
    let name = id.name();
    let heave_case = if quick {
        prepare(id, QUICK.0, Some(QUICK.1))?
    } else {
        id.load()?
    };
    let roll_case = roll_decay(&heave_case)?;
    let (heave_ref, roll_ref) = measured_periods()?;
    let mut rows = Vec::new();
    let mut wall_seconds = 0.0;
    let case = &heave_case.case;
    let dx = case.particles.spacing;
    for (loaded, mode, reference) in [
        (&heave_case, "heave", heave_ref),
        (&roll_case, "roll", roll_ref),
    ] {
        let run_dir = dir.join(mode);
        let record = execute(loaded, &run_dir);
        wall_seconds += record.wall_seconds;
        if let Some(e) = &record.failure {
            rows.push(Row::failed_run(name, e));
        }
        let m = decay_metrics(&loaded.case, &record);
        let d = if mode == "heave" { &m.heave } else { &m.roll };
        let what = if mode == "heave" { "z_G" } else { "θ" };
        rows.push(Row::new(
            name,
            &format!(
                "{mode} decay: period from the crossings of {what} − mean ({} half cycles) [s]",
                d.as_ref().map_or(0, |d| d.half_cycles)
            ),
            d.as_ref().and_then(|d| d.period),
            Some(reference),
            gates::gate(id, &format!("{mode}_period")),
            Fmt::Fixed(3),
        ));
        rows.push(Row::new(
            name,
            &format!("{mode} decay: logarithmic decrement per period"),
            d.as_ref().and_then(|d| d.log_decrement),
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ));
        if mode == "heave" {
            rows.push(Row::new(
                name,
                "heave decay: mean z_G after the release − z_G at the 0.20 m draft [Δx] (0 with P = 0 on the surface; −0.5 at the particles)",
                m.heave
                    .as_ref()
                    .zip(m.rest_height)
                    .map(|(d, z)| (d.level - z) / dx),
                None,
                Gate::Report,
                Fmt::Fixed(2),
            ));
        }
        let (unconverged, steps) = m.unconverged.unzip();
        rows.push(Row::new(
            name,
            &format!(
                "{mode} decay: steps whose coupling did not converge (of {})",
                steps.unwrap_or(0)
            ),
            unconverged.map(|n| n as Real),
            None,
            Gate::Report,
            Fmt::Fixed(0),
        ));
        decay_plot(loaded, &run_dir, mode)?;
    }
    Ok(CaseReport {
        name: name.into(),
        setup: format!(
            "Δx = {dx} m, tank {:.2} × {:.2} m, water 1.0 m deep, released at {:.1} s (heave: 0.04 m down; roll: {ROLL_HEEL} rad), t_end = {:.1} s",
            case.tank.max[0],
            case.tank.max[1],
            release_time(case).unwrap_or(Real::NAN),
            case.end_time
        ),
        rows,
        notes: String::new(),
        wall_seconds,
    })
}

fn decay_plot(loaded: &LoadedCase, dir: &Path, mode: &str) -> Result<()> {
    let (column, label) = if mode == "heave" {
        ("z", "z_G [m]")
    } else {
        ("angle", "θ [rad]")
    };
    let points = Table::read(&dir.join("bodies.csv"))
        .and_then(|t| t.series("time", &format!("{BODY}_{column}")))
        .unwrap_or_default();
    let release = release_time(&loaded.case).unwrap_or(0.0);
    let (lo, hi) = points
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    let marker = [(release, lo), (release, hi)];
    chart(
        &dir.join(format!("section_{column}.png")),
        &format!("Sundsdal section, free {mode} decay"),
        "t [s]",
        label,
        &[
            Series {
                label: &format!("isph, section_{column}"),
                points: &points,
                style: Style::Line,
            },
            Series {
                label: "release",
                points: &marker,
                style: Style::Line,
            },
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped cosine sampled like `bodies.csv`: the period and decrement come back.
    #[test]
    fn decay_of_a_damped_cosine() {
        let (period, zeta, release) = (1.2, 0.03, 2.0);
        let w = 2.0 * std::f64::consts::PI / period;
        // Times accumulated as a run writes them (0.01 added 900 times), so that no sample
        // falls exactly on the release.
        let mut t: Real = -0.01;
        let series: Vec<(Real, Real)> = (0..=900)
            .map(|_| {
                t += 0.01;
                let s = (t - release).max(0.0);
                (t, 0.9 + 0.02 * (-zeta * w * s).exp() * (w * s).cos())
            })
            .collect();
        let d = decay(&series, release).unwrap();
        assert_eq!(d.half_cycles, MAX_HALF_CYCLES);
        assert!((d.period.unwrap() / period - 1.0).abs() < 2e-3, "{d:?}");
        // δ = 2π ζ/√(1 − ζ²) per period.
        let delta = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
        assert!(
            (d.log_decrement.unwrap() / delta - 1.0).abs() < 0.05,
            "{d:?}"
        );
        assert!((d.level - 0.9).abs() < 1e-3);
        assert!(decay(&series, 10.0).is_none());
    }

    #[test]
    fn the_shipped_case_is_released_and_the_references_read() {
        let loaded = CaseId::Sundsdal2025.load().unwrap();
        assert_eq!(release_time(&loaded.case), Some(2.0));
        assert_eq!(measured_periods().unwrap(), (1.17, 1.26));
        // The roll decay: same release time, heeled, not lowered.
        let roll = roll_decay(&loaded).unwrap();
        let s = roll.case.structure.iter().find(|s| s.name == BODY).unwrap();
        let StructureMotion::Floating(f) = &s.motion else {
            panic!("not floating")
        };
        let r = f.release.as_ref().unwrap();
        assert_eq!((r.angle, r.time), (ROLL_HEEL, 2.0));
        assert_eq!(r.offset, None);
    }
}
