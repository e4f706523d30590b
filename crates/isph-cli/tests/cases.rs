//! Integration tests: the shipped cases at coarse resolution, against analytical solutions and
//! experimental data, and the handling of bad input.

use isph::math::Real;
use isph::pressure::amg::Coarsening;
use isph::pressure::solve::Preconditioner;
use isph::probes::Probe;
use isph::simulation::Simulation;
use isph_cli::case::{self, LoadedCase};
use isph_cli::reference::{interpolate, martin_moyce_front};
use std::path::{Path, PathBuf};

fn case_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../cases")
        .join(name)
}

fn load(name: &str) -> LoadedCase {
    case::load(&case_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn simulation(loaded: &LoadedCase) -> (Simulation<2>, isph_cli::case::Resolved) {
    loaded.case.simulation().unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isph-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn hydrostatic_tank_stays_hydrostatic_for_two_seconds() {
    let mut loaded = load("hydrostatic_tank_2d.toml");
    loaded.case.particles.spacing = 0.02; // H/Δx = 25: coarse enough for CI (about 10 s).
    let (mut sim, _) = simulation(&loaded);
    let (rho0, g, depth): (Real, Real, Real) = (1000.0, 9.81, 0.5);
    while sim.time < 2.0 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let p = &sim.particles;
    // Bed pressure: the wall particles of the bed's middle half. They sit Δx/2 below the bed
    // face, where the hydrostatic pressure is ρ0 g (H + Δx/2) with P = 0 on the surface at H
    // (eq. 6.3b).
    let dx = loaded.case.particles.spacing;
    let bed: Vec<Real> = p
        .walls()
        .filter(|&w| p.position[w][1] < 0.0 && (p.position[w][0] - 0.5).abs() < 0.25)
        .map(|w| p.pressure[w])
        .collect();
    let bed_mean = bed.iter().sum::<Real>() / bed.len() as Real;
    let scale = rho0 * g * depth;
    let bed_expected = rho0 * g * (depth + 0.5 * dx);
    // Tolerance from the issue: 2 % of ρ0 g H.
    assert!(
        (bed_mean - bed_expected).abs() < 0.02 * scale,
        "bed pressure {bed_mean} vs {bed_expected}"
    );
    // RMS of P − ρ0 g (H − y) over the fluid below 1 % of ρ0 g H: half the offset that P = 0 at
    // the surface particles' centres (eq. 6.3, Δx/2 below H) would leave, ρ0 g Δx/2 = 2 % here.
    let fluid = p.fluid();
    let rms = (fluid
        .clone()
        .map(|i| (p.pressure[i] - rho0 * g * (depth - p.position[i][1])).powi(2))
        .sum::<Real>()
        / fluid.len() as Real)
        .sqrt();
    assert!(
        rms < 0.01 * scale,
        "RMS pressure error {rms} Pa, {:.2} %",
        100.0 * rms / scale
    );
    // No particle leaves the tank (faces at x = 0, 1 and y = 0).
    for i in fluid.clone() {
        let r = p.position[i];
        assert!(
            r[0] > 0.0 && r[0] < 1.0 && r[1] > 0.0,
            "particle {} at {r:?}",
            p.id[i]
        );
    }
    // The water stays at rest: mean speed below 1 % of √(g H) (spurious currents only).
    let mean_speed =
        fluid.clone().map(|i| p.velocity[i].norm()).sum::<Real>() / fluid.len() as Real;
    assert!(
        mean_speed < 0.01 * (g * depth).sqrt(),
        "mean speed {mean_speed} m/s"
    );
}

#[test]
fn dam_break_front_follows_martin_moyce() {
    // The default case (a/Δx = 20) up to T = t√(2g/a) = 2.5.
    let loaded = load("dam_break_2d.toml");
    let (mut sim, resolved) = simulation(&loaded);
    let a: Real = 0.05715;
    let scale = (2.0 * 9.81 / a).sqrt();
    let front = resolved
        .scene
        .probes
        .iter()
        .find_map(|(n, p)| (n == "front").then_some(*p))
        .expect("front probe");
    let mut series = vec![(0.0, front.sample(&sim) / a)];
    while sim.time * scale < 2.6 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        if sim.steps % 5 == 0 {
            series.push((sim.time * scale, front.sample(&sim) / a));
        }
    }
    let mut worst: Real = 0.0;
    for (t, z) in martin_moyce_front().into_iter().filter(|&(t, _)| t <= 2.5) {
        let sim_z = interpolate(&series, t).expect("simulated front covers the table");
        worst = worst.max((sim_z - z).abs());
        // Tolerance from the issue: 0.3 in Z for T ≤ 2.5. The experiment lags at early times
        // (the removal of the gate, friction at the walls), so the simulation leads.
        assert!(
            (sim_z - z).abs() <= 0.3,
            "T = {t}: simulated Z = {sim_z:.3}, experiment {z}"
        );
    }
    println!("largest |ΔZ| for T ≤ 2.5: {worst:.3}");
}

#[test]
fn every_shipped_case_loads_and_takes_three_steps() {
    let mut names: Vec<_> = std::fs::read_dir(case_path(""))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    let validation = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../validation");
    names.extend(
        std::fs::read_dir(validation)
            .unwrap()
            .map(|e| e.unwrap().path().join("case.toml"))
            .filter(|p| p.exists()),
    );
    names.sort();
    assert!(names.len() >= 3);
    for path in names {
        let loaded = case::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let (mut sim, resolved) = simulation(&loaded);
        for _ in 0..3 {
            sim.step()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
        for (name, probe) in &resolved.scene.probes {
            let v = probe.sample(&sim);
            assert!(v.is_finite(), "{}: probe {name} = {v}", path.display());
        }
        assert!(!isph_cli::check::summary(&loaded).is_empty());
    }
}

#[test]
fn a_run_writes_every_output() {
    let mut loaded = load("dam_break_2d.toml");
    loaded.case.end_time = 0.01;
    loaded.case.output_interval = Some(0.005);
    let dir = temp_dir("outputs");
    let options = isph_cli::run::RunOptions::new(&dir, isph_cli::run::Progress::Quiet);
    let summary = isph_cli::run::run(&loaded, &options).unwrap_or_else(|e| panic!("{e:#}"));
    assert!(summary.steps > 0);
    for f in [
        "case.resolved.toml",
        "diagnostics.csv",
        "probes.csv",
        "particles.pvd",
        "particles_00000.vtu",
        "particles_00002.vtu",
        "front_martin_moyce.csv",
        "front_martin_moyce.png",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let probes = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    assert_eq!(
        probes.lines().next().unwrap(),
        "time,p_back_wall_base,front"
    );
    assert_eq!(
        probes.lines().count(),
        1 + 3,
        "header and rows at t = 0, 0.005, 0.01"
    );
    let diagnostics = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    assert_eq!(diagnostics.lines().count(), 1 + summary.steps);
    // The resolved case is itself a valid case with the same content.
    let resolved = std::fs::read_to_string(dir.join("case.resolved.toml")).unwrap();
    let again = case::parse(&resolved, Path::new("case.resolved.toml"), "again").unwrap();
    assert_eq!(again.case.particles, loaded.case.particles);
    assert_eq!(again.case.method.shifting(), loaded.case.method.shifting());
    assert_eq!(again.case.resolved_toml(), loaded.case.resolved_toml());
    let _ = std::fs::remove_dir_all(&dir);
}

fn bad(edit: impl Fn(&str) -> String) -> String {
    let text = std::fs::read_to_string(case_path("dam_break_2d.toml")).unwrap();
    match case::parse(&edit(&text), Path::new("bad.toml"), "bad") {
        Ok(_) => panic!("accepted a bad case"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_case_files_are_rejected_with_file_line_and_field() {
    let unknown = bad(|t| {
        t.replace(
            "smoothing_ratio = 1.2",
            "smoothing_ratio = 1.2\nsmothing = 3",
        )
    });
    assert!(
        unknown.starts_with("bad.toml:17:") && unknown.contains("smothing"),
        "{unknown}"
    );
    let wrong_type = bad(|t| t.replace("end_time = 0.25", "end_time = \"long\""));
    assert!(
        wrong_type.starts_with("bad.toml:6:") && wrong_type.contains("expected f64"),
        "{wrong_type}"
    );
    let zero = bad(|t| t.replace("spacing = 0.0028575", "spacing = 0.0"));
    assert!(
        zero.starts_with("bad.toml:15:") && zero.contains("particles.spacing"),
        "{zero}"
    );
    let negative = bad(|t| t.replace("end_time = 0.25", "end_time = -1.0"));
    assert!(
        negative.contains("bad.toml:6: field `end_time`"),
        "{negative}"
    );
    let outside = bad(|t| t.replace("max = [0.05715, 0.1143]", "max = [0.05715, 0.2]"));
    assert!(
        outside.contains("field `fluid_region.0.max`") && outside.contains("inside the tank"),
        "{outside}"
    );
    let coarse = bad(|t| t.replace("max = [0.05715, 0.1143]", "max = [0.005, 0.1143]"));
    assert!(coarse.contains("particle spacings across"), "{coarse}");
    let probe = bad(|t| t.replace("position = [0.0, 0.005715]", "position = [0.5, 0.005715]"));
    assert!(
        probe.contains("field `probes.pressure.0.position`") && probe.contains("outside the tank"),
        "{probe}"
    );
    let missing = bad(|t| t.replace("[tank]", "[tank_box]"));
    assert!(missing.contains("bad.toml:"), "{missing}");
    let ratio = bad(|t| t.replace("smoothing_ratio = 1.2", "smoothing_ratio = 3.0"));
    assert!(ratio.contains("[1, 2]"), "{ratio}");
    let shift = bad(|t| {
        t.replace(
            "[particles]",
            "[method]\nshifting = { khayyer2017_ops = { max_shift = 0.9 } }\n\n[particles]",
        )
    });
    assert!(
        shift.contains("field `method.shifting.khayyer2017_ops.max_shift`")
            && shift.contains("[0, 0.5]"),
        "{shift}"
    );
    let projection = bad(|t| {
        t.replace(
            "[particles]",
            "[method]\nprojection = { exact = { laplacian_weight = 0.0 } }\n\n[particles]",
        )
    });
    assert!(
        projection.contains("field `method.projection.exact.laplacian_weight`")
            && projection.contains("[0.01, 0.5]"),
        "{projection}"
    );
    let offset = bad(|t| {
        t.replace(
            "[particles]",
            "[method]\nsurface_pressure = { at_surface = { offset = 1.5 } }\n\n[particles]",
        )
    });
    assert!(
        offset.contains("field `method.surface_pressure.at_surface.offset`")
            && offset.contains("[0, 1]"),
        "{offset}"
    );
    let exact_surface = bad(|t| {
        t.replace(
            "[particles]",
            "[method]\nprojection = { exact = { laplacian_weight = 0.1 } }\nsurface_pressure = { at_surface = { offset = 0.5 } }\n\n[particles]",
        )
    });
    assert!(
        exact_surface.contains("field `method.surface_pressure`")
            && exact_surface.contains("approximate projection"),
        "{exact_surface}"
    );
    let sensor = bad(|t| {
        t.replace(
            "position = [0.0, 0.005715]",
            "position = [0.01, 0.005715]\nsensor_size = 0.01",
        )
    });
    assert!(
        sensor.contains("field `probes.pressure.0.sensor_size`") && sensor.contains("wall sensor"),
        "{sensor}"
    );
    let coarsening = bad(|t| {
        t.replace(
            "[particles]",
            "[solver]\npreconditioner = { amg = { rebuild_interval = 10, coarsening = \"rs\" } }\n\n[particles]",
        )
    });
    assert!(
        coarsening.starts_with("bad.toml:")
            && coarsening.contains("`smoothed_aggregation` or `ruge_stuben`"),
        "{coarsening}"
    );
    for (key, value, range) in [
        ("velocity_floor", "1.5", "[0, 1]"),
        ("surface_mode", "0.0", "[0.0001, 1]"),
    ] {
        let e = bad(|t| {
            t.replace(
                "[particles]",
                &format!("[time]\n{key} = {value}\n\n[particles]"),
            )
        });
        assert!(
            e.contains(&format!("field `time.{key}`")) && e.contains(range),
            "{e}"
        );
    }
}

#[test]
fn the_cli_rejects_a_bad_case_without_writing_anything() {
    let dir = temp_dir("bad-cli");
    std::fs::create_dir_all(&dir).unwrap();
    let case_file = dir.join("bad.toml");
    let text = std::fs::read_to_string(case_path("dam_break_2d.toml")).unwrap();
    std::fs::write(
        &case_file,
        text.replace("spacing = 0.0028575", "spacing = -0.01"),
    )
    .unwrap();
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_isph"))
        .args([
            "run",
            case_file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(!status.status.success());
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(
        stderr.contains("bad.toml:15: field `particles.spacing`"),
        "{stderr}"
    );
    assert!(
        !out.exists(),
        "an output folder was created for a rejected case"
    );
    let check = std::process::Command::new(env!("CARGO_BIN_EXE_isph"))
        .args([
            "check",
            case_path("hydrostatic_tank_2d.toml").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(check.status.success());
    assert!(String::from_utf8_lossy(&check.stdout).contains("5000 fluid"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // With every preconditioner: our AMG's smoother works on fixed row blocks, the crate's
    // Ruge–Stüben hierarchy and V-cycle run on one thread inside the crate, and everything
    // around them uses the fixed-block reductions.
    for preconditioner in [
        Preconditioner::Jacobi,
        Preconditioner::Amg {
            rebuild_interval: 10,
            coarsening: Coarsening::SmoothedAggregation,
        },
        Preconditioner::Amg {
            rebuild_interval: 10,
            coarsening: Coarsening::RugeStuben,
        },
    ] {
        let mut loaded = load("dam_break_2d.toml");
        loaded.case.particles.spacing = 0.0028575;
        loaded.case.solver.preconditioner = preconditioner;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut sim, _) = simulation(&loaded);
                for _ in 0..60 {
                    sim.step().unwrap();
                }
                (
                    sim.particles.position.clone(),
                    sim.particles.pressure.clone(),
                )
            })
        };
        let (p1, q1) = run(1);
        let (p2, q2) = run(2);
        assert!(
            p1 == p2 && q1 == q2,
            "{preconditioner:?}: positions or pressures differ between 1 and 2 threads"
        );
    }
}

#[test]
fn probes_read_hydrostatic_pressure_and_the_surface() {
    let mut loaded = load("hydrostatic_tank_2d.toml");
    loaded.case.particles.spacing = 0.02;
    let (mut sim, resolved) = simulation(&loaded);
    for _ in 0..200 {
        sim.step().unwrap();
    }
    let value = |name: &str| {
        resolved
            .scene
            .probes
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, p)| p.sample(&sim))
            .unwrap()
    };
    let Probe::Elevation { .. } = resolved.scene.probes[2].1 else {
        panic!("third probe is the gauge")
    };
    // Surface at the top of the particle volumes, H = 0.5 m, within half a spacing.
    let eta = value("eta_centre");
    assert!((eta - 0.5).abs() < 0.01, "elevation {eta}");
    // Mid-depth probe: ρ0 g H/2 with P = 0 on the surface (eq. 6.3b); 1 % of ρ0 g H/2 is half
    // the offset of P = 0 at the top particles' centres (ρ0 g Δx/2 = 4 % of ρ0 g H/2 here).
    let mid = value("p_mid_depth");
    let expected = 1000.0 * 9.81 * 0.25;
    assert!(
        (mid - expected).abs() < 0.01 * 2452.5,
        "mid-depth pressure {mid} vs {expected}"
    );
}

/// The resolved method of the default dam break with `method` as its `[method]` table.
fn dam_break_method(method: &str) -> isph::simulation::Method {
    let text = std::fs::read_to_string(case_path("dam_break_2d.toml"))
        .unwrap()
        .replacen(
            "[particles]",
            &format!("[method]\n{method}\n\n[particles]"),
            1,
        );
    let loaded = case::parse(&text, Path::new("preset.toml"), "preset").unwrap();
    loaded.case.resolve().unwrap().params.method
}

/// A case's own `source`, `gradient`, `shifting` or `collision` overrides its preset; the others
/// come from the preset.
#[test]
fn individual_method_keys_override_the_preset() {
    let method = dam_break_method("stabilization = \"none\"\ngradient = \"corrected_ma2008\"");
    use isph::fluid::shifting::Shifting;
    use isph::pressure::source::Source;
    use isph::sph::operators::Gradient;
    assert_eq!(method.gradient, Gradient::CorrectedMa2008, "overridden");
    assert_eq!(method.source, Source::DensityInvariant, "from the preset");
    assert_eq!(method.shifting, Shifting::None, "from the preset");
    assert_eq!(method.collision, isph::boundary::Collision::None);
    let hybrid = load("dam_break_2d.toml")
        .case
        .resolve()
        .unwrap()
        .params
        .method;
    assert_eq!(hybrid.shifting, Shifting::LIND2012_DEFAULT);
    assert_eq!(hybrid.source, Source::default());
    let paper = dam_break_method("stabilization = \"zhang2018\"");
    assert_eq!(paper.source, Source::Mixed { alpha: 0.05 });
    assert_eq!(paper.shifting, hybrid.shifting);
    // The surface condition: on the surface for the hybrid preset, at the particles for the
    // paper's and, whatever the preset, with the exact projection (whose rows keep it there).
    use isph::fluid::free_surface::{SurfaceDirection, SurfacePressure};
    assert_eq!(
        hybrid.surface_pressure,
        SurfacePressure::AtSurface {
            offset: 0.5,
            direction: SurfaceDirection::FirstMoment
        }
    );
    assert_eq!(paper.surface_pressure, SurfacePressure::AtParticles);
    let exact = dam_break_method("projection = { exact = { laplacian_weight = 0.1 } }");
    assert_eq!(exact.surface_pressure, SurfacePressure::AtParticles);
}
