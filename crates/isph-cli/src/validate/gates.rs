//! The gates of the validation cases: each judged metric's tolerance and the reason for it,
//! stored once, in `validation/<case>/gates.toml` (embedded at build time). The case READMEs
//! define the metrics and point here; the report rows take their [`Gate`] from these files.

use super::cases::CaseId;
use super::Gate;
use isph::math::Real;
use serde::Deserialize;
use std::collections::BTreeMap;

/// One gate of a `gates.toml`: exactly one of the four bounds is given.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateSpec {
    /// What is compared, with its unit or normalisation.
    pub metric: String,
    /// `|simulated − reference| ≤ abs`.
    pub abs: Option<Real>,
    /// `|simulated − reference| ≤ rel · |reference|`.
    pub rel: Option<Real>,
    /// `simulated ≤ at_most`.
    pub at_most: Option<Real>,
    /// `simulated ≥ at_least`.
    pub at_least: Option<Real>,
    /// How the number is scaled where it is not used as it stands (e.g. in particle spacings).
    pub unit: Option<String>,
    /// Why this tolerance.
    pub why: String,
}

impl GateSpec {
    /// The bound as a report gate with the number as it stands in the file.
    pub fn gate(&self) -> Result<Gate, String> {
        match (self.abs, self.rel, self.at_most, self.at_least) {
            (Some(v), None, None, None) => Ok(Gate::Abs(v)),
            (None, Some(v), None, None) => Ok(Gate::Rel(v)),
            (None, None, Some(v), None) => Ok(Gate::AtMost(v)),
            (None, None, None, Some(v)) => Ok(Gate::AtLeast(v)),
            _ => Err("needs exactly one of abs, rel, at_most, at_least".into()),
        }
    }
}

/// The parsed `gates.toml` of a case.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gates {
    /// The gates by id.
    pub gates: BTreeMap<String, GateSpec>,
}

/// The embedded `gates.toml` text of case `id` and its path in the repository.
fn text(id: CaseId) -> (&'static str, &'static str) {
    match id {
        CaseId::HydrostaticTank => (
            include_str!("../../../../validation/hydrostatic_tank/gates.toml"),
            "validation/hydrostatic_tank/gates.toml",
        ),
        CaseId::MartinMoyce1952 => (
            include_str!("../../../../validation/martin_moyce_1952/gates.toml"),
            "validation/martin_moyce_1952/gates.toml",
        ),
        CaseId::Buchner2002 => (
            include_str!("../../../../validation/buchner_2002/gates.toml"),
            "validation/buchner_2002/gates.toml",
        ),
        CaseId::Lobovsky2014 => (
            include_str!("../../../../validation/lobovsky_2014/gates.toml"),
            "validation/lobovsky_2014/gates.toml",
        ),
        CaseId::WavemakerBiesel => (
            include_str!("../../../../validation/wavemaker_biesel/gates.toml"),
            "validation/wavemaker_biesel/gates.toml",
        ),
        CaseId::SolitaryWaveWall => (
            include_str!("../../../../validation/solitary_wave_wall/gates.toml"),
            "validation/solitary_wave_wall/gates.toml",
        ),
        CaseId::FloatingBoxHeave => (
            include_str!("../../../../validation/floating_box_heave/gates.toml"),
            "validation/floating_box_heave/gates.toml",
        ),
        CaseId::SloshingTank => (
            include_str!("../../../../validation/sloshing_tank/gates.toml"),
            "validation/sloshing_tank/gates.toml",
        ),
        CaseId::Sundsdal2025 => (
            include_str!("../../../../validation/sundsdal_2025/gates.toml"),
            "validation/sundsdal_2025/gates.toml",
        ),
    }
}

/// The gates of case `id`, or what is wrong with its file (the file and the TOML error).
pub fn load(id: CaseId) -> Result<Gates, String> {
    let (text, file) = text(id);
    let gates: Gates = toml::from_str(text).map_err(|e| format!("{file}: {e}"))?;
    for (name, spec) in &gates.gates {
        spec.gate()
            .map_err(|e| format!("{file}: gate {name}: {e}"))?;
        if spec.why.trim().is_empty() {
            return Err(format!("{file}: gate {name}: `why` is empty"));
        }
    }
    Ok(gates)
}

/// The number of gate `name` of case `id`, as the file states it.
///
/// # Panics
/// If the file does not parse or has no such gate: the embedded files are fixed at build time
/// and `every_gate_file_parses_and_names_the_gates_the_suite_reads` checks them.
pub fn value(id: CaseId, name: &str) -> Real {
    match gate(id, name) {
        Gate::Abs(v) | Gate::Rel(v) | Gate::AtMost(v) | Gate::AtLeast(v) => v,
        Gate::Report => unreachable!("a gates.toml entry always has a bound"),
    }
}

/// Gate `name` of case `id` with its number as the file states it.
///
/// # Panics
/// As [`value`].
pub fn gate(id: CaseId, name: &str) -> Gate {
    let gates = load(id).unwrap_or_else(|e| panic!("{e}"));
    let spec = gates
        .gates
        .get(name)
        .unwrap_or_else(|| panic!("{}: no gate `{name}`", text(id).1));
    spec.gate().unwrap_or_else(|e| panic!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gate ids the suite reads, by case (its calls of `gate` and `value`): the files must
    /// hold exactly these.
    const READ: [(CaseId, &[&str]); 9] = [
        (
            CaseId::HydrostaticTank,
            &["bed_pressure", "pressure_noise", "ke_growth"],
        ),
        (CaseId::MartinMoyce1952, &["front_deviation"]),
        (
            CaseId::Buchner2002,
            &["impact_time", "plateau_mean", "second_peak_time"],
        ),
        (CaseId::Lobovsky2014, &["impact_time", "band_fraction"]),
        (CaseId::WavemakerBiesel, &["wave_height"]),
        (
            CaseId::SolitaryWaveWall,
            &["amplitude_low", "amplitude_high", "celerity", "runup"],
        ),
        (
            CaseId::FloatingBoxHeave,
            &["equilibrium", "coupling_unconverged"],
        ),
        (CaseId::SloshingTank, &["energy_made", "first_mode_period"]),
        (CaseId::Sundsdal2025, &["heave_period", "roll_period"]),
    ];

    #[test]
    fn every_gate_file_parses_and_names_the_gates_the_suite_reads() {
        for (id, names) in READ {
            let gates = load(id).unwrap();
            let mut held: Vec<&str> = gates.gates.keys().map(String::as_str).collect();
            let mut read = names.to_vec();
            held.sort_unstable();
            read.sort_unstable();
            assert_eq!(held, read, "{}", text(id).1);
        }
        let cases: Vec<CaseId> = READ.iter().map(|(id, _)| *id).collect();
        assert_eq!(cases, CaseId::ALL.to_vec());
    }

    #[test]
    fn a_gate_needs_exactly_one_bound() {
        let two: Gates =
            toml::from_str("[gates.x]\nmetric = \"m\"\nabs = 1.0\nrel = 0.1\nwhy = \"w\"\n")
                .unwrap();
        assert!(two.gates["x"].gate().is_err());
        let unknown = toml::from_str::<Gates>(
            "[gates.x]\nmetric = \"m\"\nabs = 1.0\nwhy = \"w\"\ntolerance = 2.0\n",
        );
        assert!(unknown.is_err());
    }
}
