//! Integration tests of the wave-flume features at coarse resolution: structure loads in still
//! water, the paddle, motion tables, and the floating-body coupling.

use isph::math::Real;
use isph_cli::case::{self, LoadedCase};
use std::path::{Path, PathBuf};

const RHO: Real = 1000.0;
const G: Real = 9.81;

fn parse(text: &str, file: &Path) -> LoadedCase {
    case::parse(text, file, "test").unwrap_or_else(|e| panic!("{e}"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph-flume-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Still water 0.4 m deep in a 1.2 m tank at Δx = 0.02 m, with extra TOML appended.
fn still_tank(extra: &str) -> String {
    format!(
        r#"
dimension = 2
end_time = 0.3
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [1.2, 0.8]
[[fluid_region]]
min = [0.0, 0.0]
max = [1.2, 0.4]
[time]
velocity_scale = 2.0
[output]
vtk = false
{extra}
"#
    )
}

fn run_to(loaded: &LoadedCase, end: Real) -> isph::simulation::Simulation<2> {
    let (mut sim, _) = loaded.case.simulation().unwrap();
    while sim.time < end {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
    }
    sim
}

#[test]
fn fixed_box_in_still_water_carries_its_buoyancy() {
    // A surface-piercing box 0.3 m wide at a draft of 0.14 m.
    let loaded = parse(
        &still_tank(
            r#"
[[structure]]
name = "box"
rectangle = { min = [0.46, 0.26], max = [0.76, 0.46] }
"#,
        ),
        Path::new("box.toml"),
    );
    let sim = run_to(&loaded, 0.3);
    let load = sim.bodies.list[1].load;
    let archimedes = RHO * G * 0.3 * 0.14;
    // The free-surface Dirichlet condition sits at the surface particles' centres, Δx/2 below
    // the surface, so the hydrostatic field is ρ0 g Δx/2 low (docs/theory.md §12.2): the
    // buoyancy is short by ρ0 g (Δx/2) B = 29.4 N/m. Tolerance: that deficit and 1 % more.
    let deficit = RHO * G * 0.01 * 0.3;
    let expected = archimedes - deficit;
    assert!(
        (load.force[1] - expected).abs() < 0.01 * archimedes,
        "buoyancy {} vs {expected} (Archimedes {archimedes})",
        load.force[1]
    );
    // Symmetric box in a symmetric tank: no horizontal force or moment beyond round-off of the
    // 2 % noise level of the side pressures.
    assert!(
        load.force[0].abs() < 1e-3 * archimedes,
        "fx {}",
        load.force[0]
    );
    assert!(
        load.moment.abs() < 1e-3 * archimedes * 0.3,
        "moment {}",
        load.moment
    );
}

#[test]
fn paddle_at_rest_feels_the_hydrostatic_force() {
    let loaded = parse(
        &still_tank(
            r#"
[wavemaker]
type = "piston"
motion = { sinusoidal = { amplitude = 0.0, period = 1.0 } }
"#,
        ),
        Path::new("paddle.toml"),
    );
    let sim = run_to(&loaded, 0.3);
    let fx = sim.bodies.list[1].load.force[0];
    // ρ0 g h²/2 for the depth less the Δx/2 of the free-surface condition (docs/theory.md §12.2):
    // (0.39 m)²; tolerance 3 %, the size of the waterline wall particles' extrapolated
    // (negative) pressures, which pull on the paddle.
    let expected = -0.5 * RHO * G * 0.39 * 0.39;
    assert!(
        (fx - expected).abs() < 0.03 * expected.abs(),
        "paddle fx {fx} vs {expected}"
    );
    // The still flume stays still next to the paddle corner (it did not before dry walls were
    // left out of the Neumann rows: 2.6 m/s).
    let p = &sim.particles;
    let vmax = p.fluid().map(|i| p.velocity[i].norm()).fold(0.0, Real::max);
    assert!(vmax < 0.05, "max speed {vmax} m/s in still water");
}

#[test]
fn piston_follows_a_motion_table() {
    let dir = temp_dir("table");
    std::fs::write(
        dir.join("paddle.csv"),
        "# a ramp of the piston\ntime,displacement\n0,0\n0.1,0\n0.2,0.01\n0.3,0.02\n",
    )
    .unwrap();
    let file = dir.join("case.toml");
    let text = still_tank(
        r#"
[wavemaker]
type = "piston"
motion = { table = { file = "paddle.csv" } }
"#,
    );
    std::fs::write(&file, &text).unwrap();
    let loaded = case::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let sim = run_to(&loaded, 0.25);
    let paddle = &sim.bodies.list[1];
    // Cubic Hermite through the knots with Catmull–Rom tangents: at t = 0.25 s halfway between
    // 0.01 and 0.02 m on a straight segment (tangents 0.1 m/s at both knots) → 0.015 m.
    let t = sim.time;
    let expected = 0.01 + 0.1 * (t - 0.2);
    assert!(
        (paddle.state.offset[0] - expected).abs() < 1e-6,
        "paddle at {} m, table {expected} m",
        paddle.state.offset[0]
    );
    assert!((paddle.state.velocity[0] - 0.1).abs() < 1e-6);
}

#[test]
fn a_bad_motion_table_is_an_error_naming_file_and_line() {
    let dir = temp_dir("badtable");
    std::fs::write(
        dir.join("paddle.csv"),
        "time,displacement\n0,0\n0.2,0.01\n0.1,0.02\n",
    )
    .unwrap();
    let file = dir.join("case.toml");
    std::fs::write(
        &file,
        still_tank(
            r#"
[wavemaker]
type = "piston"
motion = { table = { file = "paddle.csv" } }
"#,
        ),
    )
    .unwrap();
    let err = case::load(&file).unwrap_err().to_string();
    assert!(err.contains("paddle.csv"), "{err}");
    assert!(
        err.contains(":4"),
        "names the line of the unsorted time: {err}"
    );
    assert!(err.contains("wavemaker"), "names the case field: {err}");
    std::fs::remove_file(dir.join("paddle.csv")).unwrap();
    let err = case::load(&file).unwrap_err().to_string();
    assert!(err.contains("paddle.csv"), "missing file: {err}");
}

#[test]
fn bad_structures_are_rejected() {
    let cases = [
        (
            "rectangle = { min = [0.5, 0.2], max = [0.51, 0.5] }",
            "2 particle spacings",
        ),
        ("rectangle = { min = [0.5, 0.2], max = [1.5, 0.5] }", "inside the tank"),
        (
            "polygon = [[0.2, 0.2], [0.6, 0.6], [0.6, 0.2], [0.2, 0.6]]",
            "structure.0.polygon",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { mass = 10.0 } }",
            "inertia",
        ),
    ];
    for (shape, expect) in cases {
        let text = still_tank(&format!("[[structure]]\nname = \"b\"\n{shape}\n"));
        let err = case::parse(&text, Path::new("s.toml"), "s")
            .unwrap_err()
            .to_string();
        assert!(err.contains(expect), "{shape}: {err}");
        assert!(err.starts_with("s.toml:"), "{err}");
    }
}
