//! `sloshing_tank`: free sloshing in a closed, fixed tank (issue 23 §1), started from a uniform
//! velocity (the shipped case) and from a tilted surface at rest. The energy the scheme makes
//! (the `total_energy` of `diagnostics.csv` above its value after the first step) against the
//! energy the start gives the fluid, and the first-mode period of the tilted start against
//! linear theory (validation/sloshing_tank/README.md).

use super::cases::{execute, revalidate, CaseId, RunRecord};
use super::gates;
use super::suite::prepare;
use super::{CaseReport, Fmt, Gate, Row};
use crate::case::{Case, LoadedCase, RegionSpec};
use crate::structures::{RigidMotionSpec, TankMotionSpec};
use anyhow::Result;
use isph::math::Real;
use std::path::Path;

/// End of the quick run, three first-mode periods \[s\].
const QUICK_END: Real = 6.2;

/// Surface elevation of the tilted start at the walls \[m\]: `η0(x) = a (1 − 2x/L)`.
const TILT: Real = 0.01;

/// Columns of fluid boxes that make the tilted surface [-] (0.05 m wide in the 1 m tank; the
/// surface is a staircase at the lattice anyway: 1 cm over the half tank is one particle row).
const TILT_COLUMNS: usize = 20;

/// Amplitude of the ring-down run's tank motion \[m\].
const RING_AMPLITUDE: Real = 0.01;

/// The shipped case with its water at rest and its surface tilted by [`TILT`]: a staircase of
/// [`TILT_COLUMNS`] boxes about the same mean depth. A linear tilt puts 8/π² of its amplitude
/// into the first mode (and only odd modes), so `η(0) − η(L)` oscillates at the first-mode
/// period.
fn tilted(loaded: &LoadedCase) -> Result<LoadedCase> {
    let mut case = loaded.case.clone();
    let (x0, x1) = (case.tank.min[0], case.tank.max[0]);
    let (bed, depth) = (case.tank.min[1], mean_depth(&case));
    let width = (x1 - x0) / TILT_COLUMNS as Real;
    case.fluid_region = (0..TILT_COLUMNS)
        .map(|c| {
            let left = x0 + c as Real * width;
            let eta = TILT * (1.0 - 2.0 * (left + 0.5 * width - x0) / (x1 - x0));
            RegionSpec {
                min: vec![left, bed],
                max: vec![left + width, bed + depth + eta],
                velocity: None,
            }
        })
        .collect();
    revalidate(loaded, case, "tilted start")
}

/// The shipped case with its water at rest in a tank that moves along x for one first-mode
/// period `T`, `X(t) = A sin(2πt/T) sin²(πt/T)` ([`RING_AMPLITUDE`]; the envelope starts and
/// ends the motion with zero velocity), and then stands still: the sloshing it leaves rings
/// down in a fixed tank. The motion table is written to `table` (CSV, every 0.01 s). Returns
/// the case and the time the tank stops \[s\].
fn ring_down(loaded: &LoadedCase, table: &Path) -> Result<(LoadedCase, Real)> {
    let mut case = loaded.case.clone();
    let c = &case;
    let period = linear_period(
        c.tank.max[0] - c.tank.min[0],
        mean_depth(c),
        c.gravity_magnitude(),
    );
    let mut csv = String::from("time, x, z, angle\n");
    let steps = (period / 0.01).ceil() as usize;
    for k in 0..=steps {
        let t = period * k as Real / steps as Real;
        let phase = std::f64::consts::PI * t / period;
        let x = RING_AMPLITUDE * (2.0 * phase).sin() * phase.sin().powi(2);
        csv.push_str(&format!("{t}, {x}, 0, 0\n"));
    }
    std::fs::create_dir_all(table.parent().unwrap_or(Path::new(".")))?;
    std::fs::write(table, csv)?;
    for r in &mut case.fluid_region {
        r.velocity = None;
    }
    case.tank_motion = Some(TankMotionSpec {
        pivot: None,
        motion: RigidMotionSpec::Table {
            file: std::path::absolute(table)?,
        },
    });
    Ok((revalidate(loaded, case, "ring-down")?, period))
}

/// Mean still-water depth: the fluid area over the tank length \[m\].
fn mean_depth(case: &Case) -> Real {
    let area: Real = case
        .fluid_region
        .iter()
        .map(|r| {
            r.max
                .iter()
                .zip(&r.min)
                .map(|(a, b)| a - b)
                .product::<Real>()
        })
        .sum();
    area / (case.tank.max[0] - case.tank.min[0])
}

/// Potential energy the fluid regions hold above a level surface at the mean depth,
/// `Σ ½ ρ0 g η² w` over the boxes of width `w` and surface elevation `η` [J/m].
fn released_potential_energy(case: &Case) -> Real {
    let level = case.tank.min[1] + mean_depth(case);
    let g = case.gravity_magnitude();
    case.fluid_region
        .iter()
        .map(|r| {
            let eta = r.max[1] - level;
            0.5 * case.fluid.density * g * eta * eta * (r.max[0] - r.min[0])
        })
        .sum()
}

/// Mean period of the zero up-crossing cycles of `η(left) − η(right)` \[s\] (the probes
/// `eta_left` and `eta_right` of the shipped case) from time `from` \[s\] on, after a centred
/// moving average over `window` \[s\]; `None` without a full cycle. The caller passes the third mode's period: the
/// average removes that mode (the next one a tilt excites) and passes the first with 0.8 of
/// its amplitude and its zero crossings unmoved.
fn first_mode_period(record: &RunRecord, window: Real, from: Real) -> Option<Real> {
    let (left, right) = (record.probe("eta_left"), record.probe("eta_right"));
    let kept = || left.iter().zip(&right).filter(|(l, _)| l.0 >= from);
    let t: Vec<Real> = kept().map(|(l, _)| l.0).collect();
    let difference: Vec<Real> = kept().map(|(l, r)| l.1 - r.1).collect();
    smoothed_period(&t, &difference, window)
}

/// Mean zero up-crossing period of `signal(t)` after a centred moving average over `window`
/// \[s\], over the part of the record a half window from either end; `None` without a full
/// cycle.
fn smoothed_period(t: &[Real], signal: &[Real], window: Real) -> Option<Real> {
    let (first, last) = (*t.first()?, *t.last()?);
    let (mut times, mut smooth) = (Vec::new(), Vec::new());
    for &ti in t {
        if ti < first + 0.5 * window || ti > last - 0.5 * window {
            continue;
        }
        let inside: Vec<Real> = t
            .iter()
            .zip(signal)
            .filter(|(tj, _)| (**tj - ti).abs() <= 0.5 * window)
            .map(|(_, y)| *y)
            .collect();
        times.push(ti);
        smooth.push(inside.iter().sum::<Real>() / inside.len() as Real);
    }
    let waves = isph::waves::analysis::zero_crossing_waves(&times, &smooth);
    (!waves.is_empty()).then(|| waves.iter().map(|w| w.period).sum::<Real>() / waves.len() as Real)
}

/// Initial kinetic energy of the case's fluid regions, `Σ ½ ρ0 |u0|² A` [J/m].
fn initial_kinetic_energy(case: &Case) -> Real {
    case.fluid_region
        .iter()
        .map(|r| {
            let area: Real = r.max.iter().zip(&r.min).map(|(a, b)| a - b).product();
            let u2: Real = r
                .velocity
                .as_ref()
                .map_or(0.0, |u| u.iter().map(|x| x * x).sum());
            0.5 * case.fluid.density * u2 * area
        })
        .sum()
}

/// Linear first-mode period of a tank of length `L` and depth `H`: `ω² = g k tanh(k H)`,
/// `k = π/L` \[s\].
fn linear_period(length: Real, depth: Real, g: Real) -> Real {
    mode_period(length, depth, g, 1)
}

/// Linear period of mode `n` (`k = nπ/L`) \[s\].
fn mode_period(length: Real, depth: Real, g: Real, n: u32) -> Real {
    let k = n as Real * std::f64::consts::PI / length;
    2.0 * std::f64::consts::PI / (g * k * (k * depth).tanh()).sqrt()
}

/// The metrics of a run, over the energy `scale` the start gives the fluid \[J/m\]: the largest
/// energy made after time `from` \[s\] (against the first value from then on), the kinetic
/// energy over the last first-mode period, and the pressure and shifting work at the end.
struct Metrics {
    energy_made: Option<Real>,
    last_kinetic: Option<Real>,
    pressure_work: Option<Real>,
    shifting_work: Option<Real>,
}

fn metrics(case: &Case, record: &RunRecord, scale: Real, from: Real) -> Metrics {
    let k0 = scale;
    let total: Vec<(Real, Real)> = record
        .diagnostic("total_energy")
        .into_iter()
        .filter(|&(t, _)| t >= from)
        .collect();
    let energy_made = total.first().map(|&(_, e0)| {
        total
            .iter()
            .map(|&(_, e)| e - e0)
            .fold(Real::MIN, Real::max)
            / k0
    });
    let g = case.gravity_magnitude();
    let period = linear_period(case.tank.max[0] - case.tank.min[0], mean_depth(case), g);
    let end = record.last_time();
    let last: Vec<Real> = record
        .diagnostic("kinetic_energy")
        .iter()
        .filter(|&&(t, _)| t >= end - period)
        .map(|&(_, e)| e)
        .collect();
    let last_value = |name: &str| record.diagnostic(name).last().map(|&(_, v)| v / k0);
    Metrics {
        energy_made,
        last_kinetic: (!last.is_empty())
            .then(|| last.iter().sum::<Real>() / last.len() as Real / k0),
        pressure_work: last_value("pressure_work"),
        shifting_work: last_value("shifting_work"),
    }
}

/// The rows of one run `what`, its energies over the energy named `scale`.
fn energy_rows(name: &str, what: &str, scale: &str, m: &Metrics) -> [Row; 4] {
    [
        Row::new(
            name,
            &format!("{what}: largest energy made (total_energy above its first value) / {scale}"),
            m.energy_made,
            None,
            gates::gate(CaseId::SloshingTank, "energy_made"),
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            &format!("{what}: mean KE over the last first-mode period / {scale}"),
            m.last_kinetic,
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            &format!("{what}: pressure work at the end / {scale}"),
            m.pressure_work,
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            &format!("{what}: shifting work at the end / {scale}"),
            m.shifting_work,
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ),
    ]
}

/// The energy a run's metrics are measured against.
enum Scale {
    /// Named and known before the run [J/m].
    Given(&'static str, Real),
    /// The mechanical energy above rest when the tank stops, read from the run.
    AtStop,
}

/// One run of the validation.
struct Run<'a> {
    loaded: &'a LoadedCase,
    /// Output folder under the case's.
    folder: &'static str,
    /// Label of its rows.
    what: &'static str,
    scale: Scale,
    /// Start of the measured part \[s\].
    from: Real,
    /// Whether the first-mode period is measured.
    period: bool,
}

/// `KE + PE` at the first sample at or after `stop`, less the potential energy of the first
/// sample (the water at rest) [J/m].
fn sloshing_energy(record: &RunRecord, stop: Real) -> Option<Real> {
    let (ke, pe) = (
        record.diagnostic("kinetic_energy"),
        record.diagnostic("potential_energy"),
    );
    let rest = pe.first()?.1;
    let k = ke.iter().position(|&(t, _)| t >= stop)?;
    Some(ke[k].1 + pe.get(k)?.1 - rest)
}

/// Runs the case: the shipped one (Δx = 0.01 m, ten periods), its tilted start and a
/// ring-down after one period of tank motion, or with `quick` their first three periods at the
/// same spacing (at Δx = 0.02 m, H/Δx = 5, the mode is not resolved).
pub fn sloshing_tank(quick: bool, dir: &Path) -> Result<CaseReport> {
    let id = CaseId::SloshingTank;
    let name = id.name();
    let loaded = if quick {
        prepare(id, 0.01, Some(QUICK_END))?
    } else {
        id.load()?
    };
    let tilt = tilted(&loaded)?;
    let (ring, stop) = ring_down(&loaded, &dir.join("ring_down_motion.csv"))?;
    let mut rows = Vec::new();
    let mut wall_seconds = 0.0;
    let runs = [
        Run {
            loaded: &loaded,
            folder: "uniform",
            what: "uniform u0",
            scale: Scale::Given("initial KE", initial_kinetic_energy(&loaded.case)),
            from: 0.0,
            period: false,
        },
        Run {
            loaded: &tilt,
            folder: "tilted",
            what: "tilted surface",
            scale: Scale::Given("released PE", released_potential_energy(&tilt.case)),
            from: 0.0,
            period: true,
        },
        Run {
            loaded: &ring,
            folder: "ring_down",
            what: "ring-down after a tank motion",
            scale: Scale::AtStop,
            from: stop,
            period: true,
        },
    ];
    for run in runs {
        let record = execute(run.loaded, &dir.join(run.folder));
        wall_seconds += record.wall_seconds;
        if let Some(e) = &record.failure {
            rows.push(Row::failed_run(name, e));
        }
        let (scale_name, scale) = match run.scale {
            Scale::Given(name, value) => (name, Some(value)),
            Scale::AtStop => (
                "sloshing energy at the stop",
                sloshing_energy(&record, run.from),
            ),
        };
        let m = metrics(
            &run.loaded.case,
            &record,
            scale.unwrap_or(Real::NAN),
            run.from,
        );
        rows.extend(energy_rows(name, run.what, scale_name, &m));
        if run.period {
            let c = &run.loaded.case;
            let (length, depth, g) = (
                c.tank.max[0] - c.tank.min[0],
                mean_depth(c),
                c.gravity_magnitude(),
            );
            let theory = linear_period(length, depth, g);
            let window = mode_period(length, depth, g, 3);
            rows.push(Row::new(
                name,
                &format!("{}: first-mode period [s] (up-crossings of η_left − η_right averaged over the 3rd mode's period; reference: linear theory)", run.what),
                first_mode_period(&record, window, run.from),
                Some(theory),
                gates::gate(CaseId::SloshingTank, "first_mode_period"),
                Fmt::Fixed(4),
            ));
        }
    }
    let c = &loaded.case;
    Ok(CaseReport {
        name: name.into(),
        setup: format!(
            "Δx = {} m, tank {:.2} m, depth {:.2} m, t_end = {:.1} s; uniform u0, tilted start, ring-down",
            c.particles.spacing,
            c.tank.max[0] - c.tank.min[0],
            mean_depth(c),
            c.end_time
        ),
        rows,
        notes: String::new(),
        wall_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_energy_and_linear_period_of_the_shipped_tank() {
        let case = CaseId::SloshingTank.load().unwrap().case;
        // ½ ρ0 u0² H L = ½ · 1000 · 0.05² · 0.1 · 1.
        assert!((initial_kinetic_energy(&case) - 0.125).abs() < 1e-12);
        // L = 1 m, H = 0.1 m: ω² = g π tanh(0.1 π), T = 2.052 s.
        let t = linear_period(1.0, 0.1, 9.81);
        assert!((t - 2.052).abs() < 1e-3, "{t}");
    }

    /// The average over the third mode's period takes that mode out of a record of the first
    /// and third modes (the tilt's two largest) and leaves the first mode's period.
    #[test]
    fn smoothed_period_finds_the_first_mode_under_the_third() {
        let (t1, t3) = (
            mode_period(1.0, 0.1, 9.81, 1),
            mode_period(1.0, 0.1, 9.81, 3),
        );
        let t: Vec<Real> = (0..=410).map(|k| 0.05 * k as Real).collect();
        let two_pi = 2.0 * std::f64::consts::PI;
        let y: Vec<Real> = t
            .iter()
            .map(|&s| (two_pi * s / t1).cos() + 0.3 * (two_pi * s / t3 + 0.4).cos())
            .collect();
        let period = smoothed_period(&t, &y, t3).unwrap();
        assert!((period / t1 - 1.0).abs() < 2e-3, "{period} {t1}");
    }

    /// The ring-down's tank moves for one first-mode period, starting and ending at rest, then
    /// holds still; its water starts at rest.
    #[test]
    fn ring_down_moves_the_tank_for_one_period() {
        let loaded = CaseId::SloshingTank.load().unwrap();
        let dir = std::env::temp_dir().join(format!("isph-ring-down-{}", std::process::id()));
        let table = dir.join("motion.csv");
        let (ring, stop) = ring_down(&loaded, &table).unwrap();
        assert!((stop - 2.052).abs() < 1e-3, "{stop}");
        assert_eq!(initial_kinetic_energy(&ring.case), 0.0);
        let text = std::fs::read_to_string(&table).unwrap();
        let x: Vec<Real> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().trim().parse().unwrap())
            .collect();
        let largest = x.iter().fold(0.0, |a: Real, b| a.max(b.abs()));
        assert!(x[0] == 0.0 && x[x.len() - 1].abs() < 1e-12);
        assert!(largest > 0.5 * RING_AMPLITUDE && largest <= RING_AMPLITUDE);
        assert!(ring.case.tank_motion.is_some());
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The tilted start keeps the mean depth and holds the potential energy of a linear tilt,
    /// `½ ρ0 g a² L/3`, less the staircase's `1/N²` (N columns).
    #[test]
    fn tilted_start_keeps_the_depth_and_releases_the_tilt_energy() {
        let loaded = CaseId::SloshingTank.load().unwrap();
        let tilt = tilted(&loaded).unwrap();
        assert!((mean_depth(&tilt.case) - 0.1).abs() < 1e-12);
        assert!(initial_kinetic_energy(&tilt.case) == 0.0);
        let linear = 0.5 * 1000.0 * 9.81 * TILT * TILT / 3.0;
        let n = TILT_COLUMNS as Real;
        let staircase = linear * (1.0 - 1.0 / (n * n));
        let e = released_potential_energy(&tilt.case);
        assert!((e / staircase - 1.0).abs() < 1e-9, "{e} {staircase}");
    }
}
