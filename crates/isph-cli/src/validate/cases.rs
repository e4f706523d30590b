//! The validation cases: their embedded case files, resolution changes, and running a case into
//! a folder with its outputs read back.

use super::data::Table;
use crate::case::{self, Case, LoadedCase};
use crate::run::{run, Progress, RunOptions};
use anyhow::{Context, Result};
use isph::math::Real;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One validation case of `validation/<name>/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CaseId {
    /// Still water: hydrostatic pressure, noise and spurious kinetic energy.
    HydrostaticTank,
    /// Martin & Moyce (1952) surge front, resolution sweep.
    MartinMoyce1952,
    /// Zhou et al. (1999) / Buchner (2002) dam break, wall pressure P1.
    Buchner2002,
    /// Lobovsky et al. (2014) dam break, H = 300 mm, wall pressures S1–S4.
    Lobovsky2014,
    /// Regular waves from a piston and a flap against Biesel theory (sweep generated in code).
    WavemakerBiesel,
    /// Solitary wave against a vertical wall: amplitude, celerity, run-up, wall pressure.
    SolitaryWaveWall,
    /// Floating box, free heave decay: equilibrium, period, coupling.
    FloatingBoxHeave,
    /// Free sloshing in a closed, fixed tank: energy made, first-mode period.
    SloshingTank,
    /// Sundsdal et al. (2025) ship section, free heave and roll decay: periods.
    Sundsdal2025,
}

impl CaseId {
    /// Every case, in the order they are run.
    pub const ALL: [CaseId; 9] = [
        CaseId::HydrostaticTank,
        CaseId::MartinMoyce1952,
        CaseId::Buchner2002,
        CaseId::Lobovsky2014,
        CaseId::WavemakerBiesel,
        CaseId::SolitaryWaveWall,
        CaseId::FloatingBoxHeave,
        CaseId::SloshingTank,
        CaseId::Sundsdal2025,
    ];

    /// The name on the command line and of the folder `validation/<name>/`.
    pub fn name(self) -> &'static str {
        match self {
            CaseId::HydrostaticTank => "hydrostatic_tank",
            CaseId::MartinMoyce1952 => "martin_moyce_1952",
            CaseId::Buchner2002 => "buchner_2002",
            CaseId::Lobovsky2014 => "lobovsky_2014",
            CaseId::WavemakerBiesel => "wavemaker_biesel",
            CaseId::SolitaryWaveWall => "solitary_wave_wall",
            CaseId::FloatingBoxHeave => "floating_box_heave",
            CaseId::SloshingTank => "sloshing_tank",
            CaseId::Sundsdal2025 => "sundsdal_2025",
        }
    }

    /// The case with this name, if any.
    pub fn from_name(name: &str) -> Option<CaseId> {
        CaseId::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The allowed names, comma separated (for error messages).
    pub fn allowed() -> String {
        CaseId::ALL.map(CaseId::name).join(", ")
    }

    /// The embedded case file and its path in the repository (for `wavemaker_biesel`, the
    /// template of its sweep).
    fn text(self) -> (&'static str, &'static str) {
        match self {
            CaseId::HydrostaticTank => (
                include_str!("../../../../validation/hydrostatic_tank/case.toml"),
                "validation/hydrostatic_tank/case.toml",
            ),
            CaseId::MartinMoyce1952 => (
                include_str!("../../../../validation/martin_moyce_1952/case.toml"),
                "validation/martin_moyce_1952/case.toml",
            ),
            CaseId::Buchner2002 => (
                include_str!("../../../../validation/buchner_2002/case.toml"),
                "validation/buchner_2002/case.toml",
            ),
            CaseId::Lobovsky2014 => (
                include_str!("../../../../validation/lobovsky_2014/case.toml"),
                "validation/lobovsky_2014/case.toml",
            ),
            CaseId::WavemakerBiesel => (
                include_str!("../../../../validation/wavemaker_biesel/case.toml"),
                "validation/wavemaker_biesel/case.toml",
            ),
            CaseId::SolitaryWaveWall => (
                include_str!("../../../../validation/solitary_wave_wall/case.toml"),
                "validation/solitary_wave_wall/case.toml",
            ),
            CaseId::FloatingBoxHeave => (
                include_str!("../../../../validation/floating_box_heave/case.toml"),
                "validation/floating_box_heave/case.toml",
            ),
            CaseId::SloshingTank => (
                include_str!("../../../../validation/sloshing_tank/case.toml"),
                "validation/sloshing_tank/case.toml",
            ),
            CaseId::Sundsdal2025 => (
                include_str!("../../../../validation/sundsdal_2025/case.toml"),
                "validation/sundsdal_2025/case.toml",
            ),
        }
    }

    /// Loads and checks the embedded `validation/<name>/case.toml` as it stands.
    pub fn template(self) -> Result<LoadedCase> {
        let (text, file) = self.text();
        case::parse(text, &PathBuf::from(file), self.name())
            .with_context(|| format!("cannot load the validation case {}", self.name()))
    }

    /// Loads and checks the case of the validation (`validation/<name>/case.toml`); for
    /// `wavemaker_biesel`, every run of the sweep built from it is checked and the first is
    /// returned.
    pub fn load(self) -> Result<LoadedCase> {
        if self == CaseId::WavemakerBiesel {
            return super::waves::biesel_load();
        }
        self.template()
    }
}

/// Re-checks a programmatically modified case through the loader's own validation (the case is
/// written to TOML and parsed back); `label` says what was changed, for error messages.
pub fn revalidate(loaded: &LoadedCase, case: Case, label: &str) -> Result<LoadedCase> {
    let text = toml::to_string(&case).context("cannot serialise the modified case")?;
    let file = PathBuf::from(format!("{} ({label})", loaded.file.display()));
    Ok(case::parse(&text, &file, &loaded.name)?)
}

/// The case at particle spacing `spacing` \[m\]. Each tank extent is rounded to the nearest whole
/// number of spacings (the loader requires it) by moving the tank's upper face; wall probes on a
/// moved face move with it. Fluid regions are unchanged.
pub fn with_spacing(loaded: &LoadedCase, spacing: Real) -> Result<LoadedCase> {
    let mut case = loaded.case.clone();
    case.particles.spacing = spacing;
    let old_max = case.tank.max.clone();
    for (max, min) in case.tank.max.iter_mut().zip(&case.tank.min) {
        *max = min + ((*max - min) / spacing).round() * spacing;
    }
    let tol = 1e-9 * (1.0 + old_max.iter().map(|v| v.abs()).fold(0.0, Real::max));
    for probe in &mut case.probes.pressure {
        for ((x, old), new) in probe.position.iter_mut().zip(&old_max).zip(&case.tank.max) {
            if (*x - old).abs() <= tol {
                *x = *new;
            }
        }
    }
    revalidate(loaded, case, &format!("Δx = {spacing} m"))
}

/// A finished (or failed) run, read back from its folder.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// The run's output folder.
    pub dir: PathBuf,
    /// `probes.csv` (empty if the run failed before writing it).
    pub probes: Table,
    /// `diagnostics.csv` (empty if the run failed before writing it).
    pub diagnostics: Table,
    /// Wall-clock time of the run, set-up included \[s\].
    pub wall_seconds: Real,
    /// The error if the run stopped early (blew up), as one line.
    pub failure: Option<String>,
}

impl RunRecord {
    /// The time series of probe `name` (time \[s\], value); empty if there is no such column.
    pub fn probe(&self, name: &str) -> Vec<(Real, Real)> {
        self.probes.series("time", name).unwrap_or_default()
    }

    /// The per-step series of a `diagnostics.csv` column (time \[s\], value).
    pub fn diagnostic(&self, name: &str) -> Vec<(Real, Real)> {
        self.diagnostics.series("time", name).unwrap_or_default()
    }

    /// Last simulated time in `diagnostics.csv` \[s\] (0 if no step was written).
    pub fn last_time(&self) -> Real {
        self.diagnostics
            .rows
            .last()
            .and_then(|r| r.first().copied())
            .unwrap_or(0.0)
    }

    /// Mean PPE iterations per step, if any step was taken.
    pub fn mean_ppe_iterations(&self) -> Option<Real> {
        let its = self.diagnostic("ppe_iterations");
        (!its.is_empty()).then(|| its.iter().map(|p| p.1).sum::<Real>() / its.len() as Real)
    }
}

fn read_or_empty(path: &Path) -> Table {
    Table::read(path).unwrap_or(Table {
        columns: Vec::new(),
        rows: Vec::new(),
    })
}

/// Runs `loaded` quietly into `dir` with [`crate::run::run`] and reads back its CSV outputs. A run
/// that stops with an error is returned with `failure` set (its outputs up to the failure are
/// kept and read), so that the other cases can still run.
pub fn execute(loaded: &LoadedCase, dir: &Path) -> RunRecord {
    // A validation report is made again from scratch each time: the earlier run goes.
    let options = RunOptions {
        overwrite: true,
        ..RunOptions::new(dir, Progress::Quiet)
    };
    let start = Instant::now();
    let result = run(loaded, &options);
    let wall_seconds = start.elapsed().as_secs_f64();
    let failure = result.err().map(|e| {
        format!("{e:#}")
            .lines()
            .next()
            .unwrap_or_default()
            .to_string()
    });
    RunRecord {
        dir: dir.to_path_buf(),
        probes: read_or_empty(&dir.join("probes.csv")),
        diagnostics: read_or_empty(&dir.join("diagnostics.csv")),
        wall_seconds,
        failure,
    }
}

/// Dam-break normalisation: `t* = t √(g/H)`, `p* = p/(ρ0 g H)`.
#[derive(Clone, Copy, Debug)]
pub struct Scales {
    /// Rest density ρ0 [kg m⁻³].
    pub density: Real,
    /// |g| [m s⁻²].
    pub gravity: Real,
    /// Initial column height H \[m\].
    pub depth: Real,
}

impl Scales {
    /// The scales of a case: its density, |g| and tallest fluid region.
    pub fn of(case: &Case) -> Self {
        Self {
            density: case.fluid.density,
            gravity: case.gravity_magnitude(),
            depth: case.depth_scale(),
        }
    }

    /// `√(g/H)` [s⁻¹].
    pub fn rate(&self) -> Real {
        (self.gravity / self.depth).sqrt()
    }

    /// `ρ0 g H` \[Pa\].
    pub fn pressure(&self) -> Real {
        self.density * self.gravity * self.depth
    }

    /// A pressure series (s, Pa) as (t*, p*).
    pub fn normalise(&self, series: &[(Real, Real)]) -> Vec<(Real, Real)> {
        let (rate, p) = (self.rate(), self.pressure());
        super::metrics::map(series, |t, y| (t * rate, y / p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_case_loads() {
        for id in CaseId::ALL {
            let loaded = id.load().unwrap_or_else(|e| panic!("{e:#}"));
            assert_eq!(loaded.name, id.name());
            assert_eq!(CaseId::from_name(id.name()), Some(id));
        }
        assert_eq!(CaseId::from_name("nonsense"), None);
    }

    #[test]
    fn spacing_change_rounds_the_tank_and_moves_wall_probes() {
        let loaded = CaseId::Buchner2002.load().unwrap();
        // 3.22 m / 0.04 m = 80.5 spacings: rounded to 81, the right wall at 3.24 m.
        let coarse = with_spacing(&loaded, 0.04).unwrap();
        let max = &coarse.case.tank.max;
        assert!(
            (max[0] - 3.24).abs() < 1e-9 && (max[1] - 1.8).abs() < 1e-9,
            "{max:?}"
        );
        let p1 = &coarse.case.probes.pressure[0];
        assert!((p1.position[0] - 3.24).abs() < 1e-9 && p1.position[1] == 0.16);
        assert_eq!(coarse.case.particles.spacing, 0.04);
        // A spacing the loader refuses (fewer than 4 particles across the column) is an error.
        assert!(with_spacing(&loaded, 0.5).is_err());
    }

    #[test]
    fn dam_break_scales() {
        let s = Scales::of(&CaseId::Buchner2002.load().unwrap().case);
        assert!((s.depth - 0.6).abs() < 1e-12);
        assert!((s.pressure() - 5886.0).abs() < 1e-9);
        let n = s.normalise(&[(1.0, 5886.0)]);
        assert!((n[0].0 - (9.81 / 0.6 as Real).sqrt()).abs() < 1e-12 && n[0].1 == 1.0);
    }
}
