//! The four validation cases: resolutions, metrics against the reference data, report rows and
//! plots. Each `*_metrics` function is pure given a run record, so the tests and the ablation
//! use the same definitions as the report.

use super::cases::{execute, with_spacing, CaseId, RunRecord, Scales};
use super::data::{embedded, BUCHNER_P1, BUCHNER_P1_PYSPH, LOBOVSKY_S2, LOBOVSKY_SENSORS};
use super::gates::gate;
use super::metrics::{
    deviation, first_crossing, fraction_inside, map, max_in, moving_average, noise_rms,
    sample_mean, time_mean,
};
use super::{markdown_table, vtu, CaseReport, Fmt, Gate, Row};
use crate::case::{Case, LoadedCase};
use crate::output::plot::{overlay_chart, pressure_snapshot, Band, Series, Style};
use crate::reference::martin_moyce_front;
use anyhow::Result;
use isph::math::Real;
use std::path::Path;

/// The case `id` at spacing `spacing` \[m\] and, if given, end time `end_time` \[s\].
pub fn prepare(id: CaseId, spacing: Real, end_time: Option<Real>) -> Result<LoadedCase> {
    let mut loaded = with_spacing(&id.load()?, spacing)?;
    if let Some(t) = end_time {
        loaded.case.end_time = t;
        loaded.case.output_interval = loaded.case.output_interval.map(|dt| dt.min(t));
    }
    Ok(loaded)
}

/// Runs case `id` (quick or full resolution) into `dir`: its runs, metrics, plots.
pub fn run_case(id: CaseId, quick: bool, dir: &Path) -> Result<CaseReport> {
    match id {
        CaseId::HydrostaticTank => hydrostatic(quick, dir),
        CaseId::MartinMoyce1952 => martin_moyce(quick, dir),
        CaseId::Buchner2002 => buchner(quick, dir),
        CaseId::Lobovsky2014 => lobovsky(quick, dir),
        CaseId::WavemakerBiesel => super::waves::wavemaker_biesel(quick, dir),
        CaseId::SolitaryWaveWall => super::waves::solitary_wave_wall(quick, dir),
        CaseId::FloatingBoxHeave => super::floating::floating_box_heave(quick, dir),
        CaseId::SloshingTank => super::sloshing::sloshing_tank(quick, dir),
        CaseId::Sundsdal2025 => super::sundsdal::sundsdal_2025(quick, dir),
    }
}

fn setup_text(loaded: &LoadedCase) -> String {
    let c = &loaded.case;
    format!(
        "Δx = {} m, tank {:.4} × {:.4} m, t_end = {:.4} s",
        c.particles.spacing, c.tank.max[0], c.tank.max[1], c.end_time
    )
}

// ---------------------------------------------------------------------------------------------
// Hydrostatic tank

/// Window of the centred moving average of the hydrostatic pressure-noise measure \[s\].
pub const HYDROSTATIC_NOISE_WINDOW: Real = 0.1;

/// What the still-water run measured.
#[derive(Clone, Debug)]
pub struct HydrostaticMetrics {
    /// ρ0 g H \[Pa\].
    pub hydrostatic: Real,
    /// Time-mean bed pressure over the last half of the run \[Pa\].
    pub bed_mean: Option<Real>,
    /// RMS of the bed pressure minus its centred 0.1 s moving average over the last half,
    /// divided by ρ0 g H [-].
    pub noise: Option<Real>,
    /// Largest kinetic energy over the last half, divided by ρ0 g H² W / 2 [-].
    pub ke_max: Option<Real>,
    /// Mean kinetic energy over the last 20 % of the run over that in 20–40 % [-].
    pub ke_growth: Option<Real>,
    /// Fluid probes: name, height y \[m\], hydrostatic ρ0 g (H − y) \[Pa\], time mean over the last
    /// half \[Pa\].
    pub fluid: Vec<(String, Real, Real, Option<Real>)>,
}

/// The still-water metrics of a run of the hydrostatic case (probe `p_bed` on the bed, every
/// other pressure probe in the fluid).
pub fn hydrostatic_metrics(case: &Case, record: &RunRecord) -> HydrostaticMetrics {
    let s = Scales::of(case);
    let bed = record.probe("p_bed");
    // The last output time (the run's end up to rounding of the time steps) [s].
    let end = bed.last().map_or(case.end_time, |p| p.0);
    let h = s.depth;
    let width = case.tank.max[0] - case.tank.min[0];
    let energy_scale = 0.5 * s.density * s.gravity * h * h * width;
    let ke = record.diagnostic("kinetic_energy");
    let complete = record.failure.is_none();
    let late = |v: Option<Real>| v.filter(|_| complete);
    let fluid = case
        .probes
        .pressure
        .iter()
        .filter(|p| p.name != "p_bed")
        .map(|p| {
            let y = p.position[1] - case.tank.min[1];
            let mean = late(time_mean(&record.probe(&p.name), 0.5 * end, end));
            (p.name.clone(), y, s.density * s.gravity * (h - y), mean)
        })
        .collect();
    HydrostaticMetrics {
        hydrostatic: s.pressure(),
        bed_mean: late(time_mean(&bed, 0.5 * end, end)),
        noise: late(noise_rms(&bed, HYDROSTATIC_NOISE_WINDOW, 0.5 * end, end))
            .map(|n| n / s.pressure()),
        ke_max: late(max_in(&ke, 0.5 * end, end).map(|(_, e)| e / energy_scale)),
        ke_growth: late(
            sample_mean(&ke, 0.8 * end, end)
                .zip(sample_mean(&ke, 0.2 * end, 0.4 * end))
                .map(|(a, b)| a / b),
        ),
        fluid,
    }
}

fn hydrostatic(quick: bool, dir: &Path) -> Result<CaseReport> {
    let name = CaseId::HydrostaticTank.name();
    let loaded = if quick {
        prepare(CaseId::HydrostaticTank, 0.05, Some(2.0))?
    } else {
        CaseId::HydrostaticTank.load()?
    };
    let record = execute(&loaded, dir);
    let mut rows = Vec::new();
    if let Some(e) = &record.failure {
        rows.push(Row::failed_run(name, e));
    }
    let m = hydrostatic_metrics(&loaded.case, &record);
    rows.push(Row::new(
        name,
        "bed pressure, mean over last half [Pa]",
        m.bed_mean,
        Some(m.hydrostatic),
        gate(CaseId::HydrostaticTank, "bed_pressure"),
        Fmt::Fixed(1),
    ));
    rows.push(Row::new(
        name,
        "bed pressure noise / ρ0gH (0.1 s moving average, last half)",
        m.noise,
        None,
        gate(CaseId::HydrostaticTank, "pressure_noise"),
        Fmt::Sci,
    ));
    for (probe, y, expected, mean) in &m.fluid {
        rows.push(Row::new(
            name,
            &format!("{probe}: pressure at y = {y} m, mean over last half [Pa]"),
            *mean,
            Some(*expected),
            Gate::Report,
            Fmt::Fixed(1),
        ));
    }
    rows.push(Row::new(
        name,
        "max kinetic energy over last half / (ρ0 g H² W/2)",
        m.ke_max,
        None,
        Gate::Report,
        Fmt::Sci,
    ));
    rows.push(Row::new(
        name,
        "KE growth: mean(last 20 %) / mean(20–40 %)",
        m.ke_growth,
        None,
        gate(CaseId::HydrostaticTank, "ke_growth"),
        Fmt::Fixed(3),
    ));
    hydrostatic_plots(&loaded, &record, &m, dir)?;
    Ok(CaseReport {
        name: name.into(),
        setup: setup_text(&loaded),
        rows,
        notes: String::new(),
        wall_seconds: record.wall_seconds,
    })
}

fn hydrostatic_plots(
    loaded: &LoadedCase,
    record: &RunRecord,
    m: &HydrostaticMetrics,
    dir: &Path,
) -> Result<()> {
    let end = loaded.case.end_time;
    let bed = record.probe("p_bed");
    let line = [(0.0, m.hydrostatic), (end, m.hydrostatic)];
    if !bed.is_empty() {
        overlay_chart(
            &dir.join("bed_pressure.png"),
            "Still water: bed pressure at x = 0.5 m",
            "t [s]",
            "p [Pa]",
            &[
                Series {
                    label: "isph, wall sensor on the bed",
                    points: &bed,
                    style: Style::Line,
                },
                Series {
                    label: "ρ0 g H",
                    points: &line,
                    style: Style::Line,
                },
            ],
            None,
        )?;
    }
    let s = Scales::of(&loaded.case);
    let width = loaded.case.tank.max[0] - loaded.case.tank.min[0];
    let scale = 0.5 * s.density * s.gravity * s.depth * s.depth * width;
    let log_ke = map(&record.diagnostic("kinetic_energy"), |t, e| {
        (t, (e / scale).log10())
    });
    if log_ke.iter().any(|p| p.1.is_finite()) {
        overlay_chart(
            &dir.join("kinetic_energy.png"),
            "Still water: spurious kinetic energy",
            "t [s]",
            "log10( E_k / (ρ0 g H² W / 2) )",
            &[Series {
                label: "isph",
                points: &log_ke,
                style: Style::Line,
            }],
            None,
        )?;
    }
    if let Some(last) = vtu::last_frame(dir)? {
        let frame = vtu::read_frame(&last)?;
        pressure_snapshot(
            &dir.join("snapshot_pressure.png"),
            &format!("Still water at t = {:.2} s: pressure", record.last_time()),
            &frame.positions,
            &frame.pressure,
            loaded.case.particles.spacing,
            "p [Pa]",
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Martin & Moyce (1952)

/// Column width a of the Martin & Moyce case \[m\].
pub const MARTIN_MOYCE_A: Real = 0.05715;

/// The front probe as (T, Z) with `T = t √(2g/a)`, `Z = x/a` (back wall at x = 0).
pub fn front_series(case: &Case, record: &RunRecord) -> Vec<(Real, Real)> {
    let g = Scales::of(case).gravity;
    let rate = (2.0 * g / MARTIN_MOYCE_A).sqrt();
    map(&record.probe("front"), |t, x| {
        (t * rate, x / MARTIN_MOYCE_A)
    })
}

/// Largest and RMS |ΔZ| against Martin & Moyce (1952) over the points with T ≤ 3.
pub fn front_deviation(front: &[(Real, Real)]) -> Option<(Real, Real)> {
    deviation(front, &martin_moyce_front(), 3.0)
}

fn martin_moyce(quick: bool, dir: &Path) -> Result<CaseReport> {
    let name = CaseId::MartinMoyce1952.name();
    let resolutions: &[u32] = if quick { &[10, 20] } else { &[20, 40, 80] };
    let (mut rows, mut table, mut fronts, mut wall) = (Vec::new(), Vec::new(), Vec::new(), 0.0);
    for &n in resolutions {
        let loaded = prepare(
            CaseId::MartinMoyce1952,
            MARTIN_MOYCE_A / Real::from(n),
            None,
        )?;
        let label = format!("{name} a/Δx={n}");
        let record = execute(&loaded, &dir.join(format!("a_dx_{n}")));
        wall += record.wall_seconds;
        if let Some(e) = &record.failure {
            rows.push(Row::failed_run(&label, e));
        }
        let front = front_series(&loaded.case, &record);
        let dev = front_deviation(&front);
        rows.push(Row::new(
            &label,
            "max |ΔZ| over the experiment, T ≤ 3",
            dev.map(|d| d.0),
            None,
            gate(CaseId::MartinMoyce1952, "front_deviation"),
            Fmt::Fixed(3),
        ));
        rows.push(Row::new(
            &label,
            "RMS ΔZ, T ≤ 3",
            dev.map(|d| d.1),
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ));
        let show = |v: Option<Real>| v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
        table.push(vec![
            n.to_string(),
            show(dev.map(|d| d.0)),
            show(dev.map(|d| d.1)),
            format!("{:.1}", record.wall_seconds),
            record
                .failure
                .as_ref()
                .map_or("completed".into(), |_| "failed".to_string()),
        ]);
        fronts.push((format!("isph a/Δx = {n}"), front));
    }
    let experiment = martin_moyce_front();
    let mut series: Vec<Series> = fronts
        .iter()
        .map(|(label, points)| Series {
            label,
            points,
            style: Style::Line,
        })
        .collect();
    series.push(Series {
        label: "Martin & Moyce (1952)",
        points: &experiment,
        style: Style::Points,
    });
    overlay_chart(
        &dir.join("front_convergence.png"),
        "Martin & Moyce (1952): surge front, resolution sweep",
        "T = t √(2g/a)",
        "Z = z / a",
        &series,
        None,
    )?;
    let notes = format!(
        "Convergence of the surge front (max and RMS |ΔZ| over the experimental points with T ≤ 3):\n\n{}",
        markdown_table(
            &["a/Δx", "max abs ΔZ", "RMS ΔZ", "wall time [s]", "run"],
            &table
        )
    );
    Ok(CaseReport {
        name: name.into(),
        setup: format!(
            "a/Δx = {}, T ≤ 3.5",
            resolutions
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        rows,
        notes,
        wall_seconds: wall,
    })
}

// ---------------------------------------------------------------------------------------------
// Buchner (2002)

/// p* above which the wall counts as hit (impact time) [-].
pub const IMPACT_THRESHOLD: Real = 0.1;

/// What the Buchner P1 record measured, each with its reference value (same definition applied
/// to the TrixiParticles.jl digitisation). Windows past the end of the run give `None`.
#[derive(Clone, Debug)]
pub struct BuchnerMetrics {
    /// First t* with p* > 0.1: simulated, reference.
    pub impact: (Option<Real>, Option<Real>),
    /// Time mean of p* over the plateau window: simulated, reference.
    pub plateau: (Option<Real>, Option<Real>),
    /// The plateau window actually used, `[3.5, min(5, t*_end)]`.
    pub plateau_window: (Real, Real),
    /// t* of the maximum of p* (0.1 t* moving average) in t* ∈ [5.3, 6.6].
    pub second_peak: (Option<Real>, Option<Real>),
    /// Largest p* in t* ∈ [2.3, 3.2].
    pub impact_peak: (Option<Real>, Option<Real>),
    /// RMS of p* − its 0.2 t* moving average over t* ∈ [3, min(7, t*_end)].
    pub noise: Option<Real>,
}

/// Window of the moving average of the Buchner pressure-noise measure \[t*\].
pub const BUCHNER_NOISE_WINDOW: Real = 0.2;

/// The Buchner metrics of a run (probe `P1`).
pub fn buchner_metrics(case: &Case, record: &RunRecord) -> Result<BuchnerMetrics> {
    let s = Scales::of(case);
    let sim = s.normalise(&record.probe("P1"));
    let reference =
        embedded(BUCHNER_P1, "buchner_2002_pressure_P1.csv")?.series("tstar", "pstar")?;
    let end = sim.last().map_or(0.0, |p| p.0);
    let plateau_window = (3.5, end.min(5.0));
    let plateau = |x: &[(Real, Real)]| time_mean(x, plateau_window.0, plateau_window.1);
    let second = |x: &[(Real, Real)]| {
        (end >= 6.6)
            .then(|| max_in(&moving_average(x, 0.1), 5.3, 6.6).map(|p| p.0))
            .flatten()
    };
    let peak = |x: &[(Real, Real)]| {
        (end >= 3.2)
            .then(|| max_in(x, 2.3, 3.2).map(|p| p.1))
            .flatten()
    };
    Ok(BuchnerMetrics {
        impact: (
            first_crossing(&sim, IMPACT_THRESHOLD),
            first_crossing(&reference, IMPACT_THRESHOLD),
        ),
        plateau: (plateau(&sim), plateau(&reference)),
        plateau_window,
        second_peak: (second(&sim), second(&reference)),
        impact_peak: (peak(&sim), peak(&reference)),
        noise: noise_rms(&sim, BUCHNER_NOISE_WINDOW, 3.0, end.min(7.0)),
    })
}

fn buchner(quick: bool, dir: &Path) -> Result<CaseReport> {
    let name = CaseId::Buchner2002.name();
    let loaded = prepare(CaseId::Buchner2002, if quick { 0.04 } else { 0.01 }, None)?;
    let record = execute(&loaded, dir);
    let mut rows = Vec::new();
    if let Some(e) = &record.failure {
        rows.push(Row::failed_run(name, e));
    }
    let m = buchner_metrics(&loaded.case, &record)?;
    rows.extend([
        Row::new(
            name,
            "P1 impact time t* (first p* > 0.1)",
            m.impact.0,
            m.impact.1,
            gate(CaseId::Buchner2002, "impact_time"),
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            &format!(
                "P1 plateau mean p*, t* ∈ [{}, {:.2}]",
                m.plateau_window.0, m.plateau_window.1
            ),
            m.plateau.0,
            m.plateau.1,
            gate(CaseId::Buchner2002, "plateau_mean"),
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            "P1 second-peak time t* (0.1 t* moving average, t* ∈ [5.3, 6.6])",
            m.second_peak.0,
            m.second_peak.1,
            gate(CaseId::Buchner2002, "second_peak_time"),
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            "P1 impact peak max p*, t* ∈ [2.3, 3.2]",
            m.impact_peak.0,
            m.impact_peak.1,
            Gate::Report,
            Fmt::Fixed(3),
        ),
        Row::new(
            name,
            "P1 noise: RMS(p* − 0.2 t* moving average), t* ∈ [3, 7]",
            m.noise,
            None,
            Gate::Report,
            Fmt::Fixed(4),
        ),
    ]);
    let sim = Scales::of(&loaded.case).normalise(&record.probe("P1"));
    let trixi = embedded(BUCHNER_P1, "P1")?.series("tstar", "pstar")?;
    let pysph = embedded(BUCHNER_P1_PYSPH, "P1 PySPH")?.series("tstar", "pstar")?;
    overlay_chart(
        &dir.join("p1.png"),
        "Buchner (2002) dam break: pressure P1 (y = 0.16 m)",
        "t* = t √(g/H)",
        "p* = p / (ρ g H)",
        &[
            Series {
                label: "isph",
                points: &sim,
                style: Style::Line,
            },
            Series {
                label: "experiment (TrixiParticles.jl digitisation)",
                points: &trixi,
                style: Style::Points,
            },
            Series {
                label: "experiment (PySPH digitisation)",
                points: &pysph,
                style: Style::Points,
            },
        ],
        None,
    )?;
    Ok(CaseReport {
        name: name.into(),
        setup: setup_text(&loaded),
        rows,
        notes: String::new(),
        wall_seconds: record.wall_seconds,
    })
}

// ---------------------------------------------------------------------------------------------
// Lobovsky et al. (2014)

/// Impact time and peak of one Lobovsky sensor: simulated and reference.
#[derive(Clone, Debug)]
pub struct SensorMetrics {
    /// Probe name (S1, S3, S4).
    pub name: &'static str,
    /// First t* with p* > 0.1: simulated, reference.
    pub impact: (Option<Real>, Option<Real>),
    /// Largest p* of the record: simulated, reference.
    pub peak: (Option<Real>, Option<Real>),
}

/// What the Lobovsky run measured.
#[derive(Clone, Debug)]
pub struct LobovskyMetrics {
    /// S1, S3, S4 against the PySPH digitisation.
    pub sensors: Vec<SensorMetrics>,
    /// Fraction of the S2 samples with t* ∈ [2.4, 7] inside the 2.5–97.5 % band, excluding
    /// `s2_excluded`.
    pub s2_fraction: Option<Real>,
    /// The excluded interval: 0.1 in t* after the median's impact (first median p* > 0.1).
    pub s2_excluded: (Real, Real),
}

/// The Lobovsky metrics of a run (probes S1–S4).
pub fn lobovsky_metrics(case: &Case, record: &RunRecord) -> Result<LobovskyMetrics> {
    let s = Scales::of(case);
    let table = embedded(LOBOVSKY_SENSORS, "lobovsky_2014_H300_sensors_pysph.csv")?;
    let peak = |x: &[(Real, Real)]| max_in(x, Real::NEG_INFINITY, Real::INFINITY).map(|p| p.1);
    let mut sensors = Vec::new();
    for (name, k) in [("S1", 1.0), ("S3", 3.0), ("S4", 4.0)] {
        let sim = s.normalise(&record.probe(name));
        let reference = table.series_where("sensor", k, "tstar", "pstar")?;
        sensors.push(SensorMetrics {
            name,
            impact: (
                first_crossing(&sim, IMPACT_THRESHOLD),
                first_crossing(&reference, IMPACT_THRESHOLD),
            ),
            peak: (peak(&sim), peak(&reference)),
        });
    }
    let s2 = embedded(LOBOVSKY_S2, "lobovsky_2014_H300_sensor2_percentiles.csv")?;
    let band = s2.band("tstar", "p2p5", "p97p5")?;
    let median_impact =
        first_crossing(&s2.series("tstar", "median")?, IMPACT_THRESHOLD).unwrap_or(Real::NAN);
    let excluded = (median_impact, median_impact + 0.1);
    let sim2 = s.normalise(&record.probe("S2"));
    Ok(LobovskyMetrics {
        sensors,
        s2_fraction: fraction_inside(&sim2, &band, 2.4, 7.0, excluded),
        s2_excluded: excluded,
    })
}

fn lobovsky(quick: bool, dir: &Path) -> Result<CaseReport> {
    let name = CaseId::Lobovsky2014.name();
    let loaded = prepare(CaseId::Lobovsky2014, if quick { 0.02 } else { 0.005 }, None)?;
    let record = execute(&loaded, dir);
    let mut rows = Vec::new();
    if let Some(e) = &record.failure {
        rows.push(Row::failed_run(name, e));
    }
    let m = lobovsky_metrics(&loaded.case, &record)?;
    for sensor in &m.sensors {
        rows.push(Row::new(
            name,
            &format!("{} impact time t* (first p* > 0.1)", sensor.name),
            sensor.impact.0,
            sensor.impact.1,
            gate(CaseId::Lobovsky2014, "impact_time"),
            Fmt::Fixed(3),
        ));
        rows.push(Row::new(
            name,
            &format!("{} peak p*", sensor.name),
            sensor.peak.0,
            sensor.peak.1,
            Gate::Report,
            Fmt::Fixed(3),
        ));
    }
    rows.push(Row::new(
        name,
        &format!(
            "S2 fraction inside the 2.5–97.5 % band, t* ∈ [2.4, 7] except [{:.2}, {:.2}]",
            m.s2_excluded.0, m.s2_excluded.1
        ),
        m.s2_fraction,
        None,
        gate(CaseId::Lobovsky2014, "band_fraction"),
        Fmt::Percent(1),
    ));
    lobovsky_plots(&loaded, &record, dir)?;
    Ok(CaseReport {
        name: name.into(),
        setup: setup_text(&loaded),
        rows,
        notes: String::new(),
        wall_seconds: record.wall_seconds,
    })
}

fn lobovsky_plots(loaded: &LoadedCase, record: &RunRecord, dir: &Path) -> Result<()> {
    let s = Scales::of(&loaded.case);
    let s2 = embedded(LOBOVSKY_S2, "S2")?;
    let band = s2.band("tstar", "p2p5", "p97p5")?;
    let median = s2.series("tstar", "median")?;
    let sim2 = s.normalise(&record.probe("S2"));
    overlay_chart(
        &dir.join("s2_band.png"),
        "Lobovsky et al. (2014), H = 0.3 m: sensor S2 (y = 15 mm)",
        "t* = t √(g/H)",
        "p* = p / (ρ g H)",
        &[
            Series {
                label: "isph",
                points: &sim2,
                style: Style::Line,
            },
            Series {
                label: "experiment, median",
                points: &median,
                style: Style::Line,
            },
        ],
        Some(Band {
            label: "experiment, 2.5–97.5 %",
            points: &band,
        }),
    )?;
    let table = embedded(LOBOVSKY_SENSORS, "sensors")?;
    for (name, k, y) in [("S1", 1.0, 3), ("S3", 3.0, 30), ("S4", 4.0, 80)] {
        let sim = s.normalise(&record.probe(name));
        let reference = table.series_where("sensor", k, "tstar", "pstar")?;
        let path = dir.join(format!("{}.png", name.to_lowercase()));
        overlay_chart(
            &path,
            &format!("Lobovsky et al. (2014), H = 0.3 m: sensor {name} (y = {y} mm)"),
            "t* = t √(g/H)",
            "p* = p / (ρ g H)",
            &[
                Series {
                    label: "isph",
                    points: &sim,
                    style: Style::Line,
                },
                Series {
                    label: "experiment (PySPH digitisation)",
                    points: &reference,
                    style: Style::Points,
                },
            ],
            None,
        )?;
    }
    Ok(())
}
