//! Wave-flume validation cases: `wavemaker_biesel`, a sweep of regular-wave runs against
//! first-order (Biesel) wavemaker theory, and `solitary_wave_wall`, a solitary wave (Goring's
//! piston method) against a vertical wall: amplitude, celerity, run-up and wall pressure.
//!
//! The sweep's cases are generated here (TOML text, checked by the case loader like a file);
//! the solitary wave is the shipped `validation/solitary_wave_wall/case.toml`. Metric functions are
//! pure, so that the tests use the same definitions as the report.

use super::cases::{execute, revalidate, CaseId, RunRecord};
use super::gates;
use super::metrics::{max_in, window};
use super::suite::prepare;
use super::{markdown_table, text_table, CaseReport, Fmt, Gate, Row};
use crate::case::{Case, LoadedCase};
use crate::case::{ElevationProbe, RegionSpec};
use crate::output::plot::{overlay_chart, PlotError, Series, Style};
use crate::structures::{PaddleMotion, PaddleType, WavemakerSpec};
use anyhow::{Context, Result};
use isph::math::Real;
use isph::waves::analysis::{harmonic_amplitude, reflection_three_gauges};
use isph::waves::theory::{
    flap_height_to_stroke, group_velocity, piston_height_to_stroke, su_mirie_runup, Solitary,
};
use std::f64::consts::PI;
use std::path::Path;

/// Writes an overlay chart; a chart with no finite point (a run that failed at once) is skipped
/// rather than an error, so the report still gets written.
pub(super) fn chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<()> {
    match overlay_chart(path, title, x_label, y_label, series, None) {
        Ok(()) | Err(PlotError::NoData { .. }) => Ok(()),
        Err(e) => Err(e.into()),
    }
}

// ---------------------------------------------------------------------------------------------
// Biesel wavemaker sweep

/// Still-water depth h of the sweep \[m\].
pub const BIESEL_DEPTH: Real = 0.3;
/// Gravity g of the sweep [m s⁻²].
pub const BIESEL_G: Real = 9.81;
/// Position of the first gauge g0 from the paddle \[m\] (≥ 3.3 h: evanescent modes have decayed).
pub const BIESEL_X0: Real = 1.0;
/// The full sweep: (kh, H \[m\], Δx \[m\]) for each paddle.
pub const BIESEL_FULL: [(Real, Real, Real); 4] = [
    (0.5, 0.03, 0.02),
    (1.0, 0.03, 0.02),
    (1.8, 0.02, 0.015),
    (2.5, 0.015, 0.01),
];
/// The `--quick` sweep: kh = 1.0 at Δx = 0.03 m with H = 0.045 m (H/Δx = 1.5 as in the full one).
pub const BIESEL_QUICK: [(Real, Real, Real); 1] = [(1.0, 0.045, 0.03)];

/// One regular-wave run of the sweep: its parameters and everything derived from them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BieselRun {
    /// Paddle type.
    pub paddle: PaddleType,
    /// Dimensionless depth kh [-].
    pub kh: Real,
    /// Target wave height H \[m\].
    pub height: Real,
    /// Particle spacing Δx \[m\].
    pub spacing: Real,
}

impl BieselRun {
    /// Wavenumber k = kh/h [rad m⁻¹].
    pub fn k(&self) -> Real {
        self.kh / BIESEL_DEPTH
    }

    /// Wavelength L = 2π/k \[m\].
    pub fn wavelength(&self) -> Real {
        2.0 * PI / self.k()
    }

    /// Angular frequency ω = √(g k tanh kh) [rad s⁻¹].
    pub fn omega(&self) -> Real {
        (BIESEL_G * self.k() * self.kh.tanh()).sqrt()
    }

    /// Period T = 2π/ω \[s\].
    pub fn period(&self) -> Real {
        2.0 * PI / self.omega()
    }

    /// Group velocity c_g = (L/T)/2 (1 + 2kh/sinh 2kh) [m s⁻¹].
    pub fn group_velocity(&self) -> Real {
        group_velocity(self.k(), BIESEL_DEPTH, BIESEL_G)
    }

    /// Gauge stations g0..g3: x0, x0 + L/4, x0 + L/2, x0 + L \[m\].
    pub fn gauges(&self) -> [Real; 4] {
        let l = self.wavelength();
        [0.0, 0.25, 0.5, 1.0].map(|f| BIESEL_X0 + f * l)
    }

    /// Start of the damping zone, x0 + 1.25 L \[m\]; it runs to the tank end.
    pub fn damping_start(&self) -> Real {
        BIESEL_X0 + 1.25 * self.wavelength()
    }

    /// Tank length ⌈(x0 + 2.75 L)/Δx⌉ Δx \[m\].
    pub fn tank_length(&self) -> Real {
        ((BIESEL_X0 + 2.75 * self.wavelength()) / self.spacing).ceil() * self.spacing
    }

    /// Tank height: h + 0.3 m, rounded up to a whole number of spacings (the loader requires
    /// it; every spacing of the sweep divides 0.6 m) \[m\].
    pub fn tank_height(&self) -> Real {
        ((BIESEL_DEPTH + 0.3) / self.spacing - 1e-9).ceil() * self.spacing
    }

    /// End time 2T + (x0 + L)/c_g + 3T \[s\]: the 2-period ramp, the travel of the wave front to
    /// the last gauge, and the 3-period analysis window.
    pub fn end_time(&self) -> Real {
        let t = self.period();
        2.0 * t + (BIESEL_X0 + self.wavelength()) / self.group_velocity() + 3.0 * t
    }

    /// The analysis window, the last three periods [end − 3T, end] \[s\].
    pub fn window(&self) -> (Real, Real) {
        let end = self.end_time();
        (end - 3.0 * self.period(), end)
    }

    /// First-order (Biesel) height-to-stroke ratio H/S of the paddle at this kh [-].
    pub fn height_to_stroke(&self) -> Real {
        match self.paddle {
            PaddleType::Piston => piston_height_to_stroke(self.kh),
            PaddleType::Flap => flap_height_to_stroke(self.k(), BIESEL_DEPTH, 0.0),
        }
    }

    /// The stroke the wavemaker uses, S = H / (H/S) \[m\].
    pub fn stroke(&self) -> Real {
        self.height / self.height_to_stroke()
    }

    /// Folder and file tag, e.g. `piston_kh1.0`.
    pub fn slug(&self) -> String {
        format!("{}_kh{:.1}", self.paddle.name(), self.kh)
    }

    /// Row label, e.g. `wavemaker_biesel piston kh=1.0 Δx=0.02`.
    pub fn label(&self) -> String {
        format!(
            "{} {} kh={:.1} Δx={}",
            CaseId::WavemakerBiesel.name(),
            self.paddle.name(),
            self.kh,
            self.spacing
        )
    }

    /// The run's case: the sweep's template (`validation/wavemaker_biesel/case.toml`) with the
    /// run's spacing, tank, wavemaker, damping zone, gauges and end time.
    pub fn case(&self, template: &Case) -> Case {
        let (len, top, h) = (self.tank_length(), self.tank_height(), BIESEL_DEPTH);
        let mut c = template.clone();
        c.title = format!(
            "Biesel sweep: {}, kh = {}, H = {} m, h = {h} m, Δx = {} m",
            self.paddle.name(),
            self.kh,
            self.height,
            self.spacing
        );
        c.end_time = self.end_time();
        c.fluid.gravity = vec![0.0, -BIESEL_G];
        c.particles.spacing = self.spacing;
        c.tank.min = vec![0.0, 0.0];
        c.tank.max = vec![len, top];
        c.fluid_region = vec![RegionSpec {
            min: vec![0.0, 0.0],
            max: vec![len, h],
            velocity: None,
        }];
        c.wavemaker = Some(WavemakerSpec {
            kind: self.paddle,
            hinge_height: (self.paddle == PaddleType::Flap).then_some(0.0),
            depth: Some(h),
            motion: PaddleMotion::Regular {
                height: self.height,
                period: Some(self.period()),
                wavelength: None,
                ramp_periods: 2.0,
            },
        });
        for zone in &mut c.damping {
            zone.start = self.damping_start();
            zone.end = len;
        }
        c.probes.elevation = self
            .gauges()
            .iter()
            .enumerate()
            .map(|(i, x)| ElevationProbe {
                name: format!("g{i}"),
                x: vec![*x],
            })
            .collect();
        c
    }

    /// The run's case, checked by the loader.
    pub fn load(&self) -> Result<LoadedCase> {
        let template = CaseId::WavemakerBiesel.template()?;
        let case = self.case(&template.case);
        revalidate(&template, case, &self.slug())
            .with_context(|| format!("cannot set up the sweep run {}", self.label()))
    }
}

/// The (kh, H \[m\], Δx \[m\]) points of the sweep.
pub fn biesel_points(quick: bool) -> &'static [(Real, Real, Real)] {
    if quick {
        &BIESEL_QUICK
    } else {
        &BIESEL_FULL
    }
}

/// The runs of the sweep: piston and flap at each (kh, H, Δx).
pub fn biesel_sweep(quick: bool) -> Vec<BieselRun> {
    let points = biesel_points(quick);
    [PaddleType::Piston, PaddleType::Flap]
        .into_iter()
        .flat_map(|paddle| {
            points.iter().map(move |&(kh, height, spacing)| BieselRun {
                paddle,
                kh,
                height,
                spacing,
            })
        })
        .collect()
}

/// Loads (and so checks) every run of the full and quick sweeps; returns the first, standing
/// for the case in `CaseId::load`.
pub fn biesel_load() -> Result<LoadedCase> {
    let mut first = None;
    for run in biesel_sweep(false).into_iter().chain(biesel_sweep(true)) {
        let loaded = run.load()?;
        first.get_or_insert(loaded);
    }
    first.context("the wavemaker sweep is empty")
}

/// Whether `series` has samples at or before `t0` and at or after `t1 − slack`.
fn covers(series: &[(Real, Real)], t0: Real, t1: Real, slack: Real) -> bool {
    matches!((series.first(), series.last()), (Some(a), Some(b)) if a.0 <= t0 + slack && b.0 >= t1 - slack)
}

/// Wave height 2A and phase φ of the component of frequency `omega` over `[t0, t1]`
/// (`η ≈ a + A cos(ωt − φ)`, [`harmonic_amplitude`]); `None` if the series does not cover the
/// window (up to 1 ms) or the fit fails.
pub fn harmonic_height(
    series: &[(Real, Real)],
    omega: Real,
    t0: Real,
    t1: Real,
) -> Option<(Real, Real)> {
    if !covers(series, t0, t1, 1e-3) {
        return None;
    }
    let w = window(series, t0, t1 + 1e-9);
    let (t, eta): (Vec<Real>, Vec<Real>) = w.into_iter().unzip();
    let (a, phase) = harmonic_amplitude(&t, &eta, omega);
    (a.is_finite() && phase.is_finite()).then_some((2.0 * a, phase))
}

/// What one sweep run measured.
#[derive(Clone, Debug, Default)]
pub struct BieselMetrics {
    /// Wave height at g0 (2 × harmonic amplitude at ω over the window) \[m\] and its phase \[rad\].
    pub g0: Option<(Real, Real)>,
    /// Wave height at g3 \[m\].
    pub g3: Option<Real>,
    /// Decay per wavelength 1 − H(g3)/H(g0) [-].
    pub decay: Option<Real>,
    /// Reflection coefficient K_r from g0, g1, g2 (Mansard & Funke 1980) [-].
    pub reflection: Option<Real>,
}

/// The sweep metrics of a run (gauges g0..g3 of [`BieselRun::toml`]).
pub fn biesel_metrics(run: &BieselRun, record: &RunRecord) -> BieselMetrics {
    let (t0, t1) = run.window();
    let omega = run.omega();
    let gauges: Vec<Vec<(Real, Real)>> = (0..4).map(|i| record.probe(&format!("g{i}"))).collect();
    let g0 = harmonic_height(&gauges[0], omega, t0, t1);
    let g3 = harmonic_height(&gauges[3], omega, t0, t1).map(|h| h.0);
    let decay = g0.zip(g3).map(|(a, b)| 1.0 - b / a.0);
    let reflection = covers(&gauges[0], t0, t1, 1e-3)
        .then(|| {
            let rows: Vec<Vec<(Real, Real)>> = gauges[..3]
                .iter()
                .map(|g| window(g, t0, t1 + 1e-9))
                .collect();
            let t: Vec<Real> = rows[0].iter().map(|p| p.0).collect();
            let etas: Vec<Vec<Real>> = rows
                .iter()
                .map(|r| r.iter().map(|p| p.1).collect())
                .collect();
            if etas.iter().any(|e| e.len() != t.len()) {
                return None;
            }
            let xs = run.gauges();
            reflection_three_gauges(
                &t,
                [&etas[0], &etas[1], &etas[2]],
                [xs[0], xs[1], xs[2]],
                omega,
                run.k(),
            )
            .map(|r| r.coefficient)
        })
        .flatten();
    BieselMetrics {
        g0,
        g3,
        decay,
        reflection,
    }
}

/// Runs the sweep (quick or full) into `dir/<paddle>_kh<kh>/`: report rows, the table, plots.
pub fn wavemaker_biesel(quick: bool, dir: &Path) -> Result<CaseReport> {
    let runs = biesel_sweep(quick);
    let (mut rows, mut table, mut wall) = (Vec::new(), Vec::new(), 0.0);
    let mut measured: Vec<(PaddleType, Real, Real)> = Vec::new();
    for run in &runs {
        let loaded = run.load()?;
        let label = run.label();
        crate::tell!(
            "validate: {label}: T = {:.4} s, L = {:.4} m, tank {:.3} m, t_end = {:.3} s ...",
            run.period(),
            run.wavelength(),
            run.tank_length(),
            run.end_time()
        );
        let record = execute(&loaded, &dir.join(run.slug()));
        wall += record.wall_seconds;
        if let Some(e) = &record.failure {
            rows.push(Row::failed_run(&label, e));
        }
        let m = biesel_metrics(run, &record);
        let h0 = m.g0.map(|g| g.0);
        rows.push(Row::new(
            &label,
            "H at g0 = 2 × harmonic amplitude at ω, last 3 T [m]",
            h0,
            Some(run.height),
            gates::gate(CaseId::WavemakerBiesel, "wave_height"),
            Fmt::Fixed(4),
        ));
        rows.push(Row::new(
            &label,
            "decay per wavelength 1 − H(g3)/H(g0)",
            m.decay,
            None,
            Gate::Report,
            Fmt::Percent(1),
        ));
        rows.push(Row::new(
            &label,
            "reflection coefficient K_r (g0, g1, g2; Mansard & Funke)",
            m.reflection,
            None,
            Gate::Report,
            Fmt::Fixed(3),
        ));
        let show = |v: Option<Real>, f: &dyn Fn(Real) -> String| v.map_or("n/a".into(), f);
        table.push(vec![
            run.paddle.name().to_string(),
            format!("{:.1}", run.kh),
            format!("{:.4}", run.period()),
            format!("{:.4}", run.wavelength()),
            format!("{}", run.spacing),
            format!("{}", run.height),
            show(h0, &|h| format!("{h:.4}")),
            show(h0, &|h| format!("{:+.1}", 100.0 * (h / run.height - 1.0))),
            show(m.decay, &|d| format!("{:.1}", 100.0 * d)),
            show(m.reflection, &|r| format!("{r:.3}")),
        ]);
        if let Some(h) = h0 {
            measured.push((run.paddle, run.kh, h / run.stroke()));
        }
        biesel_run_plot(run, &record, &m, dir)?;
    }
    biesel_transfer_plot(&measured, dir)?;
    let header = [
        "paddle",
        "kh",
        "T [s]",
        "L [m]",
        "Δx [m]",
        "target H [m]",
        "H at g0 [m]",
        "error [%]",
        "decay per L [%]",
        "K_r",
    ];
    let title = if quick {
        "Sweep (quick: kh = 1.0 only, Δx = 0.03 m, H = 0.045 m)"
    } else {
        "Sweep (full)"
    };
    crate::say!(
        "\nwavemaker_biesel: {title}\n{}",
        text_table(&header, &table)
    );
    let notes = format!(
        "{title}; h = {BIESEL_DEPTH} m, gauges at x0 = {BIESEL_X0} m + 0, L/4, L/2, L; window: the \
         last 3 periods. Height error tolerance ± {:.0} % (indicative).\n\n{}\nPlots: \
         `g0_<paddle>_kh<kh>.png` (g0 against the phase-fitted linear wave), `biesel.png` \
         (measured H/S against the Biesel curves).\n",
        100.0 * gates::value(CaseId::WavemakerBiesel, "wave_height"),
        markdown_table(&header, &table)
    );
    Ok(CaseReport {
        name: CaseId::WavemakerBiesel.name().into(),
        setup: format!(
            "{} runs{}, h = {BIESEL_DEPTH} m, kh = {}",
            runs.len(),
            if quick { " (quick)" } else { "" },
            biesel_points(quick)
                .iter()
                .map(|p| format!("{:.1}", p.0))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        rows,
        notes,
        wall_seconds: wall,
    })
}

fn biesel_run_plot(
    run: &BieselRun,
    record: &RunRecord,
    m: &BieselMetrics,
    dir: &Path,
) -> Result<()> {
    let eta: Vec<(Real, Real)> = record
        .probe("g0")
        .into_iter()
        .map(|(t, z)| (t, z - BIESEL_DEPTH))
        .collect();
    let (t0, t1) = run.window();
    let omega = run.omega();
    let theory: Vec<(Real, Real)> = m.g0.map_or(Vec::new(), |(_, phase)| {
        let n = 400;
        (0..=n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as Real / n as Real;
                (t, 0.5 * run.height * (omega * t - phase).cos())
            })
            .collect()
    });
    let theory_label = format!(
        "linear wave, H = {} m, phase fitted on [{t0:.2}, {t1:.2}] s",
        run.height
    );
    chart(
        &dir.join(format!("g0_{}.png", run.slug())),
        &format!(
            "Biesel sweep: {}, kh = {:.1}, T = {:.3} s, Δx = {} m, gauge g0 (x = {} m)",
            run.paddle.name(),
            run.kh,
            run.period(),
            run.spacing,
            BIESEL_X0
        ),
        "t [s]",
        "η [m]",
        &[
            Series {
                label: "isph, g0",
                points: &eta,
                style: Style::Line,
            },
            Series {
                label: &theory_label,
                points: &theory,
                style: Style::Line,
            },
        ],
    )
}

fn biesel_transfer_plot(measured: &[(PaddleType, Real, Real)], dir: &Path) -> Result<()> {
    let curve = |f: &dyn Fn(Real) -> Real| -> Vec<(Real, Real)> {
        (1..=300)
            .map(|i| {
                let kh = 0.01 * i as Real;
                (kh, f(kh))
            })
            .collect()
    };
    let piston = curve(&piston_height_to_stroke);
    let flap = curve(&|kh| flap_height_to_stroke(kh / BIESEL_DEPTH, BIESEL_DEPTH, 0.0));
    let points = |p: PaddleType| -> Vec<(Real, Real)> {
        measured
            .iter()
            .filter(|m| m.0 == p)
            .map(|m| (m.1, m.2))
            .collect()
    };
    let (mp, mf) = (points(PaddleType::Piston), points(PaddleType::Flap));
    chart(
        &dir.join("biesel.png"),
        "Wavemaker transfer function: H/S against kh (h = 0.3 m)",
        "kh",
        "H / S",
        &[
            Series {
                label: "Biesel, piston",
                points: &piston,
                style: Style::Line,
            },
            Series {
                label: "Biesel, flap hinged at the bed",
                points: &flap,
                style: Style::Line,
            },
            Series {
                label: "isph, piston (H at g0 / stroke used)",
                points: &mp,
                style: Style::Points,
            },
            Series {
                label: "isph, flap (H at g0 / stroke used)",
                points: &mf,
                style: Style::Points,
            },
        ],
    )
}

// ---------------------------------------------------------------------------------------------
// Solitary wave against a wall

/// The crest of a record in `[t0, t1]`: the time of the largest sample refined by the vertex
/// of the parabola through it and its two neighbours (within half a sample spacing; the sample's
/// own time at an end of the record), and the largest sample's value. `None` if the window holds
/// no finite sample.
pub fn crest(series: &[(Real, Real)], t0: Real, t1: Real) -> Option<(Real, Real)> {
    let (t_max, y_max) = max_in(series, t0, t1)?;
    let i = series.iter().position(|&(t, y)| t == t_max && y == y_max)?;
    if i == 0 || i + 1 >= series.len() {
        return Some((t_max, y_max));
    }
    let ((ta, ya), (tb, yb)) = (series[i - 1], series[i + 1]);
    if ta < t0 || tb > t1 || !ya.is_finite() || !yb.is_finite() {
        return Some((t_max, y_max));
    }
    // Parabola y(s) = y + p s + c s² through (−a, ya), (0, y), (b, yb), a, b > 0:
    // (ya − y)/a = −p + c a and (yb − y)/b = p + c b; its vertex is at s = −p/(2c).
    let (a, b) = (t_max - ta, tb - t_max);
    let (da, db) = ((ya - y_max) / a, (yb - y_max) / b);
    let curvature = (da + db) / (a + b);
    if curvature >= 0.0 || !curvature.is_finite() {
        return Some((t_max, y_max));
    }
    let p = (db * a - da * b) / (a + b);
    let s = (-p / (2.0 * curvature)).clamp(-0.5 * a, 0.5 * b);
    Some((t_max + s, y_max))
}

/// Propagation speed between two gauges `(x_a, t_a)`, `(x_b, t_b)`: `(x_b − x_a)/(t_b − t_a)`
/// [m s⁻¹]; `None` unless the wave reaches b after a.
pub fn celerity_between(a: (Real, Real), b: (Real, Real)) -> Option<Real> {
    let dt = b.1 - a.1;
    (dt > 0.0).then(|| (b.0 - a.0) / dt)
}

/// One elevation gauge's incident crest.
#[derive(Clone, Debug)]
pub struct GaugeCrest {
    /// Probe name.
    pub name: String,
    /// Station x \[m\].
    pub x: Real,
    /// Crest time \[s\] and amplitude (largest elevation − h) \[m\] before the run-up peak at the wall.
    pub crest: Option<(Real, Real)>,
}

/// What the solitary-wave run measured.
#[derive(Clone, Debug)]
pub struct SolitaryMetrics {
    /// Still-water depth h \[m\].
    pub depth: Real,
    /// Wave height H \[m\] of the paddle motion.
    pub height: Real,
    /// Gauges g2..g5 (the elevation probes other than `wall`).
    pub gauges: Vec<GaugeCrest>,
    /// Celerity from the crest times at g2 and g5 [m s⁻¹].
    pub celerity: Option<Real>,
    /// Time \[s\] and height above h \[m\] of the largest elevation at the `wall` gauge.
    pub runup: Option<(Real, Real)>,
    /// The `wall` gauge's reading at t = 0 minus h \[m\] (still water: its offset).
    pub wall_offset: Option<Real>,
    /// Wall pressure sensors: name, height z \[m\], largest pressure \[Pa\].
    pub pressures: Vec<(String, Real, Option<Real>)>,
}

/// The solitary-wave metrics of a run. Each gauge's incident crest is the largest elevation up
/// to the time of the run-up peak at the wall gauge (the reflected wave comes back later).
/// Everything is `None` when the run did not complete.
pub fn solitary_metrics(loaded: &LoadedCase, record: &RunRecord) -> SolitaryMetrics {
    let c = &loaded.case;
    let depth = c.depth_scale();
    let height = match c.wavemaker.as_ref().map(|w| &w.motion) {
        Some(crate::structures::PaddleMotion::Solitary { height }) => *height,
        _ => Real::NAN,
    };
    let complete = record.failure.is_none();
    let wall = record.probe("wall");
    let peak = complete
        .then(|| crest(&wall, Real::NEG_INFINITY, Real::INFINITY))
        .flatten();
    let runup = peak.map(|(t, z)| (t, z - depth));
    let cut = peak.map_or(Real::NAN, |p| p.0);
    let gauges: Vec<GaugeCrest> = c
        .probes
        .elevation
        .iter()
        .filter(|p| p.name != "wall")
        .map(|p| GaugeCrest {
            name: p.name.clone(),
            x: p.x[0],
            crest: crest(&record.probe(&p.name), Real::NEG_INFINITY, cut)
                .map(|(t, z)| (t, z - depth)),
        })
        .collect();
    let at = |name: &str| {
        gauges
            .iter()
            .find(|g| g.name == name)
            .and_then(|g| g.crest.map(|c| (g.x, c.0)))
    };
    let celerity = at("g2")
        .zip(at("g5"))
        .and_then(|(a, b)| celerity_between(a, b));
    let pressures = c
        .probes
        .pressure
        .iter()
        .map(|p| {
            let series = record.probe(&p.name);
            let max = complete
                .then(|| max_in(&series, Real::NEG_INFINITY, Real::INFINITY).map(|m| m.1))
                .flatten();
            (p.name.clone(), p.position[1] - c.tank.min[1], max)
        })
        .collect();
    SolitaryMetrics {
        depth,
        height,
        gauges,
        celerity,
        runup,
        wall_offset: wall.first().map(|p| p.1 - depth),
        pressures,
    }
}

/// Runs the solitary wave against the wall (quick: Δx = 0.03 m to 6 s).
pub fn solitary_wave_wall(quick: bool, dir: &Path) -> Result<CaseReport> {
    let id = CaseId::SolitaryWaveWall;
    let name = id.name();
    let loaded = if quick {
        prepare(id, 0.03, Some(6.0))?
    } else {
        id.load()?
    };
    let record = execute(&loaded, dir);
    let mut rows = Vec::new();
    if let Some(e) = &record.failure {
        rows.push(Row::failed_run(name, e));
    }
    let m = solitary_metrics(&loaded, &record);
    let c = &loaded.case;
    let g = c.gravity_magnitude();
    let wave = Solitary {
        height: m.height,
        depth: m.depth,
        g,
    };
    let (lo, hi) = (
        gates::value(CaseId::SolitaryWaveWall, "amplitude_low"),
        gates::value(CaseId::SolitaryWaveWall, "amplitude_high"),
    );
    for gauge in &m.gauges {
        let amplitude = gauge.crest.map(|c| c.1);
        let metric = format!(
            "{}: amplitude (max η before the run-up peak) [m]",
            gauge.name
        );
        if gauge.name == "g2" {
            rows.push(Row::new(
                name,
                &format!("{metric}, ≥ H {:+.0} %", 100.0 * lo),
                amplitude,
                Some(m.height),
                Gate::AtLeast((1.0 + lo) * m.height),
                Fmt::Fixed(4),
            ));
            rows.push(Row::new(
                name,
                &format!("{metric}, ≤ H {:+.0} %", 100.0 * hi),
                amplitude,
                Some(m.height),
                Gate::AtMost((1.0 + hi) * m.height),
                Fmt::Fixed(4),
            ));
        } else {
            rows.push(Row::new(
                name,
                &metric,
                amplitude,
                Some(m.height),
                Gate::Report,
                Fmt::Fixed(4),
            ));
        }
    }
    rows.push(Row::new(
        name,
        "celerity (x5 − x2)/(t5 − t2) from the crest times [m/s]",
        m.celerity,
        Some(wave.celerity()),
        gates::gate(CaseId::SolitaryWaveWall, "celerity"),
        Fmt::Fixed(3),
    ));
    let r_theory = su_mirie_runup(m.height, m.depth);
    rows.push(Row::new(
        name,
        "max run-up R at the wall (wall gauge, max η) vs Su & Mirie (1980) [m]",
        m.runup.map(|r| r.1),
        Some(r_theory),
        gates::gate(CaseId::SolitaryWaveWall, "runup"),
        Fmt::Fixed(4),
    ));
    rows.push(Row::new(
        name,
        "wall gauge still-water offset (reading at t = 0 − h) [m]",
        m.wall_offset,
        Some(0.0),
        Gate::Report,
        Fmt::Fixed(4),
    ));
    let rho = c.fluid.density;
    for (probe, z, peak) in &m.pressures {
        let hydrostatic = m.runup.map(|r| rho * g * (m.depth + r.1 - z));
        rows.push(Row::new(
            name,
            &format!(
                "{probe}: peak wall pressure, z = {z} m (ref: ρg(h + R − z), R measured) [Pa]"
            ),
            *peak,
            hydrostatic,
            Gate::Report,
            Fmt::Fixed(0),
        ));
    }
    solitary_plots(&loaded, &record, m.depth, dir)?;
    Ok(CaseReport {
        name: name.into(),
        setup: format!(
            "Δx = {} m, tank {:.4} × {:.4} m, t_end = {:.4} s, H/h = {:.2}",
            c.particles.spacing,
            c.tank.max[0],
            c.tank.max[1],
            c.end_time,
            m.height / m.depth
        ),
        rows,
        notes: String::new(),
        wall_seconds: record.wall_seconds,
    })
}

fn solitary_plots(loaded: &LoadedCase, record: &RunRecord, depth: Real, dir: &Path) -> Result<()> {
    let gauges: Vec<(String, Vec<(Real, Real)>)> = loaded
        .case
        .probes
        .elevation
        .iter()
        .map(|p| {
            let eta = record
                .probe(&p.name)
                .into_iter()
                .map(|(t, z)| (t, z - depth))
                .collect();
            (format!("{} (x = {} m)", p.name, p.x[0]), eta)
        })
        .collect();
    let series: Vec<Series> = gauges
        .iter()
        .map(|(label, points)| Series {
            label,
            points,
            style: Style::Line,
        })
        .collect();
    chart(
        &dir.join("gauges.png"),
        "Solitary wave H/h = 0.3 against a wall: free-surface elevation",
        "t [s]",
        "η [m]",
        &series,
    )?;
    let pressures: Vec<(String, Vec<(Real, Real)>)> = loaded
        .case
        .probes
        .pressure
        .iter()
        .map(|p| {
            (
                format!("{} (z = {} m)", p.name, p.position[1]),
                record.probe(&p.name),
            )
        })
        .collect();
    let series: Vec<Series> = pressures
        .iter()
        .map(|(label, points)| Series {
            label,
            points,
            style: Style::Line,
        })
        .collect();
    chart(
        &dir.join("wall_pressure.png"),
        "Solitary wave H/h = 0.3 against a wall: wall pressure",
        "t [s]",
        "p [Pa]",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn sweep_parameters_follow_the_brief() {
        let full = biesel_sweep(false);
        assert_eq!(full.len(), 8);
        assert_eq!(biesel_sweep(true).len(), 2);
        let r = BieselRun {
            paddle: PaddleType::Piston,
            kh: 1.0,
            height: 0.03,
            spacing: 0.02,
        };
        // k = 1/0.3, ω² = g k tanh 1.
        let omega = (9.81 / 0.3 * (1.0 as Real).tanh()).sqrt();
        assert!(close(r.omega(), omega, 1e-12));
        let cg = 0.5 * (r.wavelength() / r.period()) * (1.0 + 2.0 / (2.0 as Real).sinh());
        assert!(close(r.group_velocity(), cg, 1e-12));
        let end = 5.0 * r.period() + (1.0 + r.wavelength()) / cg;
        assert!(close(r.end_time(), end, 1e-12));
        let l = r.wavelength();
        assert!(close(r.tank_length(), 6.2, 1e-9), "{}", r.tank_length());
        assert!(r.tank_length() >= 1.0 + 2.75 * l);
        assert!(close(r.gauges()[3], 1.0 + l, 1e-12));
        assert!(close(r.tank_height(), 0.6, 1e-12));
        let odd = BieselRun {
            spacing: 0.014,
            ..r
        };
        assert!(close(odd.tank_height(), 43.0 * 0.014, 1e-12));
        assert!(close(
            r.stroke() * piston_height_to_stroke(1.0),
            0.03,
            1e-15
        ));
    }

    #[test]
    fn every_sweep_case_loads() {
        let loaded = biesel_load().unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(loaded.name, "wavemaker_biesel");
        let flap = biesel_sweep(true)[1];
        let case = flap.load().unwrap().case;
        assert_eq!(case.probes.elevation.len(), 4);
        assert_eq!(case.damping.len(), 1);
        assert!(close(case.end_time, flap.end_time(), 1e-12));
    }

    #[test]
    fn harmonic_height_of_a_sine_and_reflection_of_a_progressive_wave() {
        let run = biesel_sweep(true)[0];
        let (omega, k, h) = (run.omega(), run.k(), 0.045);
        let xs = run.gauges();
        let (t0, t1) = run.window();
        let samples = |x: Real| -> Vec<(Real, Real)> {
            (0..=((t1 + 0.5) / 0.01) as usize)
                .map(|i| {
                    let t = 0.01 * i as Real;
                    (t, 0.3 + 0.5 * h * (k * x - omega * t).cos())
                })
                .collect()
        };
        let g0 = samples(xs[0]);
        let (height, _) = harmonic_height(&g0, omega, t0, t1).unwrap();
        assert!(close(height, h, 1e-9), "{height}");
        assert_eq!(harmonic_height(&g0, omega, t0, t1 + 10.0), None);
        // A purely progressive wave has no reflection.
        let record = RunRecord {
            dir: Path::new(".").into(),
            probes: super::super::data::Table {
                columns: vec![
                    "time".into(),
                    "g0".into(),
                    "g1".into(),
                    "g2".into(),
                    "g3".into(),
                ],
                rows: (0..g0.len())
                    .map(|i| {
                        let mut r = vec![g0[i].0];
                        r.extend(xs.iter().map(|&x| samples(x)[i].1));
                        r
                    })
                    .collect(),
            },
            diagnostics: super::super::data::Table {
                columns: vec![],
                rows: vec![],
            },
            wall_seconds: 0.0,
            failure: None,
        };
        let m = biesel_metrics(&run, &record);
        assert!(m.reflection.unwrap() < 1e-6, "{:?}", m.reflection);
        assert!(m.decay.unwrap().abs() < 1e-9);
    }

    #[test]
    fn crest_time_is_refined_between_samples() {
        // A solitary-wave profile passing x = 0 at t = 1.2345 s, sampled every 0.01 s.
        let wave = Solitary {
            height: 0.09,
            depth: 0.3,
            g: 9.81,
        };
        let tc = 1.2345;
        let s: Vec<(Real, Real)> = (0..300)
            .map(|i| {
                let t = 0.01 * i as Real;
                (t, 0.3 + wave.elevation(0.0, t - tc, 0.0))
            })
            .collect();
        let (t, z) = crest(&s, 0.0, 3.0).unwrap();
        assert!(close(t, tc, 2e-4), "{t}");
        assert!(z <= 0.39 + 1e-12 && z > 0.389);
        // At the end of the window the sample itself is returned.
        let (t, _) = crest(&s, 0.0, 1.0).unwrap();
        assert!(close(t, 1.0, 1e-12));
        assert_eq!(crest(&s, 5.0, 6.0), None);
    }

    #[test]
    fn celerity_and_incident_crests_with_a_reflected_wave() {
        // Incident crest at g2 (x = 2) at t = 1, at g5 (x = 5) at t = 1 + 3/c; reflected from a
        // wall at x = 6 (image source), both through x: the incident crest comes first.
        let wave = Solitary {
            height: 0.09,
            depth: 0.3,
            g: 9.81,
        };
        let c = wave.celerity();
        let eta =
            |x: Real, t: Real| wave.elevation(x, t, 2.0 - c) + wave.elevation(12.0 - x, t, 2.0 - c);
        let record = |x: Real| -> Vec<(Real, Real)> {
            (0..600)
                .map(|i| {
                    let t = 0.01 * i as Real;
                    (t, eta(x, t))
                })
                .collect()
        };
        let wall = crest(&record(6.0), 0.0, 6.0).unwrap();
        assert!(close(wall.0, 1.0 + 4.0 / c, 5e-3), "{wall:?}");
        let a = crest(&record(2.0), 0.0, wall.0).unwrap();
        let b = crest(&record(5.0), 0.0, wall.0).unwrap();
        let speed = celerity_between((2.0, a.0), (5.0, b.0)).unwrap();
        assert!((speed / c - 1.0).abs() < 0.01, "{speed} vs {c}");
        assert!(close(a.1, 0.09, 1e-3), "{a:?}");
        assert_eq!(celerity_between((2.0, 1.0), (5.0, 1.0)), None);
    }
}
