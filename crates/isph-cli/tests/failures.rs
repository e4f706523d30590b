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
    assert!(e.contains("no checkpoint was written"), "{e}");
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
        e.contains("the newest checkpoint is") && e.contains("--restart"),
        "{e}"
    );
    assert_flagged(&dir);
}
