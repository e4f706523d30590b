//! Integration tests of the wave-flume features at coarse resolution: structure loads in still
//! water, the paddle, motion tables, and the floating-body coupling.

use isph::math::{Real, Vector};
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

/// A fixed structure `name` with fitted walls: the polygon `shape` (vertices about its reference
/// point) turned by `theta` \[rad\] about the point `centre`; its vertices and TOML block.
fn heeled_fitted(
    name: &str,
    shape: &[(Real, Real)],
    centre: Vector<2>,
    theta: Real,
) -> (Vec<Vector<2>>, String) {
    let (c, s) = (theta.cos(), theta.sin());
    let vertices: Vec<Vector<2>> = shape
        .iter()
        .map(|&(x, z)| centre + Vector::<2>::new(c * x - s * z, s * x + c * z))
        .collect();
    let list: Vec<String> = vertices
        .iter()
        .map(|v| format!("[{}, {}]", v.x, v.y))
        .collect();
    let structure = format!(
        "[[structure]]\nname = \"{name}\"\npolygon = [{}]\nlayout = \"fitted\"\nreference_point = [{}, {}]\n",
        list.join(", "),
        centre.x,
        centre.y
    );
    (vertices, structure)
}

/// The still tank with a box 0.3 m × 0.2 m piercing the surface at x = 0.46–0.76 m (draft
/// 0.14 m), with `motion` (a TOML line of the structure, or empty: fixed).
fn box_in_still_tank(motion: &str) -> LoadedCase {
    let structure = format!(
        "[[structure]]\nname = \"box\"\nrectangle = {{ min = [0.46, 0.26], max = [0.76, 0.46] }}\n{motion}\n"
    );
    parse(&still_tank(&structure), Path::new("box.toml"))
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
    let loaded = box_in_still_tank("");
    let sim = run_to(&loaded, 0.3);
    let load = sim.bodies.list[1].load;
    let archimedes = RHO * G * 0.3 * 0.14;
    let expected = archimedes;
    // P = 0 on the surface (eq. 6.3b). Tolerance 1 %: a third of the deficit of P = 0 at the
    // surface particles' centres, Δx/2 below the surface, ρ0 g (Δx/2) B = 29.4 N/m = 7 % here.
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

/// A box heeled by 0.1 rad, given as a polygon with its boundary particles fitted to its edges,
/// held fixed in still water with its centre on the still-water level: its vertical load is the
/// weight of the water it displaces below the still-water level (P = 0 on the surface,
/// eq. 6.3b), exactly computed for the tilted section. The level is the one at which the water
/// that the tank holds, `N Δx²` for `N` fluid particles, fills the tank round the box (0.4 m to
/// about a millimetre: the lattice holds whole particles).
#[test]
fn heeled_box_with_fitted_walls_carries_its_buoyancy() {
    use isph::bodies::hydrostatics::submerged;
    let corners = [(-0.15, -0.1), (0.15, -0.1), (0.15, 0.1), (-0.15, 0.1)];
    let (vertices, structure) = heeled_fitted("box", &corners, Vector::<2>::new(0.6037, 0.4), 0.1);
    let loaded = parse(&still_tank(&structure), Path::new("heeled.toml"));
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let volume = sim.particles.fluid().len() as Real * 0.02 * 0.02;
    let held = |level: Real| 1.2 * level - submerged(&vertices, level).map_or(0.0, |(a, _)| a);
    let (mut lo, mut hi) = (0.3, 0.5);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if held(mid) > volume {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let (area, _) = submerged(&vertices, lo).unwrap();
    let expected = RHO * G * area;
    let mut samples = Vec::new();
    while sim.time < 1.0 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        if sim.time >= 0.3 {
            samples.push(sim.bodies.list[1].load.force[1]);
        }
    }
    samples.sort_by(Real::total_cmp);
    let median = samples[samples.len() / 2];
    // The median over 0.3–1.0 s: the load of a body in water that settles from its lattice start
    // carries the tank's small sloshing and single-sample spikes (issue 25 item 2), which a single
    // sample would gate on. Tolerance 0.5 %: measured +0.33 % here (medians of 0.5 s windows up
    // to 2 s: 0.0 to +0.4 %); the same polygon on the lattice (a staircase of wall particles)
    // reads 1.1 % low, and the upright lattice box of
    // `fixed_box_in_still_water_carries_its_buoyancy` is held to 1 %.
    assert!(
        (median - expected).abs() < 0.005 * expected,
        "median buoyancy {median} vs {expected} (level {lo} m)"
    );
}

/// The packing (`[particles] packing`, docs/theory.md eq. 12.1d) of the still water round the
/// heeled fitted box of `heeled_box_with_fitted_walls_carries_its_buoyancy`: the lattice cut to
/// the fitted walls leaves gaps (the fluid beside them over 15 % short of ρ0, read by the
/// summation density); the packing closes them to a few per cent, moves only the fluid near the
/// box (the rest stays on its lattice sites, the surface row at its height), keeps every particle,
/// and the water that settles from the packed start carries far less energy. Measured at
/// Δx = 0.02 m, largest kinetic energy over 0.3–1.0 s: 0.0999 J/m unpacked, 0.00085 J/m after 300
/// passes (118 times less); gated at 10 times. Neither stays still water for long: both are
/// stirred up from the box's lower corner after 2–5 s (record 0047).
#[test]
fn packing_closes_the_gaps_round_a_fitted_wall_and_the_water_starts_quieter() {
    let corners = [(-0.15, -0.1), (0.15, -0.1), (0.15, 0.1), (-0.15, 0.1)];
    let (_, structure) = heeled_fitted("box", &corners, Vector::<2>::new(0.6037, 0.4), 0.1);
    let mut energy = Vec::new();
    for packing in ["", "packing = { passes = 300 }"] {
        let text = still_tank(&structure)
            .replace("spacing = 0.02\n", &format!("spacing = 0.02\n{packing}\n"));
        let loaded = parse(&text, Path::new("packed.toml"));
        let (mut sim, _) = loaded.case.simulation().unwrap();
        let n = sim.particles.fluid().len();
        if let Some(report) = sim.packed {
            assert!(
                report.density_error.0 > 0.15 && report.density_error.1 < 0.05,
                "{report:?}"
            );
            assert!(report.last_shift < 0.01 * 0.02, "{report:?}");
            // Only the fluid near the box moves: far from it every particle is on its lattice
            // site, and the surface's top row keeps its height.
            let p = &sim.particles;
            let box_walls: Vec<Vector<2>> = p
                .walls()
                .filter(|&w| p.body[w] == 1)
                .map(|w| p.position[w])
                .collect();
            for i in p.fluid() {
                let r = p.position[i];
                let site = (r / 0.02 - Vector::<2>::new(0.5, 0.5)).map(Real::round);
                let on_site = (r / 0.02 - Vector::<2>::new(0.5, 0.5) - site).norm() < 1e-9;
                // Beyond the band of two kernel supports (2 · 2h = 0.096 m) round the box's
                // walls, measured from the lattice site, with half a spacing to spare.
                let at = (site + Vector::<2>::new(0.5, 0.5)) * 0.02;
                let far = box_walls.iter().all(|w| (at - w).norm() > 0.096 + 0.01);
                assert!(on_site || !far, "particle at {r:?} moved, far from the box");
                if site.y == 19.0 {
                    assert!(
                        (r.y - 0.39).abs() < 1e-12,
                        "surface particle moved to {r:?}"
                    );
                }
            }
            assert!(report.moving > 100, "{report:?}");
        } else {
            assert!(packing.is_empty(), "not packed");
        }
        let mut largest: Real = 0.0;
        while sim.time < 1.0 {
            sim.step().unwrap_or_else(|e| panic!("{e}"));
            if sim.time >= 0.3 {
                largest = largest.max(sim.energies().0);
            }
        }
        assert_eq!(sim.particles.fluid().len(), n);
        energy.push(largest);
    }
    println!("largest kinetic energy over 0.3–1.0 s [J/m]: {energy:?}");
    assert!(
        energy[1] < energy[0] / 10.0,
        "largest kinetic energy over 0.3–1.0 s: unpacked {:.2e} J/m, packed {:.2e} J/m",
        energy[0],
        energy[1]
    );
}

/// The load quadrature alone (eqs. 12.2–12.2b), without the flow: the exact hydrostatic pressure
/// below a level is set on every particle of a heeled rectangle and of the rounded-bilge section
/// (fitted walls, Δx = 0.02 m), and the load is measured at once. Its force and moment about the
/// centre must be those of the displaced water, computed exactly for the pose
/// (`bodies::hydrostatics::submerged`). The moment of a heeled section is the small difference of
/// large pressure moments (0.76 N m/m against ρ g A B/2 ≈ 40 N m/m for the rectangle), so it shows
/// where on the surface each piece's pressure acts: with one point per particle, which put a
/// corner's two pieces at the corner, the rectangle read +6 to +8 %. Tolerance 1.5 % of the moment:
/// measured −0.7 % to +0.4 % (the pieces that straddle the water line carry a linear pressure that
/// goes negative above it); the force within 0.1 %.
#[test]
fn hydrostatic_loads_on_heeled_sections_are_exact_for_the_pieces() {
    use isph::bodies::hydrostatics::submerged;
    let bilge: Vec<(Real, Real)> = vec![
        (-0.2, 0.148),
        (-0.2, -0.0568),
        (-0.1987, -0.0682),
        (-0.1949, -0.079),
        (-0.1888, -0.0887),
        (-0.1807, -0.0968),
        (-0.171, -0.1029),
        (-0.1602, -0.1067),
        (-0.1488, -0.108),
        (0.1488, -0.108),
        (0.1602, -0.1067),
        (0.171, -0.1029),
        (0.1807, -0.0968),
        (0.1888, -0.0887),
        (0.1949, -0.079),
        (0.1987, -0.0682),
        (0.2, -0.0568),
        (0.2, 0.148),
    ];
    let rectangle = vec![(-0.15, -0.1), (0.15, -0.1), (0.15, 0.1), (-0.15, 0.1)];
    let level = 0.39;
    for (shape, centre, angles) in [
        (&rectangle, Vector::<2>::new(0.6037, 0.4), [0.05, 0.1, 0.2]),
        (&bilge, Vector::<2>::new(0.6037, 0.308), [0.05, 0.1, 0.2]),
    ] {
        for theta in angles {
            let (vertices, structure) = heeled_fitted("b", shape, centre, theta);
            let loaded = parse(&still_tank(&structure), Path::new("heeled.toml"));
            let (mut sim, _) = loaded.case.simulation().unwrap();
            let p = &mut sim.particles;
            let wet: Vec<bool> = p.position.iter().map(|r| r.y < level).collect();
            for (pressure, r) in p.pressure.iter_mut().zip(&p.position) {
                *pressure = (RHO * G * (level - r.y)).max(0.0);
            }
            sim.bodies
                .measure_loads(&sim.particles, &wet, RHO, Vector::<2>::new(0.0, -G));
            let load = sim.bodies.list[1].load;
            let (area, centroid) = submerged(&vertices, level).unwrap();
            let (force, moment) = (RHO * G * area, RHO * G * area * (centroid.x - centre.x));
            assert!(
                (load.force[1] / force - 1.0).abs() < 1e-3,
                "θ = {theta}: buoyancy {} vs {force}",
                load.force[1]
            );
            assert!(
                (load.moment / moment - 1.0).abs() < 0.015,
                "θ = {theta}: moment {} vs {moment}",
                load.moment
            );
        }
    }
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
    // ρ0 g h²/2 with P = 0 on the surface (eq. 6.3b); tolerance 3 %, the size of the waterline
    // wall particles' extrapolated (negative) pressures, which pull on the paddle. (P = 0 at the
    // surface particles' centres, Δx/2 lower, gave (0.39 m)², 5 % less.)
    let expected = -0.5 * RHO * G * 0.4 * 0.4;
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
            "rectangle = { min = [0.5, 0.2], max = [0.52, 0.5] }",
            "2 particle spacings",
        ),
        ("rectangle = { min = [0.5, 0.2], max = [1.5, 0.5] }", "inside the tank"),
        ("rectangle = { min = [0.5, 0.2], max = [0.7, 0.45] }", "0.44 and 0.46"),
        (
            "polygon = [[0.2, 0.2], [0.6, 0.6], [0.6, 0.2], [0.2, 0.6]]",
            "structure.0.polygon",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { mass = 10.0 } }",
            "inertia",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { density = 500.0, free = [\"heave\"], release = { angle = 0.1, time = 1.0 } } }",
            "structure.0.motion.floating.release.angle`: is 0.1, but \"roll\" is not among the free",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { density = 500.0, release = { time = 0.0 } } }",
            "structure.0.motion.floating.release.time",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { density = 500.0, spring = { stiffness = [10.0, -1.0, 0.0] } } }",
            "structure.0.motion.floating.spring.stiffness`: must be three finite values ≥ 0",
        ),
        (
            "rectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { density = 500.0, spring = { stiffness = [10.0, 0.0, 0.0], damping = [1.0] } } }",
            "structure.0.motion.floating.spring.damping",
        ),
        (
            "polygon = [[0.5, 0.2], [0.7, 0.2], [0.7, 0.5], [0.6, 0.3], [0.5, 0.5]]\nlayout = \"fitted\"",
            "structure.0.layout`: the fitted layout needs a convex polygon",
        ),
        (
            "rectangle = { min = [0.5, 0.0], max = [0.7, 0.5] }\nlayout = \"fitted\"",
            "must not touch the tank walls",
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

/// A probe fixed to a body moves with it: a sensor given in body coordinates at the bottom of a
/// box that heaves and rolls (prescribed) reads what a fixed sensor at the moved point reads,
/// the point computed here from the pose, `o + X + R(θ) local`.
#[test]
fn a_probe_fixed_to_a_body_moves_with_it() {
    let motion = "reference_point = [0.61, 0.36]\nmotion = { prescribed = { sinusoidal = { amplitude = [0.0, 0.01], angle_amplitude = 0.05, period = 0.4 } } }";
    let mut loaded = box_in_still_tank(motion);
    loaded.case.probes.pressure.push(case::PressureProbe {
        name: "bottom".into(),
        position: vec![0.0, -0.1],
        sensor_size: Some(0.04),
        body: Some("box".into()),
    });
    let (mut sim, resolved) = loaded.case.simulation().unwrap();
    let (_, probe) = resolved.scene.probes.last().unwrap();
    let isph::probes::Probe::OnBody { body, local, size } = *probe else {
        panic!("an attached probe: {probe:?}");
    };
    assert_eq!(
        (body, size),
        (1, Some(0.04)),
        "on the box's surface, a sensor"
    );
    while sim.time < 0.1 {
        sim.step().unwrap();
    }
    let (t, w) = (sim.time, 2.0 * std::f64::consts::PI / 0.4);
    let (dz, angle) = (0.01 * (w * t).sin(), 0.05 * (w * t).sin());
    let moved = Vector::<2>::new(
        0.61 + local[0] * angle.cos() - local[1] * angle.sin(),
        0.36 + dz + local[0] * angle.sin() + local[1] * angle.cos(),
    );
    let fixed = isph::probes::Probe::WallPressure {
        position: moved,
        size: 0.04,
    };
    let (a, b) = (probe.sample(&sim), fixed.sample(&sim));
    assert!(a.is_finite() && a > 0.0, "a submerged sensor reads {a} Pa");
    assert!((a - b).abs() <= 1e-9 * b.abs(), "{a} vs {b} at {moved:?}");
    // Off the surface, in the fluid, it reads the fluid pressure where the point is now.
    loaded.case.probes.pressure.last_mut().unwrap().sensor_size = None;
    loaded.case.probes.pressure.last_mut().unwrap().position = vec![0.0, -0.14];
    let (_, resolved) = loaded.case.simulation().unwrap();
    let isph::probes::Probe::OnBody { size: None, .. } = resolved.scene.probes.last().unwrap().1
    else {
        panic!("a fluid probe below the box");
    };
}

#[test]
fn a_spring_reaches_the_floating_body() {
    let text = still_tank(
        "[[structure]]\nname = \"b\"\nrectangle = { min = [0.5, 0.2], max = [0.7, 0.5] }\nmotion = { floating = { density = 500.0, spring = { stiffness = [120.0, 0.0, 3.0], damping = [4.0, 0.0, 0.5] } } }\n",
    );
    let loaded = case::parse(&text, Path::new("s.toml"), "s").unwrap();
    let (sim, _) = loaded.case.simulation().unwrap();
    let isph::bodies::Motion::Floating(f) = sim.bodies.list[1].motion else {
        panic!("the structure floats");
    };
    let spring = f.spring.expect("the spring is kept");
    assert_eq!(spring.stiffness, [120.0, 0.0, 3.0]);
    assert_eq!(spring.damping, [4.0, 0.0, 0.5]);
    let summary = isph_cli::check::summary(&loaded);
    assert!(
        summary.contains("on a spring K = [120.0, 0.0, 3.0], C = [4.0, 0.0, 0.5]"),
        "{summary}"
    );
}

/// Time series of a probe over `[from, to]`, sampled every 0.01 s while stepping.
fn gauge_series(
    sim: &mut isph::simulation::Simulation<2>,
    probes: &[(String, isph::probes::Probe<2>)],
    end: Real,
    from: Real,
) -> Vec<(Real, Vec<Real>)> {
    let mut rows = Vec::new();
    let mut next = 0.0;
    while sim.time < end {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        if sim.time >= next {
            next += 0.01;
            if sim.time >= from {
                rows.push((
                    sim.time,
                    probes.iter().map(|(_, p)| p.sample(sim)).collect(),
                ));
            }
        }
    }
    rows
}

#[test]
fn piston_generates_the_biesel_wave_height() {
    // kh = 1.0 in h = 0.3 m (T = 1.259 s, L = 1.885 m), H = 0.045 m at Δx = 0.03 m (h/Δx = 10,
    // H/Δx = 1.5): the coarse version of `isph validate wavemaker_biesel`.
    let (h, kh, height, dx) = (0.3, 1.0, 0.045, 0.03);
    let k: Real = kh / h;
    let omega = (G * k * kh.tanh()).sqrt();
    let (period, wavelength) = (
        2.0 * std::f64::consts::PI / omega,
        2.0 * std::f64::consts::PI / k,
    );
    let cg = isph::waves::theory::group_velocity(k, h, G);
    let x0 = 1.0;
    let length = ((x0 + 2.75 * wavelength) / dx).ceil() * dx;
    let end = 2.0 * period + (x0 + wavelength) / cg + 3.0 * period;
    let text = format!(
        r#"
dimension = 2
end_time = {end}
[particles]
spacing = {dx}
[tank]
min = [0.0, 0.0]
max = [{length}, 0.6]
[[fluid_region]]
min = [0.0, 0.0]
max = [{length}, {h}]
[wavemaker]
type = "piston"
motion = {{ regular = {{ height = {height}, period = {period}, ramp_periods = 2.0 }} }}
[[damping]]
start = {zone}
end = {length}
[time]
velocity_scale = 2.0
[output]
vtk = false
[[probes.elevation]]
name = "g0"
x = [{x0}]
[[probes.elevation]]
name = "g3"
x = [{x3}]
"#,
        zone = x0 + 1.25 * wavelength,
        x3 = x0 + wavelength,
    );
    let loaded = parse(&text, Path::new("piston.toml"));
    let (mut sim, resolved) = loaded.case.simulation().unwrap();
    let rows = gauge_series(&mut sim, &resolved.scene.probes, end, end - 3.0 * period);
    let t: Vec<Real> = rows.iter().map(|r| r.0).collect();
    let measured = |k: usize| {
        let eta: Vec<Real> = rows.iter().map(|r| r.1[k]).collect();
        2.0 * isph::waves::analysis::harmonic_amplitude(&t, &eta, omega).0
    };
    let (h0, h3) = (measured(0), measured(1));
    // Tolerance 15 %: first-order (Biesel) theory at H/L = 0.024, and at this coarse
    // resolution (H/Δx = 1.5) the numerical dissipation of SPH; the full-resolution check is
    // `isph validate wavemaker_biesel` (±10 %).
    assert!(
        (h0 - height).abs() < 0.15 * height,
        "wave height at x = {x0} m: {h0} m, target {height} m"
    );
    // Decay along one wavelength: below 25 % at this resolution.
    assert!(
        h3 > 0.75 * h0,
        "height {h3} m one wavelength further (at g0: {h0} m)"
    );
}

#[test]
fn light_floating_box_settles_stably_at_its_draft() {
    // Box 0.3 m × 0.2 m of density 500 kg/m³ (mass 30 kg/m, added mass in heave larger),
    // released 0.04 m below its equilibrium draft, heave only, Δx = 0.02 m.
    let text = r#"
dimension = 2
end_time = 2.5
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [3.0, 0.8]
[[fluid_region]]
min = [0.0, 0.0]
max = [3.0, 0.4]
[[structure]]
name = "box"
rectangle = { min = [1.36, 0.26], max = [1.66, 0.46] }
motion = { floating = { density = 500.0, free = ["heave"] } }
[[damping]]
start = 1.0
end = 0.0
[[damping]]
start = 2.0
end = 3.0
[time]
velocity_scale = 2.0
[output]
vtk = false
"#;
    let loaded = parse(text, Path::new("float.toml"));
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let mut z = Vec::new();
    while sim.time < 2.5 {
        let r = sim.step().unwrap_or_else(|e| panic!("{e}"));
        assert!(r.coupling_converged, "coupling failed at t = {}", sim.time);
        z.push((sim.time, sim.bodies.list[1].reference_point()[1]));
    }
    // Archimedes: draft d = 0.1 m; the water level after release is
    // (3·0.4 − 0.3·0.14 + 0.3·d)/3 and the box centre sits at level − d + 0.1. Tolerance
    // 0.25 Δx around the Archimedes position: half the Δx/2 by which P = 0 at the surface
    // particles' centres (eq. 6.3) sank it (docs/theory.md §12.2); the late window still holds
    // part of the decaying oscillation.
    let level = (3.0 * 0.4 - 0.3 * 0.14 + 0.3 * 0.1) / 3.0;
    let z_eq = level - 0.1 + 0.1;
    let late: Vec<Real> = z
        .iter()
        .filter(|(t, _)| *t > 1.5)
        .map(|(_, z)| *z)
        .collect();
    let mean = late.iter().sum::<Real>() / late.len() as Real;
    assert!(
        (mean - z_eq).abs() < 0.25 * 0.02,
        "mean heave position {mean} m, Archimedes {z_eq} m"
    );
    // The oscillation decays: the late excursion about the mean is under half the release
    // offset of 0.04 m.
    let swing = late.iter().map(|z| (z - mean).abs()).fold(0.0, Real::max);
    assert!(swing < 0.02, "late heave excursion {swing} m");
}

#[test]
fn heeled_floating_box_rolls_back_without_gaining_energy() {
    // A box 0.4 m × 0.2 m of density 500 kg/m³ (draft 0.1 m, I_G = 0.667 kg m, GM = 0.083 m,
    // dry roll period 2π √(I_G / (ρ g V GM)) = 0.90 s), heeled by 0.1 rad at its draft over
    // 1.5 s, held to 3 s while the waves of the heeling leave, and released; heave and roll
    // free; Δx = 0.025 m. (The tender
    // 0.3 m box of `cases/floating_box_roll_2d.toml`, GM = 0.025 m, swung to −0.109 rad at this
    // resolution, and to −0.080 rad at Δx = 0.02 m: docs/theory.md §12.3.)
    let text = r#"
dimension = 2
end_time = 3.8
[particles]
spacing = 0.025
[tank]
min = [0.0, 0.0]
max = [2.4, 0.8]
[[fluid_region]]
min = [0.0, 0.0]
max = [2.4, 0.4]
[[structure]]
name = "box"
rectangle = { min = [1.0, 0.3], max = [1.4, 0.5] }
motion = { floating = { density = 500.0, free = ["heave", "roll"], release = { angle = 0.1, time = 3.0 } } }
[[damping]]
start = 0.7
end = 0.0
[[damping]]
start = 1.7
end = 2.4
[time]
velocity_scale = 2.0
[fluid]
gravity = [0.0, GRAVITY]
[output]
vtk = false
"#;
    // The first swing after the release is not reproducible run by run: with gravity scaled by
    // 1 + k·10⁻⁹ (k = 0…7) its extreme was −0.073 … −0.104 rad (mean −0.088, 2 of 8 beyond
    // −0.1), and −0.036 … −0.118 rad (mean −0.083, 3 of 8) with a neighbour list kept from step
    // to step that was tried in issue 5. The held box's moment noise drives it (docs/theory.md
    // §10). So the swing is judged on the mean of four such runs (k = 0…3: −0.082 rad, −0.086
    // with that list), each run on the rest.
    let mut extremes = Vec::new();
    for k in 0..4 {
        let gravity = -G * (1.0 + k as Real * 1e-9);
        let loaded = parse(
            &text.replace("GRAVITY", &format!("{gravity:e}")),
            Path::new("roll.toml"),
        );
        let (t_min, a_min) = released_roll(loaded);
        // Half a natural period: not below the dry half-period 0.45 s (the added inertia is
        // positive; 0.42 s allows for a flat extreme) and under 0.8 s (added inertia below
        // 220 % of I_G).
        let half = t_min - 3.0;
        assert!(
            (0.42..0.8).contains(&half),
            "run {k}: roll half-period {half} s (dry 0.45 s)"
        );
        extremes.push(a_min);
    }
    // Roll is damped by radiation, so the far extreme is smaller than the release heel of
    // 0.1 rad (no energy gained); it must also be a real swing, not an overdamped creep.
    let mean = extremes.iter().sum::<Real>() / extremes.len() as Real;
    assert!(
        mean < -0.03 && mean > -0.1,
        "mean first opposite roll extreme {mean} rad of {extremes:?} (released at 0.1 rad)"
    );
}

/// Runs the heeled box of [`heeled_floating_box_rolls_back_without_gaining_energy`] to 3.8 s,
/// checks the held box's restoring moment, and returns the time and angle of the first extreme
/// after the release.
fn released_roll(loaded: LoadedCase) -> (Real, Real) {
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let mut roll = Vec::new();
    let mut held_moment = Vec::new();
    while sim.time < 3.8 {
        let r = sim.step().unwrap_or_else(|e| panic!("{e}"));
        assert!(r.coupling_converged, "coupling failed at t = {}", sim.time);
        let s = &sim.bodies.list[1].state;
        if sim.time <= 3.0 {
            // Held: the pose is the smoothstep to the release heel.
            assert!(
                (s.angle - 0.1 * isph::waves::theory::smooth_ramp(sim.time / 1.5)).abs() < 1e-9
            );
            if sim.time > 2.0 {
                held_moment.push(sim.bodies.list[1].load.moment);
            }
        }
        roll.push((sim.time, s.angle));
    }
    // Static restoring moment of the held box over its last second: a wall-sided box heeled by θ
    // has GZ = sin θ (GM + BM tan²θ / 2) with BM = B²/(12 d) = 0.133 m, so
    // M = −ρ0 g (B d) GZ = −3.29 N m/m at 0.1 rad. Tolerance 20 %: the mean keeps what is left of
    // the heeling waves. Measured over 2.5–3.0 s, the mean was −3.36 … −4.04 N m/m across five
    // solver settings (AMG at 10⁻⁸, 10⁻¹⁰, 10⁻¹², Ruge–Stüben at 10⁻¹⁰, Jacobi at 10⁻¹⁰), so
    // half-second means scatter by ±10 % with the solve; over 2.0–3.0 s they were −3.53 … −3.78
    // (+7 … +15 %), with loads that took a corner's pieces at the corner; eq. 12.2b, which takes
    // each piece at its centre, removed 6–8 % of such an excess on a heeled rectangle
    // (docs/decisions/0038). The convex-corner Neumann rows once made this +1.0 N m/m
    // (docs/theory.md §6.3).
    let theta: Real = 0.1;
    let gz = theta.sin() * (0.0833 + 0.5 * (0.16 / 1.2) * theta.tan().powi(2));
    let hydrostatic = -RHO * G * 0.04 * gz;
    let mean = held_moment.iter().sum::<Real>() / held_moment.len() as Real;
    assert!(
        (mean - hydrostatic).abs() < 0.2 * hydrostatic.abs(),
        "held moment {mean} N m/m, hydrostatic {hydrostatic} N m/m"
    );
    // First swing to the other side after the release: its extreme and when it is reached.
    let (t_min, a_min) =
        roll.iter()
            .filter(|(t, _)| *t > 3.0)
            .fold(
                (0.0, Real::INFINITY),
                |m, &(t, a)| if a < m.1 { (t, a) } else { m },
            );
    (t_min, a_min)
}

#[test]
fn no_wall_row_of_a_box_extrapolates_from_its_neighbours() {
    // The lower corners of a surface-piercing box are convex: fluid round two faces, normal along
    // the diagonal. Their Neumann rows (eq. 6.4) weighted one fluid neighbour 3.5 times the
    // diagonal and two neighbours with the wrong sign, and drove the pressure spikes of floating
    // boxes (docs/theory.md §6.3). A wall row that is kept must be dominant: after row scaling
    // its off-diagonal weights sum to −1, and their magnitudes to at most 1/0.5 = 2 (the bound
    // MIN_NEUMANN_DOMINANCE). With the old bound of 0.1 the lower-left corner row summed to 4.2
    // here (7.7 on the light box of docs/theory.md §6.3), the largest other wall row to 1.1.
    let loaded = box_in_still_tank(
        r#"motion = { floating = { density = 500.0, free = ["heave"], release = { angle = 0.0, offset = [0.0, -0.007], time = 0.2 } } }"#,
    );
    // Lowered by 0.35 Δx over 0.1 s and held: the corners sit off the fluid lattice, as a
    // floating box's do (on the lattice the corner rows happen to be dominant).
    let sim = run_to(&loaded, 0.15);
    let matrix = sim.ppe_matrix();
    let mut worst: (Real, usize) = (0.0, 0);
    for w in sim.particles.walls() {
        let (cols, vals) = matrix.row(w);
        let spread: Real = cols
            .iter()
            .zip(vals)
            .filter(|&(&j, _)| j as usize != w)
            .map(|(_, v)| v.abs())
            .sum();
        if spread > worst.0 {
            worst = (spread, w);
        }
    }
    let r = sim.particles.position_star[worst.1];
    assert!(
        worst.0 <= 2.0 + 1e-9,
        "wall row {} at ({:.3}, {:.3}) m sums |off-diagonal| to {}",
        worst.1,
        r[0],
        r[1],
        worst.0
    );
}

#[test]
fn a_thin_deck_over_the_water_is_dry_on_its_top_face() {
    // A deck 2 Δx thick with its soffit on the still water: the top fluid row is 2 Δx below the
    // top face's wall row, within the kernel support (2h = 2.4 Δx) but behind that row. The top
    // face must stay dry (P = 0, no Neumann row built through the plate; docs/theory.md §12.1).
    let loaded = parse(
        &still_tank(
            r#"
[[structure]]
name = "deck"
rectangle = { min = [0.4, 0.4], max = [0.8, 0.44] }
"#,
        ),
        Path::new("deck.toml"),
    );
    let sim = run_to(&loaded, 0.02);
    let p = &sim.particles;
    let mut top = 0;
    for i in p.walls() {
        if p.body[i] == 1 && p.normal[i][1] > 0.9 {
            top += 1;
            assert_eq!(p.pressure[i], 0.0, "top-face wall at {:?}", p.position[i]);
        }
    }
    assert!(top >= 18, "{top} top-face wall particles");
}

#[test]
fn solitary_wave_keeps_its_celerity() {
    // The shipped case at Δx = 0.03 m, gauges at 2 and 5 m.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../validation/solitary_wave_wall/case.toml");
    let mut loaded = case::load(&path).unwrap_or_else(|e| panic!("{e}"));
    loaded.case.particles.spacing = 0.03;
    let (mut sim, resolved) = loaded.case.simulation().unwrap();
    let names: Vec<&str> = resolved
        .scene
        .probes
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    let (i2, i5) = (
        names.iter().position(|n| *n == "g2").unwrap(),
        names.iter().position(|n| *n == "g5").unwrap(),
    );
    let rows = gauge_series(&mut sim, &resolved.scene.probes, 4.4, 0.0);
    let peak = |k: usize| {
        rows.iter()
            .map(|r| (r.0, r.1[k]))
            .fold(
                (0.0, Real::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            )
    };
    let ((t2, e2), (t5, _)) = (peak(i2), peak(i5));
    let (h, height) = (0.3, 0.09);
    let celerity = 3.0 / (t5 - t2);
    let theory = (G * (h + height)).sqrt();
    // Tolerance 5 %: the Rayleigh–Boussinesq celerity √(g(h + H)) at H/h = 0.3, and the 0.01 s
    // sampling of the peaks (0.3 % of the 1.5 s travel).
    assert!(
        (celerity - theory).abs() < 0.05 * theory,
        "celerity {celerity} m/s, theory {theory} m/s"
    );
    // Amplitude at 2 m: within −20 % of the target at this resolution (H/Δx = 3).
    let amplitude = e2 - h;
    assert!(
        amplitude > 0.8 * height && amplitude < 1.05 * height,
        "amplitude {amplitude} m at x = 2 m, target {height} m"
    );
}

#[test]
fn a_shaken_tank_moves_its_water_by_its_wall_force() {
    // Sloshing tank (1.2 m × 0.4 m of water, first mode T1 = 1.40 s) shaken with 2 cm amplitude
    // at a 4 s period, ramped over half a period.
    let loaded = parse(
        &still_tank(
            r#"
[tank_motion]
motion = { sinusoidal = { amplitude = [0.02, 0.0], period = 4.0, ramp_periods = 0.5 } }
"#,
        ),
        Path::new("slosh.toml"),
    );
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let mut rows = Vec::new();
    while sim.time < 2.1 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let p = &sim.particles;
        let mean_u = p.fluid().map(|i| p.velocity[i][0]).sum::<Real>() / p.fluid().len() as Real;
        rows.push((sim.time, mean_u, sim.bodies.list[0].load.force[0]));
    }
    let tank = &sim.bodies.list[0];
    let omega = 2.0 * std::f64::consts::PI / 4.0;
    let t = sim.time;
    // Past the ramp the motion is X = a sin ωt exactly, U = aω cos ωt (central differences).
    assert!((tank.state.offset[0] - 0.02 * (omega * t).sin()).abs() < 1e-12);
    assert!((tank.state.velocity[0] - 0.02 * omega * (omega * t).cos()).abs() < 1e-6);
    // Momentum of the water: M d<u>/dt = −F_x (F_x the water's force on the tank), at
    // t = 1.6 s where |F_x| is largest (about 68 N/m), from a central difference over ±0.1 s.
    // Tolerance 10 %: the load is the pressure only (no viscous stress) and the kinematic wall
    // condition also exchanges momentum.
    let at = |t: Real| {
        rows.iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .unwrap()
    };
    let (before, mid, after) = (at(1.5), at(1.6), at(1.7));
    let mass = RHO * 1.2 * 0.4;
    let rate = mass * (after.1 - before.1) / (after.0 - before.0);
    assert!(
        (rate + mid.2).abs() < 0.1 * mid.2.abs(),
        "M d<u>/dt = {rate} N/m, −F_x = {} N/m",
        -mid.2
    );
    // No fluid particle is behind the moving walls.
    let p = &sim.particles;
    let x_wall = tank.state.offset[0];
    assert!(p
        .fluid()
        .all(|i| p.position[i][0] > x_wall && p.position[i][0] < 1.2 + x_wall));
}

#[test]
fn a_thin_plate_does_not_leak() {
    // A dam break (0.4 m × 0.4 m column) against a plate two spacings thick standing on the
    // floor (x = 0.6–0.64 m, 0.16 m high) and a box with sharp corners further on: water goes
    // over them, never through them.
    let text = r#"
dimension = 2
end_time = 1.0
[particles]
spacing = 0.02
[tank]
min = [0.0, 0.0]
max = [1.6, 0.8]
[[fluid_region]]
min = [0.0, 0.0]
max = [0.4, 0.4]
[[structure]]
name = "plate"
rectangle = { min = [0.6, 0.0], max = [0.64, 0.16] }
[[structure]]
name = "block"
rectangle = { min = [1.0, 0.1], max = [1.2, 0.2] }
[output]
vtk = false
"#;
    let loaded = parse(text, Path::new("plate.toml"));
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let mut over = 0;
    while sim.time < 1.0 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let p = &sim.particles;
        for i in p.fluid() {
            let r = p.position[i];
            assert!(
                !(r[0] > 0.6 && r[0] < 0.64 && r[1] < 0.16),
                "fluid particle inside the plate at {r:?}, t = {}",
                sim.time
            );
            assert!(
                !(r[0] > 1.0 && r[0] < 1.2 && r[1] > 0.1 && r[1] < 0.2),
                "fluid particle inside the block at {r:?}, t = {}",
                sim.time
            );
        }
        over = p.fluid().filter(|&i| p.position[i][0] > 0.64).count();
    }
    // The water did reach the far side (over the plate), so the check above was exercised.
    assert!(over > 100, "only {over} particles went over the plate");
}
