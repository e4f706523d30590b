//! Each way a run can fail stops it with a diagnosis: what happened, the step, the particles
//! involved (id, kind, position, velocity, pressure, nearest body), the likely causes with the
//! settings to look at, `failed.vtu` with those particles flagged, and the newest checkpoint.

use isph_cli::case::{self, LoadedCase};
use isph_cli::run::{run, Progress, RunOptions};
use std::path::{Path, PathBuf};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph-failure-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn parse(text: &str) -> LoadedCase {
    case::parse(text, Path::new("case.toml"), "failure").unwrap_or_else(|e| panic!("{e}"))
}

/// Still water 0.3 m deep in a 1 m tank at Δx = 0.02 m, with `extra` appended.
fn tank(extra: &str) -> String {
    format!(
        r#"
dimension = 2
end_time = 0.2
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [1.0, 0.6]
[[fluid_region]]
min = [0.0, 0.0]
max = [1.0, 0.3]
{extra}
"#
    )
}

fn failure(tag: &str, text: &str) -> (String, PathBuf) {
    let dir = temp_dir(tag);
    let e = run(&parse(text), &RunOptions::new(&dir, Progress::Quiet))
        .expect_err("the case is built to fail");
    (format!("{e:#}"), dir)
}

/// `failed.vtu` exists and holds the `suspect` flags.
fn assert_flagged(dir: &Path) {
    let bytes = std::fs::read(dir.join("failed.vtu")).expect("failed.vtu written");
    let text = String::from_utf8_lossy(&bytes);
    assert!(
        text.contains("Name=\"suspect\""),
        "failed.vtu has the suspect array"
    );
}

#[test]
fn a_blow_up_names_the_fastest_particles_and_the_time_step_settings() {
    // A block thrown at the water at 300 m/s, above the blow-up limit 50 u_ref.
    let (e, dir) = failure(
        "blowup",
        &tank(
            "[[fluid_region]]\nmin = [0.4, 0.32]\nmax = [0.5, 0.4]\nvelocity = [0.0, -300.0]\n[output]\nvtk = false",
        ),
    );
    assert!(e.contains("blow-up limit") && e.contains("step 1"), "{e}");
    assert!(
        e.contains("(Fluid, fastest)") && e.contains("velocity (0.000, -300.000) m/s"),
        "{e}"
    );
    assert!(e.contains("from tank"), "the nearest body is named: {e}");
    assert!(
        e.contains("time.cfl") && e.contains("time.velocity_scale"),
        "{e}"
    );
    assert!(
        e.contains("the last valid step, 0 (t = 0.000000 s), is in last_valid.vtu")
            && e.contains("checkpoint_0000000000.isph holds step 0"),
        "the initial state is kept: {e}"
    );
    assert_flagged(&dir);
}

#[test]
fn a_failed_pressure_solve_names_the_largest_pressures_and_the_solver_settings() {
    let (e, dir) = failure(
        "ppe",
        &tank("[solver]\nmax_iters = 1\nrel_tol = 1e-12\non_failure = \"stop\"\n[output]\nvtk = false"),
    );
    assert!(e.contains("PPE solve did not converge"), "{e}");
    assert!(e.contains("largest |P|"), "{e}");
    assert!(
        e.contains("solver.max_iters") && e.contains("solver.on_failure"),
        "{e}"
    );
    assert_flagged(&dir);
}

#[test]
fn a_failure_after_a_checkpoint_names_it_for_the_restart() {
    // Still water run to 0.05 s with checkpoints, continued with a solve it cannot finish.
    let dir = temp_dir("after");
    let calm = tank("[output]\nvtk = false\ncheckpoint_interval = 0.02");
    let calm = calm.replace("end_time = 0.2", "end_time = 0.05");
    run(&parse(&calm), &RunOptions::new(&dir, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    // A tighter solve that the iteration limit cannot reach: allowed on a restart.
    let strict = calm.replace("end_time = 0.05", "end_time = 0.2")
        + "[solver]\nmax_iters = 1\nrel_tol = 1e-14\non_failure = \"stop\"\n";
    let options = RunOptions {
        restart: Some(isph_cli::checkpoint::locate(&dir).unwrap()),
        ..RunOptions::new(&dir, Progress::Quiet)
    };
    let e = format!("{:#}", run(&parse(&strict), &options).unwrap_err());
    assert!(e.contains("PPE solve did not converge"), "{e}");
    assert!(
        e.contains("(rebuilt by repeating 0 steps from")
            && e.contains("checkpoint_0000000050.isph holds step 50")
            && e.contains("--restart"),
        "the checkpoint continued from is named: {e}"
    );
    assert_flagged(&dir);
}

/// The dam-break column of [`a_failure_keeps_its_last_valid_step_and_a_checkpoint_to_restart_from`]
/// with a frame at every step (Δt is `dt_max` = 1 ms until the front is fast).
fn fast_column() -> String {
    r#"
dimension = 2
end_time = 0.5
output_interval = 0.001
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [0.6, 0.6]
[[fluid_region]]
min = [0.0, 0.0]
max = [0.2, 0.3]
[time]
velocity_scale = 0.04
[output]
checkpoint_interval = 0.03
"#
    .to_string()
}

/// A step that fails leaves the state before it: it is rebuilt by repeating the run from its
/// newest checkpoint, written as `last_valid.vtu` (the frame the run wrote after that step,
/// byte for byte), and checkpointed at the last restart point before the failure; a restart from
/// there repeats the failure exactly.
#[test]
fn a_failure_keeps_its_last_valid_step_and_a_checkpoint_to_restart_from() {
    // A velocity scale of 0.04 m/s puts the blow-up guard at 2 m/s, which the surge front of
    // the 0.3 m column passes in its 154th step (t ≈ 0.153 s; in its 96th with P = 0 at the
    // surface particles' centres).
    let dir = temp_dir("last-valid");
    let case = parse(&fast_column());
    let first = format!(
        "{:#}",
        run(&case, &RunOptions::new(&dir, Progress::Quiet)).unwrap_err()
    );
    assert!(first.contains("blow-up limit"), "{first}");
    let step = |text: &str| -> usize {
        let at = text
            .find("the last valid step, ")
            .expect("the last valid step is named")
            + 21;
        text[at..]
            .split(' ')
            .next()
            .unwrap()
            .trim_end_matches(',')
            .parse()
            .unwrap()
    };
    let last = step(&first);
    // The checkpoint it was rebuilt from: the newest restart point before the failure (restart
    // points fall every 50 steps, the reorder interval).
    let at = first.find(" holds step ").expect("the checkpoint is named") + 12;
    let checkpoint: usize = first[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        checkpoint >= 50 && last > checkpoint,
        "the failure comes after a checkpoint: {first}"
    );
    assert!(
        first.contains(&format!("repeating {} steps from", last - checkpoint))
            && first.contains(&format!(
                "checkpoint_{checkpoint:010}.isph holds step {checkpoint}"
            )),
        "{first}"
    );
    // The run wrote a frame after every step; its last is the last valid step.
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let newest = pvd
        .lines()
        .rev()
        .filter_map(|l| l.split("file=\"").nth(1))
        .find_map(|f| f.split('"').next())
        .expect("frames listed")
        .to_string();
    assert_eq!(newest, format!("particles_{last:05}.vtu"), "a frame a step");
    assert_eq!(
        std::fs::read(dir.join("last_valid.vtu")).unwrap(),
        std::fs::read(dir.join(&newest)).unwrap(),
        "last_valid.vtu is the state after the last valid step"
    );
    let tables: Vec<Vec<u8>> = ["diagnostics.csv", "probes.csv"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    // Continued from the checkpoint named, the run fails again in the same step, and its
    // tables are the first run's.
    let options = RunOptions {
        restart: Some(isph_cli::checkpoint::locate(&dir).unwrap()),
        ..RunOptions::new(&dir, Progress::Quiet)
    };
    let again = format!("{:#}", run(&case, &options).unwrap_err());
    assert_eq!(step(&again), last, "{again}");
    assert!(
        again.contains(&format!("repeating {} steps", last - checkpoint)),
        "{again}"
    );
    for (f, before) in ["diagnostics.csv", "probes.csv"].iter().zip(&tables) {
        assert_eq!(&std::fs::read(dir.join(f)).unwrap(), before, "{f}");
    }
    assert_eq!(
        std::fs::read(dir.join("last_valid.vtu")).unwrap(),
        std::fs::read(dir.join(&newest)).unwrap()
    );
}
