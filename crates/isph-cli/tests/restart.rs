//! Checkpoint and restart: a run continued from a checkpoint repeats the uninterrupted run
//! bit for bit (every CSV row and the final particle frame), for the dam break, a wave flume
//! with a floating body, and a case driven by a motion table; runs killed at random moments
//! leave only whole files, and continue to the same result; a checkpoint of another case or
//! format is refused; an output folder holding an earlier run is refused.

use isph::math::Real;
use isph_cli::case::{self, LoadedCase};
use isph_cli::run::{run, Progress, RunOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph-restart-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` as `case.toml` in `dir` and loads it.
fn case_file(dir: &Path, text: &str) -> LoadedCase {
    let file = dir.join("case.toml");
    std::fs::write(&file, text).unwrap();
    case::load(&file).unwrap_or_else(|e| panic!("{e}"))
}

/// `text` with its `end_time = …` line replaced.
fn with_end(text: &str, end: Real) -> String {
    text.lines()
        .map(|l| {
            if l.starts_with("end_time") {
                format!("end_time = {end}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The files a run writes that must be identical after a restart (the plots excepted: PNG
/// encoders need not be deterministic, their data are the CSVs).
fn compared_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv") || n.ends_with(".vtu") || n.ends_with(".pvd"))
        .collect();
    names.sort();
    names
}

fn assert_same_outputs(full: &Path, restarted: &Path) {
    let names = compared_files(full);
    assert!(names.iter().any(|n| n == "diagnostics.csv"));
    assert_eq!(names, compared_files(restarted), "the same files");
    for n in &names {
        let (a, b) = (
            std::fs::read(full.join(n)).unwrap(),
            std::fs::read(restarted.join(n)).unwrap(),
        );
        assert!(a == b, "{n} differs after the restart");
    }
}

/// Runs `text` to its end into `full`; runs it to `stop` into `part` (its outputs after the
/// last checkpoint are what a crash leaves behind), then continues `part` from its newest
/// checkpoint to the end and compares. `files` (name, contents) are written beside both cases.
fn restart_repeats_the_run(tag: &str, text: &str, stop: Real, files: &[(&str, &str)]) {
    let root = temp_dir(tag);
    let part_dir = root.join("part_case");
    std::fs::create_dir_all(&part_dir).unwrap();
    for (name, contents) in files {
        std::fs::write(root.join(name), contents).unwrap();
        std::fs::write(part_dir.join(name), contents).unwrap();
    }
    let loaded = case_file(&root, text);
    let full = root.join("full");
    run(&loaded, &RunOptions::new(&full, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    let short = case_file(&part_dir, &with_end(text, stop));
    let part = root.join("part");
    run(&short, &RunOptions::new(&part, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    let newest = isph_cli::checkpoint::locate(&part).unwrap();
    let again = case_file(&part_dir, text);
    let options = RunOptions {
        restart: Some(newest),
        ..RunOptions::new(&part, Progress::Quiet)
    };
    run(&again, &options).unwrap_or_else(|e| panic!("{e:#}"));
    assert_same_outputs(&full, &part);
}

/// The default dam break, shortened, with checkpoints every 0.03 s.
fn dam_break(end: Real) -> String {
    let text = case::DEFAULT_CASE
        .lines()
        .filter(|l| !l.starts_with("end_time") && !l.starts_with("output_interval"))
        .collect::<Vec<_>>()
        .join("\n");
    format!("end_time = {end}\noutput_interval = 0.02\n{text}\n[output]\ncheckpoint_interval = 0.03\ncheckpoints_kept = 3\n")
}

#[test]
fn a_restarted_dam_break_repeats_the_uninterrupted_run() {
    restart_repeats_the_run("dam", &dam_break(0.12), 0.07, &[]);
}

/// A piston flume 2.4 m long with regular waves, damping, and a floating box released at
/// 0.1 s, at Δx = 0.025 m.
const FLOATING: &str = r#"
dimension = 2
end_time = 0.9
output_interval = 0.05
[particles]
spacing = 0.025
[tank]
min = [0.0, 0.0]
max = [2.4, 0.6]
[[fluid_region]]
min = [0.0, 0.0]
max = [2.4, 0.35]
[wavemaker]
type = "piston"
motion = { regular = { height = 0.03, period = 0.8, ramp_periods = 1.0 } }
[[structure]]
name = "box"
rectangle = { min = [1.0, 0.25], max = [1.3, 0.45] }
motion = { floating = { density = 500.0, release = { angle = 0.05, time = 0.1 }, spring = { stiffness = [20.0, 0.0, 0.0], damping = [2.0, 0.0, 0.0] } } }
[[damping]]
start = 1.8
end = 2.4
strength = 10.0
[time]
velocity_scale = 2.0
[output]
checkpoint_interval = 0.2
vtk_boundary = true
[[probes.elevation]]
name = "gauge"
x = [0.7]
[[probes.pressure]]
name = "keel"
position = [0.0, -0.1]
body = "box"
"#;

#[test]
fn a_restarted_flume_with_a_floating_body_repeats_the_uninterrupted_run() {
    restart_repeats_the_run("floating", FLOATING, 0.5, &[]);
}

/// A piston driven by a motion table in a 1.2 m tank.
const TABLE: &str = r#"
dimension = 2
end_time = 0.5
output_interval = 0.05
[particles]
spacing = 0.025
[tank]
min = [0.0, 0.0]
max = [1.2, 0.6]
[[fluid_region]]
min = [0.0, 0.0]
max = [1.2, 0.3]
[wavemaker]
type = "piston"
motion = { table = { file = "paddle.csv" } }
[time]
velocity_scale = 2.0
[output]
vtk = false
checkpoint_interval = 0.1
[[probes.elevation]]
name = "gauge"
x = [0.6]
"#;

#[test]
fn a_restarted_motion_table_run_repeats_the_uninterrupted_run() {
    let table = "time,displacement\n0,0\n0.1,0\n0.2,0.01\n0.3,0.03\n0.4,0.02\n0.5,0.0\n";
    restart_repeats_the_run("table", TABLE, 0.32, &[("paddle.csv", table)]);
}

#[test]
fn taking_checkpoints_changes_nothing_and_old_ones_are_pruned() {
    // Checkpoints at every restart point (a wall-clock interval of a nanosecond) against none.
    let root = temp_dir("unchanged");
    let none = dam_break(0.06)
        .replace("checkpoint_interval = 0.03\n", "")
        .replace("checkpoints_kept = 3\n", "");
    let every = dam_break(0.06).replace(
        "checkpoint_interval = 0.03",
        "checkpoint_wall_interval = 1e-9",
    );
    let plain = root.join("plain");
    run(
        &case_file(&root, &none),
        &RunOptions::new(&plain, Progress::Quiet),
    )
    .unwrap_or_else(|e| panic!("{e:#}"));
    assert!(!plain.join("checkpoints").exists());
    let checked = root.join("checked");
    let summary = run(
        &case_file(&root, &every),
        &RunOptions::new(&checked, Progress::Quiet),
    )
    .unwrap_or_else(|e| panic!("{e:#}"));
    assert_same_outputs(&plain, &checked);
    let kept = isph_cli::checkpoint::list(&checked.join("checkpoints")).unwrap();
    let steps: Vec<usize> = kept.iter().map(|(s, _)| *s).collect();
    // The last restart point, the final step included (the loop checks after every step).
    let last = summary.steps / 50 * 50;
    assert_eq!(
        steps,
        vec![last - 100, last - 50, last],
        "the newest 3, every 50 steps"
    );
}

#[test]
fn a_checkpoint_of_another_case_or_a_damaged_one_is_refused() {
    let root = temp_dir("refuse");
    let loaded = case_file(&root, &dam_break(0.04));
    let out = root.join("out");
    run(&loaded, &RunOptions::new(&out, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    let checkpoint = isph_cli::checkpoint::locate(&out).unwrap();
    let restart = |loaded: &LoadedCase, file: &Path| {
        let options = RunOptions {
            restart: Some(file.to_path_buf()),
            ..RunOptions::new(&out, Progress::Quiet)
        };
        format!("{:#}", run(loaded, &options).unwrap_err())
    };
    // Another case: a different viscosity.
    let other = case_file(
        &root,
        &dam_break(0.04).replace("viscosity = 1.0e-6", "viscosity = 2.0e-6"),
    );
    let e = restart(&other, &checkpoint);
    assert!(
        e.contains("fluid.viscosity") && e.contains("another case"),
        "{e}"
    );
    // A truncated file, another format version, and something that is no checkpoint.
    let bytes = std::fs::read(&checkpoint).unwrap();
    let cut = root.join("cut.isph");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = restart(&loaded, &cut);
    assert!(e.contains("truncated"), "{e}");
    let mut newer = bytes.clone();
    newer[16] = newer[16].wrapping_add(1);
    let version = root.join("version.isph");
    std::fs::write(&version, &newer).unwrap();
    let e = restart(&loaded, &version);
    assert!(e.contains("format version"), "{e}");
    let toml = root.join("case.toml");
    let e = restart(&loaded, &toml);
    assert!(e.contains("not a usable checkpoint"), "{e}");
}

#[test]
fn an_output_folder_of_an_earlier_run_is_refused_unless_overwritten() {
    let root = temp_dir("reuse");
    let loaded = case_file(&root, &dam_break(0.02));
    let out = root.join("out");
    run(&loaded, &RunOptions::new(&out, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("particles_09999.vtu"), "stale").unwrap();
    let e = format!(
        "{:#}",
        run(&loaded, &RunOptions::new(&out, Progress::Quiet)).unwrap_err()
    );
    assert!(
        e.contains("holds an earlier run") && e.contains("--overwrite"),
        "{e}"
    );
    let options = RunOptions {
        overwrite: true,
        ..RunOptions::new(&out, Progress::Quiet)
    };
    run(&loaded, &options).unwrap_or_else(|e| panic!("{e:#}"));
    assert!(
        !out.join("particles_09999.vtu").exists(),
        "stale frame cleared"
    );
    assert!(
        out.join("notes.txt").exists(),
        "a file isph did not write is kept"
    );
}

/// Every CSV in `dir` is whole: it ends with a newline, and each row has the header's columns.
fn assert_whole_tables(dir: &Path) {
    for name in ["probes.csv", "diagnostics.csv"] {
        let path = dir.join(name);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        if text.is_empty() {
            continue;
        }
        assert!(text.ends_with('\n'), "{name} ends in a partial row");
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        for (k, line) in lines.enumerate() {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), columns, "{name} row {k}: {line}");
            assert!(fields[0].parse::<Real>().is_ok(), "{name} row {k}: {line}");
        }
    }
    if let Ok(text) = std::fs::read_to_string(dir.join("particles.pvd")) {
        assert!(text.ends_with("</VTKFile>\n"), "particles.pvd is whole");
    }
    for (_, file) in isph_cli::checkpoint::list(&dir.join("checkpoints")).unwrap() {
        isph_cli::checkpoint::read(&file).unwrap_or_else(|e| panic!("{e:#}"));
    }
}

/// Rows of `diagnostics.csv` in `dir` (0 if absent).
fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("diagnostics.csv")).map_or(0, |t| t.lines().count())
}

#[test]
fn runs_killed_at_random_moments_leave_whole_files_and_continue_to_the_same_result() {
    let root = temp_dir("kill");
    let text = dam_break(0.12).replace("checkpoint_interval = 0.03", "checkpoint_interval = 0.01");
    let loaded = case_file(&root, &text);
    let full = root.join("full");
    run(&loaded, &RunOptions::new(&full, Progress::Quiet)).unwrap_or_else(|e| panic!("{e:#}"));
    let total = rows(&full);
    let isph = env!("CARGO_BIN_EXE_isph");
    let out = root.join("killed");
    // Kill points: after a pseudo-random number of diagnostics rows, each later than the last.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15 ^ u64::from(std::process::id());
    let mut kills = 0;
    let mut started = false;
    loop {
        let mut cmd = Command::new(isph);
        cmd.args(["run", "--quiet", "--threads", "1"])
            .arg(root.join("case.toml"))
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if started
            && !isph_cli::checkpoint::list(&out.join("checkpoints"))
                .unwrap()
                .is_empty()
        {
            cmd.arg("--restart").arg(&out);
        } else if started {
            cmd.arg("--overwrite");
        }
        started = true;
        let mut child = cmd.spawn().unwrap();
        if kills >= 4 {
            assert!(child.wait().unwrap().success(), "the last restart finishes");
            break;
        }
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let target = rows(&out) + 30 + (state >> 33) as usize % (total / 6);
        loop {
            if rows(&out) >= target || child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        kills += 1;
        assert_whole_tables(&out);
    }
    assert_whole_tables(&out);
    assert_same_outputs(&full, &out);
}

#[test]
fn a_closed_stdout_is_not_a_failure() {
    let isph = env!("CARGO_BIN_EXE_isph");
    let cases = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/dam_break_2d.toml");
    let mut child = Command::new(isph)
        .arg("check")
        .arg(&cases)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away, as `| head -0` does
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "exit {status}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}
