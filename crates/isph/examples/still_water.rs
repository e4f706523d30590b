//! Still water in a tank through the library API: builds the particles, steps to 1 s and prints
//! the bed pressure against ρ0 g H. Run with `cargo run --release --example still_water`.

use isph::free_surface::FreeSurface;
use isph::math::Vector;
use isph::operators::Gradient;
use isph::pressure::assemble::WallCondition;
use isph::pressure::solve::SolverParams;
use isph::pressure::source::Source;
use isph::shifting::Shifting;
use isph::setup::{build, Aabb, FluidBlock, Geometry};
use isph::simulation::{FailurePolicy, Method, OperatorDensity, Params, Simulation};
use isph::time_step::TimeStepParams;

fn main() {
    let (dx, depth, width) = (0.02, 0.6, 1.0);
    let h = 1.2 * dx;
    let tank = Aabb { min: Vector::<2>::new(0.0, 0.0), max: Vector::<2>::new(width, 1.0) };
    let geometry = Geometry {
        spacing: dx,
        tank,
        dummy_layers: (2.0 * h / dx).ceil() as usize,
        fluid: vec![FluidBlock {
            region: Aabb { min: tank.min, max: Vector::<2>::new(width, depth) },
            velocity: Vector::<2>::zeros(),
        }],
    };
    let wall = match std::env::args().nth(1).as_deref() {
        Some("laplacian_row") => WallCondition::LaplacianRow,
        Some("extrapolation") => WallCondition::Extrapolation,
        _ => WallCondition::NeumannGradient,
    };
    let params = Params {
        rest_density: 1000.0,
        viscosity: 1e-6,
        gravity: Vector::<2>::new(0.0, -9.81),
        spacing: dx,
        smoothing_length: h,
        method: Method {
            source: Source::Mixed { alpha: std::env::var("ALPHA").ok().and_then(|a| a.parse().ok()).unwrap_or(0.05) },
            gradient: Gradient::CorrectedMa2008,
            moment_guard: 1e-2,
            free_surface: FreeSurface::default(),
            wall,
            density: OperatorDensity::Rest,
            turbulence: isph::turbulence::Turbulence::default(),
            shifting: match std::env::var("LIND_A").ok().and_then(|a| a.parse().ok()) { Some(a) => Shifting::Lind2012 { a, r: 0.2, n: 4, div_r_threshold: 1.5, max_shift: 0.2 }, None => Shifting::default() },
        },
        solver: SolverParams { rel_tol: 1e-7, abs_tol: 1e-12, max_iters: 2000 },
        on_solver_failure: FailurePolicy::Warn,
        time_step: TimeStepParams { cfl: 0.1, viscous: 0.125, force: 0.25, dt_max: 1e-3, velocity_scale: (9.81f64 * depth).sqrt() },
        reorder_interval: 50,
        domain: Aabb { min: Vector::<2>::new(-0.1, -0.1), max: Vector::<2>::new(width + 0.1, 2.0) },
    };
    let mut sim = Simulation::new(params, build(&geometry, 1000.0));
    let end: f64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    while sim.time < end {
        let report = sim.step().expect("step failed");
        if std::env::var("ISPH_STEPS").is_ok() && sim.steps < 120 {
            let p = &sim.particles;
            let f = p.fluid();
            let i = f.clone().max_by(|&a, &b| p.velocity[a].norm().partial_cmp(&p.velocity[b].norm()).unwrap()).unwrap();
            println!("step {} shift {:.2e} corr {} maxu {:.2e} at {:?} fs {} it {}", sim.steps, report.max_shift, report.n_wall_corrections, p.velocity[i].norm(), p.position[i].as_slice(), p.free_surface[i], report.ppe_iterations);
        }
        if sim.steps % 100 == 0 {
            let p = &sim.particles;
            let bed = p.walls().filter(|&w| p.position[w][1] < 0.0 && (p.position[w][0] - 0.5).abs() < dx).map(|w| p.pressure[w]).next().unwrap_or(f64::NAN);
            let (ke, _) = sim.energies();
            if std::env::var("ISPH_DEBUG").is_ok() {
                let f = p.fluid();
                let i = f.clone().max_by(|&a, &b| p.velocity[a].norm().partial_cmp(&p.velocity[b].norm()).unwrap()).unwrap();
                println!("  max |u| {:.3e} at {:?} surface {}", p.velocity[i].norm(), p.position[i].as_slice(), p.free_surface[i]);
            }
            println!(
                "t {:.3} dt {:.2e} it {} res {:.1e} surf {} bed/ρgH {:.4} KE {:.3e} maxdiv {:.2e} drho {:.2e}",
                sim.time, report.dt, report.ppe_iterations, report.ppe_residual, report.n_free_surface,
                bed / (1000.0 * 9.81 * depth), ke, report.max_divergence, report.max_density_error
            );
        }
    }
}
