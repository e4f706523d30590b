//! Long runs, ignored by default (`cargo test --release -- --ignored`): the measured figures are
//! printed and recorded in docs/theory.md §10 and validation/hydrostatic_tank/README.md.

use isph::math::Real;
use isph::probes::Probe;
use isph::simulation::Simulation;
use isph_cli::case;
use std::path::Path;

/// Statistics of the fluid particle distribution.
struct Distribution {
    /// Smallest fluid–fluid distance / Δx.
    min_pair: Real,
    /// Largest distance from an interior fluid particle to its nearest fluid neighbour / Δx.
    max_nearest: Real,
}

fn distribution(sim: &Simulation<2>) -> Distribution {
    let p = &sim.particles;
    let dx = sim.params.spacing;
    let fluid = p.fluid();
    let (mut min_pair, mut max_nearest): (Real, Real) = (Real::INFINITY, 0.0);
    for i in fluid.clone() {
        let row = sim.neighbors.row(i);
        let mut nearest = Real::INFINITY;
        for (j, g) in row.iter() {
            if fluid.contains(&j) {
                nearest = nearest.min(g.r2().sqrt());
            }
        }
        min_pair = min_pair.min(nearest / dx);
        if !p.free_surface[i] {
            max_nearest = max_nearest.max(nearest / dx);
        }
    }
    Distribution {
        min_pair,
        max_nearest,
    }
}

/// RMS of `x` minus its centred moving average over `window` samples.
fn noise(x: &[Real], window: usize) -> Real {
    let half = window / 2;
    let n = x.len();
    let mut sum = 0.0;
    let mut count = 0;
    for k in half..n.saturating_sub(half) {
        let mean = x[k - half..=k + half].iter().sum::<Real>() / (2 * half + 1) as Real;
        sum += (x[k] - mean).powi(2);
        count += 1;
    }
    (sum / count.max(1) as Real).sqrt()
}

/// Still water with the default (hybrid) settings for 60 s of physical time (issue 3 §5):
/// the particle distribution stays regular and the pressure noise does not grow.
#[test]
#[ignore = "60 s of physical time: about 10 minutes on 2 cores"]
fn still_water_stays_regular_for_sixty_seconds() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/hydrostatic_tank_2d.toml");
    let mut loaded = case::load(&path).unwrap_or_else(|e| panic!("{e}"));
    loaded.case.particles.spacing = 0.02; // H/Δx = 25, 1250 fluid particles.
    let (mut sim, _) = loaded.case.simulation().unwrap();
    let scale = 1000.0 * 9.81 * 0.5;
    let bed = Probe::WallPressure {
        position: isph::math::Vector::<2>::new(0.5, 0.0),
        size: 0.0,
    };
    let sample = 0.01; // [s] between bed-pressure samples
    let mut bed_series = Vec::new();
    let mut kinetic = Vec::new();
    let mut next = 0.0;
    let mut worst_min_pair: Real = Real::INFINITY;
    let mut worst_max_nearest: Real = 0.0;
    while sim.time < 60.0 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        if sim.time >= next {
            next += sample;
            bed_series.push(bed.sample(&sim));
            kinetic.push(sim.energies().0);
            if bed_series.len() % 500 == 0 {
                let d = distribution(&sim);
                worst_min_pair = worst_min_pair.min(d.min_pair);
                worst_max_nearest = worst_max_nearest.max(d.max_nearest);
                println!(
                    "t = {:5.1} s  bed P/ρgH = {:.5}  KE = {:.3e} J/m  min pair {:.3} Δx  max nearest {:.3} Δx",
                    sim.time,
                    bed_series.last().unwrap() / scale,
                    kinetic.last().unwrap(),
                    d.min_pair,
                    d.max_nearest
                );
            }
        }
    }
    let per_10s = (10.0 / sample) as usize;
    let window = (0.1 / sample) as usize + 1;
    let first = noise(&bed_series[per_10s..2 * per_10s], window) / scale;
    let last = noise(&bed_series[bed_series.len() - per_10s..], window) / scale;
    let ke_first = kinetic[per_10s..2 * per_10s].iter().sum::<Real>() / per_10s as Real;
    let ke_last = kinetic[kinetic.len() - per_10s..].iter().sum::<Real>() / per_10s as Real;
    let bed_last = bed_series[bed_series.len() - per_10s..]
        .iter()
        .sum::<Real>()
        / per_10s as Real
        / scale;
    println!(
        "pressure noise / ρgH: 10–20 s {first:.2e}, 50–60 s {last:.2e}; mean KE 10–20 s {ke_first:.3e}, 50–60 s {ke_last:.3e} J/m; bed P 50–60 s {bed_last:.5} ρgH; min pair {worst_min_pair:.3} Δx, max nearest {worst_max_nearest:.3} Δx"
    );
    // Regular: no pair closer than 0.5 Δx (clumping; the lattice has 1 Δx) and no interior
    // particle without a neighbour within 1.5 Δx (a void).
    assert!(worst_min_pair > 0.5, "clumping: {worst_min_pair} Δx");
    assert!(worst_max_nearest < 1.5, "void: {worst_max_nearest} Δx");
    // Not growing: the noise and the kinetic energy of the last 10 s stay within twice those of
    // 10–20 s (a factor 2 allows for the slow sloshing beat of the start-up transient).
    assert!(
        last <= 2.0 * first.max(1e-6),
        "noise grew from {first} to {last}"
    );
    assert!(
        ke_last <= 2.0 * ke_first.max(1e-9),
        "KE grew from {ke_first} to {ke_last}"
    );
    // And the pressure stays hydrostatic (2 %: the Δx/2 offset that P = 0 at the surface
    // particles' centres would leave at this spacing; eq. 6.3b puts it on the surface).
    assert!((bed_last - 1.0).abs() < 0.02, "bed pressure {bed_last} ρgH");
}
