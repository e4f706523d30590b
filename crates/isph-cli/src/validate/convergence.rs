//! `isph validate --convergence`: the dam-break wall pressures under refinement of the step and
//! of the spacing (issue 23 §4). Buchner (2002) P1 and Lobovsky et al. (2014) S1–S4 are run at
//! `C_CFL` = 0.4, 0.2, 0.1, 0.05 at one spacing, and at three spacings at the default `C_CFL`,
//! for the default source (`hybrid`, eq. 6.1b) and the paper's (`zhang2018`, eq. 6.1 with a
//! fixed α). The tables go to `docs/convergence.md` (with `--quick`: to `<out>/convergence.md`).
//!
//! `Δt_max` is lifted to 1 s in every run, so that the CFL limit sets the step (at the coarse
//! spacings the 1 ms default bound it above `C_CFL ≈ 0.15`).
//!
//! A signal is `p*(t*)` sampled at the case's output interval. The *filtered* signal is its
//! centred moving average over [`FILTER_WIDTH`] (in t*), a stand-in for a sensor's area and
//! sampling until the probes model them. The difference between two runs is the RMS over a
//! window of the difference of their filtered signals, the coarser one interpolated on the
//! finer one's samples; the observed order of three successive runs is `log2(d_k / d_{k+1})`.

use super::cases::{execute, revalidate, CaseId, RunRecord, Scales};
use super::metrics::{first_crossing, max_in, moving_average, noise_rms, time_mean, window};
use super::suite::{prepare, BUCHNER_NOISE_WINDOW, IMPACT_THRESHOLD};
use super::{command_line, markdown_table};
use crate::case::LoadedCase;
use crate::reference::interpolate;
use anyhow::Result;
use isph::math::Real;
use isph::simulation::Stabilization;
use std::fmt::Write as _;
use std::path::Path;

/// Width of the moving average that filters a pressure signal, in t* (0.05 t* is 12 ms at
/// Buchner's H = 0.6 m and 8.7 ms at Lobovsky's H = 0.3 m).
pub const FILTER_WIDTH: Real = 0.05;

/// The step refinement, coarsest first.
const CFLS: [Real; 4] = [0.4, 0.2, 0.1, 0.05];

/// One signal of a case and the windows its differences are measured over (in t*).
struct Signal {
    probe: &'static str,
    /// Impact window (the first rise and peak).
    impact: (Real, Real),
    /// Window after the impact (the plateau of Buchner, the run-down of Lobovsky).
    plateau: (Real, Real),
}

const BUCHNER: [Signal; 1] = [Signal {
    probe: "P1",
    impact: (2.2, 3.2),
    plateau: (3.5, 5.0),
}];

const LOBOVSKY: [Signal; 4] = [
    Signal {
        probe: "S1",
        impact: (2.2, 3.0),
        plateau: (3.0, 5.0),
    },
    Signal {
        probe: "S2",
        impact: (2.2, 3.0),
        plateau: (3.0, 5.0),
    },
    Signal {
        probe: "S3",
        impact: (2.3, 3.1),
        plateau: (3.1, 5.0),
    },
    Signal {
        probe: "S4",
        impact: (2.6, 3.4),
        plateau: (3.4, 5.0),
    },
];

/// The spacing of the step sweep and the three of the spacing sweep (coarsest first) [m].
type Sweep = (Real, [Real; 3]);

/// The spacings of the two cases.
struct Spacings {
    buchner: Sweep,
    lobovsky: Sweep,
}

impl Spacings {
    fn new(quick: bool) -> Self {
        if quick {
            Self {
                buchner: (0.04, [0.08, 0.04, 0.02]),
                lobovsky: (0.02, [0.04, 0.02, 0.01]),
            }
        } else {
            Self {
                buchner: (0.02, [0.04, 0.02, 0.01]),
                lobovsky: (0.01, [0.02, 0.01, 0.005]),
            }
        }
    }
}

/// The normalised signals of one run, `None` where the run stopped before the end.
struct Run {
    label: String,
    signals: Vec<Vec<(Real, Real)>>,
    steps: usize,
    failure: Option<String>,
}

fn run_one(
    id: CaseId,
    spacing: Real,
    cfl: Real,
    preset: Stabilization,
    signals: &[Signal],
    out: &Path,
) -> Result<Run> {
    let base = prepare(id, spacing, None)?;
    let mut case = base.case.clone();
    case.time.cfl = cfl;
    // The CFL limit must set the step: at the coarse spacings Δt_max (1 ms) bound it above
    // C_CFL ≈ 0.15, which made the 0.4 and 0.2 runs the same run.
    case.time.dt_max = 1.0;
    case.method.stabilization = preset;
    case.method.source = None;
    case.output.vtk = false;
    let label = format!("{preset:?} Δx = {spacing} m, C_CFL = {cfl}");
    let loaded: LoadedCase = revalidate(&base, case, &label)?;
    let dir = out.join(id.name()).join(format!(
        "{}_dx{spacing}_cfl{cfl}",
        format!("{preset:?}").to_lowercase()
    ));
    crate::tell!("convergence: {} / {label} ...", id.name());
    let record: RunRecord = execute(&loaded, &dir);
    let scales = Scales::of(&loaded.case);
    Ok(Run {
        label,
        signals: signals
            .iter()
            .map(|s| scales.normalise(&record.probe(s.probe)))
            .collect(),
        steps: record.diagnostic("dt").len(),
        failure: record.failure,
    })
}

/// RMS over `[t0, t1]` of `fine − coarse` (filtered), `coarse` interpolated at `fine`'s samples.
fn difference(fine: &[(Real, Real)], coarse: &[(Real, Real)], t0: Real, t1: Real) -> Option<Real> {
    let (f, c) = (
        moving_average(fine, FILTER_WIDTH),
        moving_average(coarse, FILTER_WIDTH),
    );
    let mut sum = 0.0;
    let mut n = 0usize;
    for (t, y) in window(&f, t0, t1) {
        sum += (y - interpolate(&c, t)?).powi(2);
        n += 1;
    }
    (n > 0).then(|| (sum / n as Real).sqrt())
}

fn fixed(v: Option<Real>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// Per-run metrics of a signal: impact t*, raw and filtered peak, mean and noise after impact.
fn signal_row(run: &Run, k: usize, s: &Signal) -> Vec<String> {
    let x = &run.signals[k];
    let filtered = moving_average(x, FILTER_WIDTH);
    let peak = |x: &[(Real, Real)]| max_in(x, s.impact.0, s.impact.1).map(|p| p.1);
    vec![
        run.label.clone(),
        run.steps.to_string(),
        fixed(first_crossing(x, IMPACT_THRESHOLD), 3),
        fixed(peak(x), 3),
        fixed(peak(&filtered), 3),
        fixed(time_mean(x, s.plateau.0, s.plateau.1), 3),
        fixed(
            noise_rms(x, BUCHNER_NOISE_WINDOW, s.plateau.0, s.plateau.1),
            4,
        ),
        run.failure.clone().unwrap_or_else(|| "completed".into()),
    ]
}

/// Successive differences of a sweep (coarse to fine) over both windows, and observed orders.
fn difference_rows(runs: &[Run], k: usize, s: &Signal) -> Vec<Vec<String>> {
    let d = |w: (Real, Real)| -> Vec<Option<Real>> {
        runs.windows(2)
            .map(|p| difference(&p[1].signals[k], &p[0].signals[k], w.0, w.1))
            .collect()
    };
    let (di, dp) = (d(s.impact), d(s.plateau));
    let order = |d: &[Option<Real>], j: usize| match (d[j - 1], d[j]) {
        (Some(a), Some(b)) if a > 0.0 && b > 0.0 => format!("{:.2}", (a / b).log2()),
        _ => "–".into(),
    };
    (0..di.len())
        .map(|j| {
            vec![
                format!("{} → {}", runs[j].label, runs[j + 1].label),
                fixed(di[j], 4),
                if j > 0 { order(&di, j) } else { "".into() },
                fixed(dp[j], 4),
                if j > 0 { order(&dp, j) } else { "".into() },
            ]
        })
        .collect()
}

fn sweep_section(title: &str, runs: &[Run], signals: &[Signal]) -> String {
    let mut s = format!("### {title}\n\n");
    for (k, sig) in signals.iter().enumerate() {
        let _ = writeln!(s, "**{}**\n", sig.probe);
        let rows: Vec<Vec<String>> = runs.iter().map(|r| signal_row(r, k, sig)).collect();
        s += &markdown_table(
            &[
                "run",
                "steps",
                "impact t*",
                "peak p* (raw)",
                "peak p* (filtered)",
                &format!("mean p*, t* ∈ [{}, {}]", sig.plateau.0, sig.plateau.1),
                "noise (RMS about 0.2 t* mean)",
                "run",
            ],
            &rows,
        );
        s.push('\n');
        s += &markdown_table(
            &[
                "successive runs",
                &format!("RMS difference, t* ∈ [{}, {}]", sig.impact.0, sig.impact.1),
                "order",
                &format!(
                    "RMS difference, t* ∈ [{}, {}]",
                    sig.plateau.0, sig.plateau.1
                ),
                "order",
            ],
            &difference_rows(runs, k, sig),
        );
        s.push('\n');
    }
    s
}

/// Runs the study and writes its tables to `doc`.
pub fn convergence(quick: bool, out: &Path, doc: &Path) -> Result<()> {
    let spacings = Spacings::new(quick);
    let out = out.join("convergence");
    let cases: [(CaseId, &[Signal], Sweep); 2] = [
        (CaseId::Buchner2002, &BUCHNER, spacings.buchner),
        (CaseId::Lobovsky2014, &LOBOVSKY, spacings.lobovsky),
    ];
    let mut body = String::new();
    for (id, signals, (dx, dxs)) in cases {
        let _ = writeln!(body, "## {}\n", id.name());
        for preset in [Stabilization::Hybrid, Stabilization::Zhang2018] {
            let in_dt = CFLS
                .iter()
                .map(|&c| run_one(id, dx, c, preset, signals, &out))
                .collect::<Result<Vec<_>>>()?;
            body += &sweep_section(
                &format!("{preset:?}: step refinement at Δx = {dx} m"),
                &in_dt,
                signals,
            );
            let in_dx = dxs
                .iter()
                .map(|&h| run_one(id, h, 0.1, preset, signals, &out))
                .collect::<Result<Vec<_>>>()?;
            body += &sweep_section(
                &format!("{preset:?}: spacing refinement at C_CFL = 0.1"),
                &in_dx,
                signals,
            );
        }
    }
    let text = format!(
        "<!-- Generated by `isph validate --convergence`; do not edit by hand. -->\n\
         # Convergence of the dam-break wall pressures in Δt and Δx\n\n\
         Generated on {} with the command `{}`{}. Each case is run with the default source \
         (`Hybrid`: the relaxed mixed source, docs/theory.md eq. 6.1b) and the paper's \
         (`Zhang2018`: α = 0.05 per step). Pressures are p* = p/(ρ0 g H) at the wall sensors, \
         times t* = t √(g/H). *Filtered* is the centred moving average over {FILTER_WIDTH} t*. \
         The RMS difference of two successive runs is taken between their filtered signals over \
         the window named in the column (the coarser run interpolated at the finer one's \
         samples); the order is log2 of the ratio of two successive differences. *Noise* is the \
         RMS of p* about its centred 0.2 t* moving average over the second window.\n\n{body}",
        super::ablation::today(),
        command_line(),
        if quick { " (quick resolutions)" } else { "" },
    );
    std::fs::write(doc, text)?;
    crate::tell!("convergence tables written to {}", doc.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn difference_of_a_signal_with_itself_is_zero_and_of_a_shift_is_the_shift() {
        let a: Vec<(Real, Real)> = (0..500).map(|k| (k as Real * 0.01, 1.0)).collect();
        let b: Vec<(Real, Real)> = a.iter().map(|&(t, y)| (t, y + 0.25)).collect();
        assert_eq!(difference(&a, &a, 1.0, 4.0), Some(0.0));
        let d = difference(&a, &b, 1.0, 4.0).unwrap();
        assert!((d - 0.25).abs() < 1e-12, "{d}");
        // A window outside the coarse signal cannot be measured.
        assert_eq!(difference(&a, &b[..100], 2.0, 4.0), None);
    }
}
