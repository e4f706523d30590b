//! `floating_box_heave`: free heave decay of a floating box (`validation/floating_box_heave/case.toml`):
//! equilibrium position against Archimedes, natural period, implied added mass, logarithmic
//! decrement, and the convergence of the body–pressure coupling. Metric functions are pure, so
//! that the tests use the same definitions as the report.

use super::cases::{execute, CaseId, RunRecord};
use super::data::Table;
use super::gates;
use super::metrics::time_mean;
use super::suite::prepare;
use super::waves::chart;
use super::{CaseReport, Fmt, Gate, Row};
use crate::case::{Case, LoadedCase};
use crate::output::plot::{Series, Style};
use crate::structures::StructureMotion;
use anyhow::Result;
use isph::bodies::hydrostatics::{
    added_mass, rectangle_equilibrium, Equilibrium, FloatingRectangle, StillWater,
};
use isph::math::Real;
use isph::waves::analysis::{half_cycles, period_from_crossings};
use std::path::Path;

/// Name of the floating structure in the case (`bodies.csv` columns `box_*`).
pub const BODY: &str = "box";
/// Length of the averaging window at the end of the run \[s\].
pub const MEAN_WINDOW: Real = 1.0;
/// Half-cycles whose extreme is below this fraction of the release offset are noise: the
/// oscillation is taken to have ended there.
pub const NOISE_FRACTION: Real = 0.05;

/// Archimedes' equilibrium of the floating rectangle `name` of the case (uniform density, in
/// water initially at rest at the height of the tallest fluid region); `None` if there is no
/// such floating rectangle with a density.
pub fn archimedes(case: &Case, name: &str) -> Option<Equilibrium> {
    let s = case.structure.iter().find(|s| s.name == name)?;
    let rect = s.rectangle.as_ref()?;
    let StructureMotion::Floating(f) = &s.motion else {
        return None;
    };
    let d = case.dimension - 1;
    let body = FloatingRectangle {
        beam: rect.max[0] - rect.min[0],
        height: rect.max[d] - rect.min[d],
        bottom: rect.min[d],
        density: f.density?,
    };
    let water = StillWater {
        length: case.tank.max[0] - case.tank.min[0],
        bed: case.tank.min[d],
        level: case.tank.min[d] + case.depth_scale(),
        density: case.fluid.density,
    };
    Some(rectangle_equilibrium(&body, &water))
}

/// Body–pressure coupling over the steps of `diagnostics.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// Steps.
    pub steps: usize,
    /// Largest `coupling_iterations` of a step.
    pub max_iterations: usize,
    /// Mean `coupling_iterations` per step.
    pub mean_iterations: Real,
    /// Steps with `coupling_converged` false.
    pub unconverged: usize,
}

/// The coupling columns of `diagnostics.csv` text (`coupling_iterations`, an integer, and
/// `coupling_converged`, `true`/`false`); `None` if a column is missing, a field does not parse,
/// or there is no step.
pub fn coupling_stats(text: &str) -> Option<Coupling> {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let header: Vec<&str> = lines.next()?.split(',').map(str::trim).collect();
    let it = header.iter().position(|c| *c == "coupling_iterations")?;
    let ok = header.iter().position(|c| *c == "coupling_converged")?;
    let (mut steps, mut max, mut sum, mut unconverged) = (0usize, 0usize, 0usize, 0usize);
    for line in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let n: usize = fields.get(it)?.parse().ok()?;
        let converged: bool = fields.get(ok)?.parse().ok()?;
        steps += 1;
        max = max.max(n);
        sum += n;
        unconverged += usize::from(!converged);
    }
    (steps > 0).then(|| Coupling {
        steps,
        max_iterations: max,
        mean_iterations: sum as Real / steps as Real,
        unconverged,
    })
}

/// What the heave-decay run measured.
#[derive(Clone, Debug)]
pub struct FloatingMetrics {
    /// Archimedes' equilibrium (the reference).
    pub equilibrium: Option<Equilibrium>,
    /// Time mean of `box_z` over the last second \[m\].
    pub mean: Option<Real>,
    /// Natural period from the crossings of `box_z` − mean \[s\].
    pub period: Option<Real>,
    /// Added mass implied by the period [kg m⁻¹].
    pub added_mass: Option<Real>,
    /// Logarithmic decrement per period.
    pub log_decrement: Option<Real>,
    /// Complete half cycles used.
    pub half_cycles: usize,
    /// The coupling statistics of `diagnostics.csv`.
    pub coupling: Option<Coupling>,
}

/// The `box_z` series of the run's `bodies.csv` (empty if missing).
pub fn heave_series(record: &RunRecord) -> Vec<(Real, Real)> {
    Table::read(&record.dir.join("bodies.csv"))
        .and_then(|t| t.series("time", &format!("{BODY}_z")))
        .unwrap_or_default()
}

/// The heave-decay metrics of a run. Position metrics need a completed run.
pub fn floating_metrics(case: &Case, record: &RunRecord) -> FloatingMetrics {
    let z = heave_series(record);
    let complete = record.failure.is_none();
    let end = z.last().map_or(case.end_time, |p| p.0);
    let mean = time_mean(&z, end - MEAN_WINDOW, end).filter(|_| complete);
    let equilibrium = archimedes(case, BODY);
    let (times, extremes) = mean.map_or((Vec::new(), Vec::new()), |m| {
        let offset = z.first().map_or(0.0, |p| (p.1 - m).abs());
        half_cycles(&z, m, NOISE_FRACTION * offset)
    });
    let period = period_from_crossings(&times);
    let g = case.gravity_magnitude();
    let added = period
        .zip(equilibrium)
        .map(|(t, e)| added_mass(t, case.fluid.density, g, e.beam, e.mass));
    let coupling = std::fs::read_to_string(record.dir.join("diagnostics.csv"))
        .ok()
        .and_then(|t| coupling_stats(&t));
    FloatingMetrics {
        equilibrium,
        mean,
        period,
        added_mass: added,
        log_decrement: isph::waves::analysis::log_decrement(&extremes),
        half_cycles: extremes.len(),
        coupling,
    }
}

/// Runs the heave decay (quick: same Δx = 0.02 m, to 1.5 s).
pub fn floating_box_heave(quick: bool, dir: &Path) -> Result<CaseReport> {
    let id = CaseId::FloatingBoxHeave;
    let name = id.name();
    let loaded = if quick {
        prepare(id, 0.02, Some(1.5))?
    } else {
        id.load()?
    };
    let record = execute(&loaded, dir);
    let mut rows = Vec::new();
    if let Some(e) = &record.failure {
        rows.push(Row::failed_run(name, e));
    }
    let case = &loaded.case;
    let dx = case.particles.spacing;
    let m = floating_metrics(case, &record);
    rows.push(Row::new(
        name,
        &format!("mean heave position z over the last {MEAN_WINDOW} s vs Archimedes z_eq [m]"),
        m.mean,
        m.equilibrium.map(|e| e.centre),
        Gate::Abs(gates::value(CaseId::FloatingBoxHeave, "equilibrium") * dx),
        Fmt::Fixed(4),
    ));
    rows.push(Row::new(
        name,
        &format!(
            "natural period T_n from the crossings of z − mean ({} half cycles) [s]",
            m.half_cycles
        ),
        m.period,
        None,
        Gate::Report,
        Fmt::Fixed(3),
    ));
    rows.push(Row::new(
        name,
        "implied added mass ρgB (T_n/2π)² − m [kg/m]",
        m.added_mass,
        None,
        Gate::Report,
        Fmt::Fixed(1),
    ));
    rows.push(Row::new(
        name,
        "logarithmic decrement per period (successive half-cycle extremes)",
        m.log_decrement,
        None,
        Gate::Report,
        Fmt::Fixed(3),
    ));
    let c = m.coupling;
    rows.push(Row::new(
        name,
        "coupling iterations per step, max",
        c.map(|c| c.max_iterations as Real),
        None,
        Gate::Report,
        Fmt::Fixed(0),
    ));
    rows.push(Row::new(
        name,
        "coupling iterations per step, mean",
        c.map(|c| c.mean_iterations),
        None,
        Gate::Report,
        Fmt::Fixed(2),
    ));
    rows.push(Row::new(
        name,
        &format!(
            "steps whose coupling did not converge (of {})",
            c.map_or(0, |c| c.steps)
        ),
        c.map(|c| c.unconverged as Real),
        None,
        gates::gate(CaseId::FloatingBoxHeave, "coupling_unconverged"),
        Fmt::Fixed(0),
    ));
    floating_plot(&loaded, &record, &m, dir)?;
    Ok(CaseReport {
        name: name.into(),
        setup: format!(
            "Δx = {dx} m, tank {:.4} × {:.4} m, t_end = {:.4} s",
            case.tank.max[0], case.tank.max[1], case.end_time
        ),
        rows,
        notes: String::new(),
        wall_seconds: record.wall_seconds,
    })
}

fn floating_plot(
    loaded: &LoadedCase,
    record: &RunRecord,
    m: &FloatingMetrics,
    dir: &Path,
) -> Result<()> {
    let z = heave_series(record);
    let (t0, t1) = (0.0, loaded.case.end_time);
    let line = |v: Real| [(t0, v), (t1, v)];
    let archimedes = line(m.equilibrium.map_or(Real::NAN, |e| e.centre));
    chart(
        &dir.join("box_z.png"),
        "Floating box, heave decay: centre height",
        "t [s]",
        "z [m]",
        &[
            Series {
                label: "isph, box_z",
                points: &z,
                style: Style::Line,
            },
            Series {
                label: "Archimedes equilibrium z_eq",
                points: &archimedes,
                style: Style::Line,
            },
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn archimedes_equilibrium_of_the_shipped_box() {
        let case = CaseId::FloatingBoxHeave.load().unwrap().case;
        let e = archimedes(&case, BODY).unwrap();
        // h_eq = (5·0.4 − 0.3·0.14 + 0.3·0.1)/5, z_eq = h_eq − 0.1 + 0.1.
        let level = (5.0 * 0.4 - 0.3 * 0.14 + 0.3 * 0.1) / 5.0;
        assert!(close(e.level, level, 1e-12), "{e:?}");
        assert!(close(e.centre, level, 1e-12));
        assert!(close(e.draft, 0.1, 1e-12) && close(e.mass, 30.0, 1e-9));
        assert_eq!(archimedes(&case, "nonsense"), None);
    }

    #[test]
    fn coupling_columns_are_read_from_the_diagnostics_text() {
        let text = "time,ppe_converged,coupling_iterations,coupling_converged\n\
                    0.001,true,2,true\n0.002,true,5,false\n0.003,true,2,true\n";
        let c = coupling_stats(text).unwrap();
        assert_eq!(
            (c.steps, c.max_iterations, c.unconverged),
            (3, 5, 1),
            "{c:?}"
        );
        assert!(close(c.mean_iterations, 3.0, 1e-12));
        assert_eq!(coupling_stats("time,coupling_iterations\n0.1,2\n"), None);
        assert_eq!(
            coupling_stats("time,coupling_iterations,coupling_converged\n"),
            None
        );
    }
}
