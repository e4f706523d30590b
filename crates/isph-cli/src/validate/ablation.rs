//! `isph validate --ablation`: the stabilisation components one at a time on top of the plain
//! scheme, the hybrid preset, and an α sweep of its mixed source, on the hydrostatic tank and the
//! Buchner dam break; writes the markdown tables of `docs/validation.md`.

use super::cases::{execute, CaseId, RunRecord, Scales};
use super::suite::{buchner_metrics, hydrostatic_metrics, prepare};
use super::{command_line, markdown_table};
use crate::case::{LoadedCase, MethodSpec};
use anyhow::{Context, Result};
use isph::boundary::Collision;
use isph::fluid::shifting::Shifting;
use isph::math::Real;
use isph::pressure::source::Source;
use isph::simulation::Stabilization;
use isph::sph::operators::Gradient;
use std::fmt::Write as _;
use std::path::Path;

/// One method configuration of the ablation.
#[derive(Clone, Debug)]
pub struct Config {
    /// Label in the tables.
    pub label: String,
    /// Folder name of its run.
    pub slug: String,
    /// The `[method]` of the run.
    pub method: MethodSpec,
}

fn config(label: &str, slug: &str, method: MethodSpec) -> Config {
    Config {
        label: label.into(),
        slug: slug.into(),
        method,
    }
}

fn plain() -> MethodSpec {
    MethodSpec {
        stabilization: Stabilization::None,
        ..MethodSpec::default()
    }
}

/// The component table: `none`, each component alone on top of it, `hybrid`, `hybrid` with OPS.
pub fn components() -> Vec<Config> {
    let with = |f: &dyn Fn(&mut MethodSpec)| {
        let mut m = plain();
        f(&mut m);
        m
    };
    let hybrid_ops = MethodSpec {
        shifting: Some(Shifting::OPS_DEFAULT),
        ..MethodSpec::default()
    };
    vec![
        config("none", "none", plain()),
        config(
            "mixed source α = 0.05 only",
            "mixed_only",
            with(&|m| m.source = Some(Source::Mixed { alpha: 0.05 })),
        ),
        config(
            "corrected gradient only",
            "gradient_only",
            with(&|m| m.gradient = Some(Gradient::CorrectedMa2008)),
        ),
        config(
            "shifting (Lind) only",
            "lind_only",
            with(&|m| m.shifting = Some(Shifting::LIND2012_DEFAULT)),
        ),
        config(
            "shifting (OPS) only",
            "ops_only",
            with(&|m| m.shifting = Some(Shifting::OPS_DEFAULT)),
        ),
        config(
            "collision only",
            "collision_only",
            with(&|m| m.collision = Some(Collision::default())),
        ),
        config("hybrid", "hybrid", MethodSpec::default()),
        config("hybrid with OPS", "hybrid_ops", hybrid_ops),
        config(
            "hybrid with the paper's source (zhang2018)",
            "zhang2018",
            MethodSpec {
                stabilization: Stabilization::Zhang2018,
                ..MethodSpec::default()
            },
        ),
    ]
}

/// The α sweep on the hybrid preset: α = 0 is the divergence-free source, α = 1 the
/// density-invariant one.
pub fn alpha_sweep() -> Vec<Config> {
    [0.0, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0]
        .into_iter()
        .map(|alpha: Real| {
            let source = if alpha == 0.0 {
                Source::DivergenceFree
            } else if alpha == 1.0 {
                Source::DensityInvariant
            } else {
                Source::Mixed { alpha }
            };
            let method = MethodSpec {
                source: Some(source),
                ..MethodSpec::default()
            };
            config(
                &format!("hybrid, α = {alpha}"),
                &format!("alpha_{alpha}"),
                method,
            )
        })
        .collect()
}

/// Resolution of the ablation runs.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Hydrostatic tank spacing \[m\] and end time \[s\].
    pub hydrostatic: (Real, Real),
    /// Buchner spacing \[m\] and end t* [-].
    pub buchner: (Real, Real),
}

impl Settings {
    /// The settings (Δx = 0.02 m for 5 s; Δx = 0.03 m to t* = 7), or the quick ones
    /// (Δx = 0.05 m for 1 s; Δx = 0.06 m to t* = 4).
    pub fn new(quick: bool) -> Self {
        if quick {
            Self {
                hydrostatic: (0.05, 1.0),
                buchner: (0.06, 4.0),
            }
        } else {
            Self {
                hydrostatic: (0.02, 5.0),
                buchner: (0.03, 7.0),
            }
        }
    }
}

/// One run of the ablation: its table cells and its failure, if any.
struct Outcome {
    cells: Vec<String>,
    failure: Option<String>,
}

fn show(v: Option<Real>, f: impl Fn(Real) -> String) -> String {
    v.filter(|x| x.is_finite()).map_or("—".into(), f)
}

fn status(record: &RunRecord) -> String {
    match &record.failure {
        None => "completed".into(),
        Some(_) => format!("blew up at t = {:.3} s", record.last_time()),
    }
}

fn common_cells(record: &RunRecord) -> [String; 3] {
    [
        show(record.mean_ppe_iterations(), |v| format!("{v:.1}")),
        status(record),
        format!("{:.1}", record.wall_seconds),
    ]
}

fn hydrostatic_row(loaded: &LoadedCase, record: &RunRecord) -> Vec<String> {
    let m = hydrostatic_metrics(&loaded.case, record);
    let error = m.bed_mean.map(|p| (p - m.hydrostatic) / m.hydrostatic);
    let mut cells = vec![
        show(error, |e| format!("{:+.3}", 100.0 * e)),
        show(m.noise, |n| format!("{:.4}", 100.0 * n)),
        show(m.ke_max, |k| format!("{k:.2e}")),
    ];
    cells.extend(common_cells(record));
    cells
}

fn buchner_row(loaded: &LoadedCase, record: &RunRecord) -> Result<Vec<String>> {
    let m = buchner_metrics(&loaded.case, record)?;
    let ok = record.failure.is_none();
    let diff = |(s, r): (Option<Real>, Option<Real>)| s.zip(r).map(|(s, r)| s - r).filter(|_| ok);
    let rel =
        |(s, r): (Option<Real>, Option<Real>)| s.zip(r).map(|(s, r)| (s - r) / r).filter(|_| ok);
    let mut cells = vec![
        show(rel(m.plateau), |e| format!("{:+.1}", 100.0 * e)),
        show(diff(m.impact), |d| format!("{d:+.3}")),
        show(m.noise.filter(|_| ok), |n| format!("{n:.4}")),
    ];
    cells.extend(common_cells(record));
    Ok(cells)
}

/// Runs every configuration of `configs` on `id` into `<out>/<case>/<slug>/`.
fn run_configs(
    id: CaseId,
    configs: &[Config],
    base: &LoadedCase,
    out: &Path,
) -> Result<Vec<(String, Outcome)>> {
    let mut rows = Vec::new();
    for c in configs {
        let mut loaded = base.clone();
        loaded.case.method = c.method.clone();
        loaded.case.output.vtk = false;
        let dir = out.join(id.name()).join(&c.slug);
        crate::tell!("ablation: {} / {} ...", id.name(), c.label);
        let record = execute(&loaded, &dir);
        let cells = match id {
            CaseId::Buchner2002 => buchner_row(&loaded, &record)?,
            _ => hydrostatic_row(&loaded, &record),
        };
        rows.push((
            c.label.clone(),
            Outcome {
                cells,
                failure: record.failure.clone(),
            },
        ));
    }
    Ok(rows)
}

fn case_setup(id: CaseId, settings: &Settings) -> Result<LoadedCase> {
    Ok(match id {
        CaseId::Buchner2002 => {
            let base = prepare(id, settings.buchner.0, None)?;
            let rate = Scales::of(&base.case).rate();
            prepare(id, settings.buchner.0, Some(settings.buchner.1 / rate))?
        }
        _ => prepare(id, settings.hydrostatic.0, Some(settings.hydrostatic.1))?,
    })
}

fn header(id: CaseId) -> Vec<&'static str> {
    let mut h = vec!["configuration"];
    h.extend(match id {
        CaseId::Buchner2002 => ["plateau error [%]", "impact-time error [t*]", "noise [p*]"],
        _ => ["bed error [%]", "noise [% of ρ0gH]", "max KE / E_p"],
    });
    h.extend(["PPE iterations / step", "run", "wall time [s]"]);
    h
}

fn section(id: CaseId, loaded: &LoadedCase, tables: &[(&str, Vec<(String, Outcome)>)]) -> String {
    let c = &loaded.case;
    let title = match id {
        CaseId::Buchner2002 => "Buchner (2002) dam break",
        _ => "Hydrostatic tank",
    };
    let mut s = format!(
        "## {title}\n\nΔx = {} m, tank {:.4} × {:.4} m, t_end = {:.4} s (t* = {:.2}).\n",
        c.particles.spacing,
        c.tank.max[0],
        c.tank.max[1],
        c.end_time,
        c.end_time * Scales::of(c).rate()
    );
    let mut failures = String::new();
    for (name, rows) in tables {
        let cells: Vec<Vec<String>> = rows
            .iter()
            .map(|(label, o)| {
                let mut r = vec![label.clone()];
                r.extend(o.cells.iter().cloned());
                r
            })
            .collect();
        let _ = write!(s, "\n### {name}\n\n{}", markdown_table(&header(id), &cells));
        for (label, o) in rows {
            if let Some(e) = &o.failure {
                let _ = writeln!(failures, "- {label}: {e}");
            }
        }
    }
    if !failures.is_empty() {
        let _ = write!(s, "\nRuns that stopped early:\n\n{failures}");
    }
    s
}

const DEFINITIONS: &str = "## Definitions

- **Configurations.** `none` is `stabilization = \"none\"`: density-invariant source, standard
  SPH gradient, no shifting, no collision model. Each \"… only\" row adds one component of the
  hybrid preset to `none`: the mixed source with α = 0.05, the Ma (2008) corrected gradient,
  Lind et al. (2012) shifting, Khayyer et al. (2017) OPS shifting, or the pair-collision model.
  `hybrid` is the default preset, whose mixed source follows a relaxation time (α = 0.05 at
  the reference step 0.1 h/u_ref, (Δt/τ)² otherwise); `hybrid with OPS` replaces its Lind
  shifting by OPS; `zhang2018` is the hybrid preset with the paper's fixed α = 0.05 per step.
  The α sweep sets a fixed α per step on the hybrid preset (α = 0: divergence-free; α = 1:
  density-invariant).
- **Bed error** (hydrostatic): time mean of the bed wall sensor at x = 0.5 m over the last half
  of the run, minus ρ0 g H, over ρ0 g H.
- **Noise** (hydrostatic): RMS of the bed pressure minus its centred 0.1 s moving average, over
  the last half of the run, over ρ0 g H.
- **Max KE / E_p**: the largest fluid kinetic energy over the last half of the run, over
  ρ0 g H² W / 2.
- **Plateau error** (Buchner): time mean of p* = p/(ρ g H) at P1 over t* ∈ [3.5, 5] (cut at the
  end of the run), relative to the same mean of the experiment (TrixiParticles.jl
  digitisation).
- **Impact-time error** (Buchner): first t* = t √(g/H) with p* > 0.1, simulated minus
  experimental.
- **Noise** (Buchner): RMS of p* minus its centred moving average over 0.2 in t*, over
  t* ∈ [3, 7] (cut at the end of the run).
- **PPE iterations / step**: mean of the `ppe_iterations` column of `diagnostics.csv`.
- **Run**: `completed`, or the time of the last step written before the run stopped (the error
  is listed under the table). Metrics of runs that stopped are not shown.
- **Wall time**: of the whole run (set-up included), on the machine that generated this file.
";

/// Today's date (UTC) as `YYYY-MM-DD`.
pub fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_date((secs / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Proleptic Gregorian (year, month, day) of a day count since 1970-01-01.
fn civil_date(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// Runs the ablation on `ids` (the hydrostatic tank and/or Buchner), with runs under
/// `<out>/ablation/`, and writes the markdown report to `doc`.
pub fn ablation(ids: &[CaseId], quick: bool, out: &Path, doc: &Path) -> Result<()> {
    let settings = Settings::new(quick);
    let bases: Vec<(CaseId, LoadedCase)> = ids
        .iter()
        .map(|&id| Ok((id, case_setup(id, &settings)?)))
        .collect::<Result<_>>()?;
    let out = out.join("ablation");
    let mut body = String::new();
    for (id, base) in &bases {
        let components = run_configs(*id, &components(), base, &out)?;
        let sweep = run_configs(*id, &alpha_sweep(), base, &out)?;
        let text = section(
            *id,
            base,
            &[
                ("Components", components),
                ("α sweep (hybrid preset)", sweep),
            ],
        );
        crate::say!(raw: "{text}");
        body += &text;
        body.push('\n');
    }
    let resolution = format!(
        "hydrostatic tank Δx = {} m for {} s; Buchner (2002) Δx = {} m to t* = {}{}",
        settings.hydrostatic.0,
        settings.hydrostatic.1,
        settings.buchner.0,
        settings.buchner.1,
        if quick { " (quick settings)" } else { "" }
    );
    let findings = std::fs::read_to_string(doc)
        .ok()
        .and_then(|old| kept_findings(&old))
        .unwrap_or_else(|| FINDINGS_PLACEHOLDER.to_string());
    let text = format!(
        "<!-- Generated by `isph validate --ablation`, except the Findings section, which is \
         written by hand and kept when the file is regenerated. -->\n\
         # Validation: ablation of the stabilisation\n\n\
         Generated by `isph validate --ablation` on {} with the command `{}`. Resolution: {}. \
         The validation cases themselves are described in `validation/<case>/README.md`.\n\n\
         {DEFINITIONS}\n{body}{FINDINGS_HEADING}{findings}",
        today(),
        command_line(),
        resolution
    );
    if let Some(parent) = doc.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    std::fs::write(doc, text).with_context(|| format!("cannot write {}", doc.display()))?;
    crate::say!("ablation written to {}", doc.display());
    Ok(())
}

/// Heading of the hand-written interpretation at the end of `docs/validation.md`.
const FINDINGS_HEADING: &str = "## Findings\n";

/// Body of the Findings section before anyone has written it.
const FINDINGS_PLACEHOLDER: &str = "\nnot written yet: interpret the tables above by hand\n";

/// The hand-written Findings section of an earlier `docs/validation.md` (after its heading),
/// so that regenerating the tables does not erase it.
fn kept_findings(old: &str) -> Option<String> {
    let start = old.find(FINDINGS_HEADING)? + FINDINGS_HEADING.len();
    Some(old[start..].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regeneration_keeps_the_hand_written_findings() {
        let old = "# t\n\n| a |\n\n## Findings\n\nShifting helps.\n";
        assert_eq!(kept_findings(old).as_deref(), Some("\nShifting helps.\n"));
        assert_eq!(kept_findings("# t\n| a |\n"), None);
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_date(0), (1970, 1, 1));
        assert_eq!(civil_date(31 + 28), (1970, 3, 1));
        // 2000-02-29 is day 11 016; 2024-12-31 is day 20 088.
        assert_eq!(civil_date(11_016), (2000, 2, 29));
        assert_eq!(civil_date(20_088), (2024, 12, 31));
    }

    #[test]
    fn configurations_differ_where_they_should() {
        let c = components();
        assert_eq!(c.len(), 9);
        let none = &c[0].method;
        assert_eq!(none.source(), Source::DensityInvariant);
        assert_eq!(none.gradient(), Gradient::StandardSph);
        assert_eq!(none.shifting(), Shifting::None);
        assert_eq!(none.collision(), Collision::None);
        // Each "only" row changes exactly one of the four choices.
        for row in &c[1..6] {
            let m = &row.method;
            let changed = [
                m.source() != none.source(),
                m.gradient() != none.gradient(),
                m.shifting() != none.shifting(),
                m.collision() != none.collision(),
            ];
            assert_eq!(changed.iter().filter(|&&x| x).count(), 1, "{}", row.label);
        }
        let sweep = alpha_sweep();
        assert_eq!(sweep[0].method.source(), Source::DivergenceFree);
        assert_eq!(sweep[6].method.source(), Source::DensityInvariant);
        assert_eq!(
            sweep[2]
                .method
                .source()
                .alpha(1.0, isph::pressure::source::TimeUnits::new(1.0, 1.0, 9.81)),
            0.05
        );
        let paper = &c[8].method;
        assert_eq!(paper.source(), Source::Mixed { alpha: 0.05 });
        assert_ne!(paper.source(), c[6].method.source());
    }
}
