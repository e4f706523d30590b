//! Input that a careless or hostile user gives is refused before anything runs, with the file,
//! line and field: implausible physics, a wavemaker that leaves the tank, unresolvable waves,
//! cases too large for the machine, case files that are not small regular files, and motion
//! tables that cannot be read. Plus: no panic and no hang over arbitrary text and over
//! mutations of every shipped case (a proptest fuzz of the loader and checker).

use isph_cli::case;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases")
}

/// The message of the refusal of `text`.
fn refused(text: &str) -> String {
    match case::parse(text, Path::new("bad.toml"), "bad") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// A piston flume 4 m long, 0.4 m deep, Δx = 0.02 m, with `wave` as its motion.
fn flume(motion: &str) -> String {
    format!(
        r#"dimension = 2
end_time = 5.0
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [4.0, 0.8]
[[fluid_region]]
min = [0.0, 0.0]
max = [4.0, 0.4]
[wavemaker]
type = "piston"
motion = {motion}
"#
    )
}

fn dam_break() -> String {
    std::fs::read_to_string(cases_dir().join("dam_break_2d.toml")).unwrap()
}

#[test]
fn implausible_physics_is_refused_naming_the_field() {
    let up = refused(&dam_break().replace("gravity = [0.0, -9.81]", "gravity = [0.0, 9.81]"));
    assert!(
        up.contains("field `fluid.gravity`") && up.contains("pointing down"),
        "{up}"
    );
    assert!(up.contains("allow_unusual_gravity"), "{up}");
    let zero = refused(&dam_break().replace("gravity = [0.0, -9.81]", "gravity = [0.0, 0.0]"));
    assert!(zero.contains("field `fluid.gravity`"), "{zero}");
    let huge = refused(&dam_break().replace("gravity = [0.0, -9.81]", "gravity = [0.0, -1e308]"));
    assert!(huge.contains("1e308") && huge.contains("10 g"), "{huge}");
    // Explicitly allowed, an upward gravity is accepted.
    let allowed = dam_break().replace(
        "gravity = [0.0, -9.81]",
        "gravity = [0.0, 9.81]\nallow_unusual_gravity = true",
    );
    case::parse(&allowed, Path::new("ok.toml"), "ok").unwrap_or_else(|e| panic!("{e}"));
    let dense = refused(&dam_break().replace("density = 1000.0", "density = 1e308"));
    assert!(
        dense.contains("field `fluid.density`") && dense.contains("[1, 100000]"),
        "{dense}"
    );
    let dt = refused(&dam_break().replace("[fluid]", "[time]\ndt_max = 1e-300\n\n[fluid]"));
    assert!(
        dt.contains("field `time.dt_max`") && dt.contains("1e-300"),
        "{dt}"
    );
    let passes =
        refused(&dam_break().replace("[particles]", "[particles]\npacking = { passes = 0 }"));
    assert!(
        passes.contains("field `particles.packing.passes`") && passes.contains("[1, 10000]"),
        "{passes}"
    );
    let a = refused(&dam_break().replace(
        "[particles]",
        "[particles]\npacking = { passes = 10, coefficient = 0.5 }",
    ));
    assert!(
        a.contains("field `particles.packing.coefficient`") && a.contains("(0, 0.2]"),
        "{a}"
    );
    // Numbers in messages are short (no 310-digit f64::MIN_POSITIVE as the lower bound).
    let interval =
        refused(&dam_break().replace("output_interval = 0.004", "output_interval = 0.0"));
    assert!(
        interval.contains("must lie in (0, 0.25], got 0"),
        "{interval}"
    );
}

#[test]
fn a_wavemaker_that_leaves_the_tank_or_an_unresolved_wave_is_refused() {
    // A 5 m stroke in a 4 m tank.
    let stroke = refused(&flume(
        "{ sinusoidal = { amplitude = 2.5, period = 2.0, ramp_periods = 0.0 } }",
    ));
    assert!(
        stroke.contains("field `wavemaker.motion`") && stroke.contains("into the tank"),
        "{stroke}"
    );
    // A 2 m stroke in 0.4 m of water, in a tank long enough for it.
    let deep = refused(
        &flume("{ sinusoidal = { amplitude = 1.0, period = 4.0, ramp_periods = 0.0 } }")
            .replace("4.0, 0.8", "12.0, 0.8")
            .replace("4.0, 0.4", "12.0, 0.4"),
    );
    assert!(
        deep.contains("field `wavemaker.motion`") && deep.contains("still-water depth"),
        "{deep}"
    );
    // A wave 3 spacings long: T = 0.11 s gives L ≈ 1.6 cm in deep water.
    let short = refused(&flume("{ regular = { height = 0.001, period = 0.2 } }"));
    assert!(
        short.contains("field `wavemaker.motion.regular.period`")
            && short.contains("particle spacings"),
        "{short}"
    );
    // H/L = 0.2, steeper than Miche's limit (0.142 in deep water).
    let steep = refused(&flume("{ regular = { height = 0.25, wavelength = 1.25 } }"));
    assert!(
        steep.contains("field `wavemaker.motion.regular.height`") && steep.contains("Miche"),
        "{steep}"
    );
    // A paddle table in centimetres read as metres: 100 m of travel.
    let dir = temp_dir("table");
    std::fs::write(
        dir.join("paddle.csv"),
        "time,displacement\n0,0\n1,100\n2,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("case.toml"),
        flume("{ table = { file = \"paddle.csv\" } }"),
    )
    .unwrap();
    let e = case::load(&dir.join("case.toml")).unwrap_err().to_string();
    assert!(
        e.contains("field `wavemaker.motion`") && e.contains("into the tank"),
        "{e}"
    );
}

#[test]
fn motion_table_errors_name_their_own_field() {
    let dir = temp_dir("tables");
    // A missing table of a structure's prescribed motion, in a case without a wavemaker.
    let text = dam_break()
        + "\n[[structure]]\nname = \"gate\"\nrectangle = { min = [0.1143, 0.0085725], max = [0.12573, 0.05715] }\nmotion = { prescribed = { table = { file = \"gate.csv\" } } }\n";
    std::fs::write(dir.join("case.toml"), &text).unwrap();
    let e = case::load(&dir.join("case.toml")).unwrap_err().to_string();
    assert!(
        e.contains("field `structure.0.motion.prescribed.table.file`") && e.contains("gate.csv"),
        "{e}"
    );
    // A gate table in centimetres read as metres carries the gate out of the tank.
    std::fs::write(dir.join("gate.csv"), "time,x,z,angle\n0,0,0,0\n0.1,5,0,0\n").unwrap();
    let e = case::load(&dir.join("case.toml")).unwrap_err().to_string();
    assert!(
        e.contains("field `structure.0.motion`") && e.contains("outside the tank"),
        "{e}"
    );
    // A folder where the tank-motion table should be.
    std::fs::create_dir_all(dir.join("tank.csv")).unwrap();
    let text = dam_break() + "\n[tank_motion]\nmotion = { table = { file = \"tank.csv\" } }\n";
    std::fs::write(dir.join("case.toml"), &text).unwrap();
    let e = case::load(&dir.join("case.toml")).unwrap_err().to_string();
    assert!(e.contains("field `tank_motion.motion.table.file`"), "{e}");
}

#[test]
fn case_files_must_be_small_regular_files() {
    let e = case::load(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
    let dir = temp_dir("files");
    let e = case::load(&dir).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
    let big = dir.join("big.toml");
    std::fs::write(&big, "#".repeat(2 << 20)).unwrap();
    let e = case::load(&big).unwrap_err().to_string();
    assert!(e.contains("more than the 1048576"), "{e}");
}

#[test]
fn a_case_too_large_for_the_machine_is_refused_at_once() {
    let dir = temp_dir("huge");
    let case_file = dir.join("huge.toml");
    // About 2·10⁹ particles.
    std::fs::write(
        &case_file,
        dam_break().replace("spacing = 0.0028575", "spacing = 0.0000028575"),
    )
    .unwrap();
    let start = std::time::Instant::now();
    for command in ["check", "run"] {
        let out = Command::new(env!("CARGO_BIN_EXE_isph"))
            .arg(command)
            .arg(&case_file)
            .args(["--max-memory", "16"])
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{command} refused");
        assert!(
            err.contains("the case needs about") && err.contains("given by --max-memory"),
            "{err}"
        );
    }
    // Measured in milliseconds; 20 s would mean the particles were built.
    assert!(start.elapsed().as_secs() < 20);
    assert!(!dir.join("out").exists(), "nothing written");
}

#[test]
fn findings_of_the_fuzzer_are_refused_without_a_panic() {
    // cargo-fuzz, 524 028 executions: a polygon vertex with one coordinate in a case whose
    // pressure probe is fixed to that structure panicked in the probe's check, which read the
    // shape before the structures were checked.
    let text = std::fs::read_to_string(cases_dir().join("sundsdal_heave_decay_2d.toml"))
        .unwrap()
        .replace("[4.6000, 1.0560],", "[4.6000],");
    let e = refused(&text);
    assert!(e.contains("field `structure.0.polygon"), "{e}");
}

/// Every shipped case file's text.
fn shipped() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(cases_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    v.sort();
    v
}

/// A case is parsed and checked, and summarised if it is valid, without a panic; a valid
/// case's summary is only asked for when it is small (the memory guard refuses the rest).
fn load_and_check(text: &str) {
    if let Ok(loaded) = case::parse(text, &cases_dir().join("fuzz.toml"), "fuzz") {
        let small = isph_cli::check::estimate(&loaded.case);
        if small.fluid + small.boundary < 2e5 {
            let _ = isph_cli::check::summary(&loaded);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        load_and_check(&text);
    }

    #[test]
    fn mutated_shipped_cases_never_panic(
        which in 0usize..64,
        edits in proptest::collection::vec((0usize..4096, 0u8..6, "[-0-9.e+\\[\\]{}=,\"a-z_ \n]{0,12}"), 1..6),
    ) {
        let cases = shipped();
        let mut text = cases[which % cases.len()].clone().into_bytes();
        for (at, op, piece) in edits {
            let at = at % (text.len() + 1);
            match op {
                // Delete a few bytes.
                0 => { let end = (at + piece.len()).min(text.len()); text.drain(at..end); }
                // Insert a piece.
                1 | 2 => { text.splice(at..at, piece.bytes()); }
                // Replace a number-like run with an extreme value.
                3 => { text.splice(at..at, b"1e308".iter().copied()); }
                4 => { text.splice(at..at, b"-0.0".iter().copied()); }
                // Truncate.
                _ => text.truncate(at),
            }
        }
        let text = String::from_utf8_lossy(&text).into_owned();
        load_and_check(&text);
    }
}
