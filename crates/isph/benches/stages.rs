//! Criterion benchmarks of the stages of a step, by stage and size, on the peer dam break
//! (`cases/dam_break_peer_2d.toml`: a 1 m × 2 m water column against the left wall of a
//! 4 m × 4 m tank, with the case defaults of `isph-cli`), at about 10 k and 100 k particles, and
//! 1 M with `ISPH_BENCH_1M=1`.
//!
//! ```text
//! cargo bench -p isph --bench stages              # everything, 10 k and 100 k (a few minutes)
//! cargo bench -p isph --bench stages -- 10k       # one size
//! cargo bench -p isph --bench stages -- ppe/      # one group
//! ISPH_BENCH_1M=1 cargo bench -p isph --bench stages -- 1M
//! ```
//!
//! Each case is built when its first benchmark runs (so a filtered run builds only what it
//! needs): `WARM_UP_STEPS` steps from rest, then one more step whose PPE system is rebuilt from
//! the library's public building blocks, as `Simulation::step` builds it: the pairs of that step
//! (found at `r^n`) evaluated at its `r*`, its summation density and free-surface flags, the
//! source from `u*`, and the pressure before the step as the warm start of the solve. The
//! stage benchmarks then run on that state; `step` (last, since it moves the state on) times
//! whole steps.
//!
//! Throughput is counted in particles of every kind (fluid, wall, dummy: every stage runs over
//! all of them or over the fluid only). Benchmarks run on the main thread like `isph run`, so
//! every parallel call is injected into rayon's global pool from outside; `ppe/solve_in_pool` and
//! `step_in_pool` time the same work inside `ThreadPool::install` (a pool of as many threads),
//! where nothing is injected (see also tests/no_alloc.rs).

#[path = "../tests/common/dam_break.rs"]
mod common;

use common::RHO0;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use isph::math::{Real, Vector};
use isph::neighbors::NeighborList;
use isph::particles::lattice::{build, Geometry};
use isph::particles::Particles;
use isph::pressure::amg::{AmgPreconditioner, Coarsening};
use isph::pressure::assemble::{Assembly, AssemblyParams};
use isph::pressure::solve::{Preconditioner, SolveError, Solver};
use isph::simulation::{OperatorDensity, Params, Simulation, StepReport};
use isph::sph::operators::{self, Correction, DensityField, Gradient};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Steps from rest before the benchmarked state (the first solves start from `P = 0`).
const WARM_UP_STEPS: usize = 5;

/// The sizes to run: label and target number of particles (all kinds).
fn sizes() -> Vec<(&'static str, usize)> {
    let mut sizes = vec![("10k", 10_000), ("100k", 100_000)];
    if std::env::var("ISPH_BENCH_1M").is_ok_and(|v| v == "1") {
        sizes.push(("1M", 1_000_000));
    }
    sizes
}

/// Particle spacing [m] that gives about `target` particles in the peer dam break: with
/// `k = 1/Δx` cells per metre the column holds `2k²` fluid particles and the tank's wall layer
/// and three dummy layers (bottom and both sides, 4 m each, with the bottom corners) `48k + 32`.
fn spacing_for(target: usize) -> Real {
    let k = (-48.0 + (48.0 * 48.0 + 8.0 * (target as Real - 32.0)).sqrt()) / 4.0;
    1.0 / k.round()
}

/// Geometry and parameters of the peer dam break (`cases/dam_break_peer_2d.toml`: a 1 m × 2 m
/// column in a 4 m × 4 m tank) at spacing `dx`, fluid re-ordered every 50 steps (the CLI default).
fn dam_break(dx: Real) -> (Geometry<2>, Params<2>) {
    common::dam_break([4.0, 4.0], [1.0, 2.0], dx, 50, Preconditioner::Jacobi)
}

/// The operator density of the method (`ρ0` by default).
fn operator_density<'a>(params: &Params<2>, predicted: &'a [Real]) -> DensityField<'a> {
    match params.method.density {
        OperatorDensity::Rest => DensityField::Rest(params.rest_density),
        OperatorDensity::Predicted => DensityField::Predicted(predicted),
    }
}

/// A warmed-up dam break and the inputs and outputs of its stages.
struct Case {
    sim: Simulation<2>,
    /// The last step's pairs with their geometry at its `r*`.
    list: NeighborList<2>,
    /// The last step's report.
    report: StepReport,
    /// Pressure before the last step: the warm start of its solve [Pa].
    warm_start: Vec<Real>,
    /// PPE source of the last step [s⁻²].
    source: Vec<Real>,
    assembly: Assembly,
    solver: Solver,
    /// Eddy viscosity `ν_t` of every particle (zero outside the fluid) [m² s⁻¹].
    eddy: Vec<Real>,
    /// Output buffers of the operators.
    reals: Vec<Real>,
    vectors: Vec<Vector<2>>,
    flags: Vec<bool>,
}

impl Case {
    fn new(label: &str, params: Params<2>, particles: Particles<2>) -> Self {
        let start = Instant::now();
        let mut sim = Simulation::new(params, particles);
        for _ in 0..WARM_UP_STEPS {
            sim.step()
                .unwrap_or_else(|e| panic!("{label}: warm-up step: {e}"));
        }
        let warm_start = sim.particles.pressure.clone();
        let report = sim
            .step()
            .unwrap_or_else(|e| panic!("{label}: warm-up step: {e}"));
        assert_eq!(
            report.n_removed, 0,
            "{label}: particles left during warm-up"
        );
        let n = sim.particles.len();
        let mut list = sim.neighbors.clone();
        list.evaluate(&sim.kernel, &sim.particles.position_star);
        let (p, params) = (&sim.particles, &sim.params);
        let mut div = vec![0.0; n];
        operators::divergence(
            &list,
            p.mass,
            operator_density(params, &p.density),
            &p.velocity_star,
            0..n,
            &mut div,
        );
        let mut source = div.clone();
        params
            .method
            .source
            .evaluate(report.dt, time_unit(params), RHO0, &p.density, &mut source);
        let mut eddy = vec![0.0; n];
        let fluid = p.fluid();
        params.method.turbulence.eddy_viscosity(
            &list,
            &p.velocity,
            params.spacing,
            Correction::new(params.method.moment_guard, params.smoothing_length),
            fluid.clone(),
            &mut eddy[fluid],
        );
        let mut case = Case {
            eddy,
            list,
            report,
            warm_start,
            source,
            assembly: Assembly::default(),
            solver: Solver::new(),
            reals: vec![0.0; n],
            vectors: vec![Vector::<2>::zeros(); n],
            flags: vec![false; n],
            sim,
        };
        case.assemble();
        let mut x = case.warm_start.clone();
        let solved = case.solver.solve(
            std::mem::take(&mut case.assembly.matrix),
            &case.assembly.rhs,
            &mut x,
            &case.sim.params.solver,
        );
        case.assembly.matrix = solved.matrix;
        let outcome = match solved.outcome {
            Ok(info) => format!("{} iterations, converged", info.iterations),
            Err(e) => e.to_string(),
        };
        eprintln!(
            "{label}: {n} particles ({} fluid), Δx = {:.3e} m, built and warmed up in {:.1} s; \
             PPE of step {} rebuilt: {outcome} (the step's own solve: {} iterations, {}), \
             Δt = {:.2e} s",
            case.sim.particles.fluid().len(),
            case.sim.params.spacing,
            start.elapsed().as_secs_f64(),
            case.sim.steps,
            case.report.ppe_iterations,
            if case.report.ppe_converged {
                "converged"
            } else {
                "not converged"
            },
            case.report.dt,
        );
        case
    }

    fn n(&self) -> usize {
        self.sim.particles.len()
    }

    fn correction(&self) -> Correction {
        Correction::new(
            self.sim.params.method.moment_guard,
            self.sim.params.smoothing_length,
        )
    }

    /// S5 on the last step's state.
    fn assemble(&mut self) {
        let (sim, params) = (&self.sim, &self.sim.params);
        let assembly_params = AssemblyParams {
            rest_density: params.rest_density,
            gravity: params.gravity,
            wall: params.method.wall,
            extrapolation: params.method.wall_extrapolation,
            correction: self.correction(),
            surface: params.method.surface_pressure,
            spacing: params.spacing,
        };
        self.assembly
            .keep_last_pressure(params.method.surface_pressure, &sim.particles.pressure);
        self.assembly.assemble(
            &assembly_params,
            &sim.kernel,
            &self.list,
            &sim.particles,
            operator_density(params, &sim.particles.density),
            &self.source,
        );
    }

    /// S6 from the last step's warm start; returns the iterations.
    fn solve(&mut self) -> usize {
        self.reals.copy_from_slice(&self.warm_start);
        let solved = self.solver.solve(
            std::mem::take(&mut self.assembly.matrix),
            &self.assembly.rhs,
            &mut self.reals,
            &self.sim.params.solver,
        );
        self.assembly.matrix = solved.matrix;
        // As the step with `FailurePolicy::Warn`: a solve that stops short is timed as it is.
        match solved.outcome {
            Ok(info) => info.iterations,
            Err(
                SolveError::NotConverged { iterations, .. }
                | SolveError::Breakdown { iterations, .. },
            ) => iterations,
            Err(e) => panic!("PPE solve: {e}"),
        }
    }
}

/// A case, built on first use.
struct LazyCase {
    label: &'static str,
    n: usize,
    params: Params<2>,
    particles: Option<Particles<2>>,
    case: Option<Case>,
}

impl LazyCase {
    fn new(label: &'static str, target: usize) -> Self {
        let (geometry, params) = dam_break(spacing_for(target));
        let particles = build(&geometry, RHO0);
        Self {
            label,
            n: particles.len(),
            params,
            particles: Some(particles),
            case: None,
        }
    }

    fn get(&mut self) -> &mut Case {
        let (label, params, particles) = (self.label, &self.params, &mut self.particles);
        self.case.get_or_insert_with(|| {
            let particles = particles.take().expect("particles not yet used");
            Case::new(label, params.clone(), particles)
        })
    }
}

/// One group `name` with a benchmark per size, each running `routine` on its case.
fn stage(
    c: &mut Criterion,
    name: &str,
    cases: &mut [LazyCase],
    mut routine: impl FnMut(&mut criterion::Bencher<'_>, &mut Case),
) {
    let mut group = c.benchmark_group(name);
    for lazy in cases.iter_mut() {
        group.throughput(Throughput::Elements(lazy.n as u64));
        group.bench_function(BenchmarkId::from_parameter(lazy.label), |b| {
            routine(b, lazy.get())
        });
    }
    group.finish();
}

fn stages(c: &mut Criterion) {
    let mut cases: Vec<LazyCase> = sizes()
        .into_iter()
        .map(|(label, target)| LazyCase::new(label, target))
        .collect();
    let cases = &mut cases[..];
    // For the `*_in_pool` benchmarks: as many threads as the global pool.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads())
        .build()
        .expect("rayon pool");

    stage(c, "neighbors/update", cases, |b, case| {
        // The search at r^n (cell grid, counts, CSR rows with their geometry).
        let mut list = case.sim.neighbors.clone();
        let (kernel, position) = (&case.sim.kernel, &case.sim.particles.position);
        let radius = list.radius();
        b.iter(|| list.build(kernel, black_box(position), radius));
    });
    stage(c, "neighbors/evaluate", cases, |b, case| {
        // Pair geometry of the cached pairs at r* (S3).
        let mut list = case.list.clone();
        let (kernel, position) = (&case.sim.kernel, &case.sim.particles.position_star);
        b.iter(|| list.evaluate(kernel, black_box(position)));
    });
    stage(c, "operators/density_summation", cases, |b, case| {
        let n = case.n();
        let (list, kernel, mass) = (&case.list, &case.sim.kernel, case.sim.particles.mass);
        let out = &mut case.reals;
        b.iter(|| operators::density_summation(list, kernel, mass, 0..n, black_box(out)));
    });
    stage(c, "operators/divergence", cases, |b, case| {
        let n = case.n();
        let (list, p, params) = (&case.list, &case.sim.particles, &case.sim.params);
        let density = operator_density(params, &p.density);
        let out = &mut case.reals;
        b.iter(|| operators::divergence(list, p.mass, density, &p.velocity_star, 0..n, out));
    });
    stage(c, "turbulence/eddy_viscosity", cases, |b, case| {
        // SPS eddy viscosity of S2 (the default closure) over the fluid rows.
        let correction = case.correction();
        let (list, p, params) = (&case.list, &case.sim.particles, &case.sim.params);
        let fluid = p.fluid();
        let out = &mut case.reals[fluid.clone()];
        b.iter(|| {
            params.method.turbulence.eddy_viscosity(
                list,
                &p.velocity,
                params.spacing,
                correction,
                fluid.clone(),
                out,
            )
        });
    });
    stage(c, "operators/viscous", cases, |b, case| {
        // S2's viscous term with `ν0 + ν_t` over the fluid rows.
        let (list, kernel, p, params) = (
            &case.list,
            &case.sim.kernel,
            &case.sim.particles,
            &case.sim.params,
        );
        let fluid = p.fluid();
        let density = operator_density(params, &p.density);
        let (nu0, eddy) = (params.viscosity, &case.eddy);
        let out = &mut case.vectors[..fluid.len()];
        b.iter(|| {
            operators::viscous(
                list,
                kernel,
                p.mass,
                density,
                |i| nu0 + eddy[i],
                &p.velocity,
                fluid.clone(),
                out,
            )
        });
    });
    stage(c, "operators/corrected_gradient", cases, |b, case| {
        // The Ma (2008) pressure gradient of S7 over the fluid rows.
        let correction = case.correction();
        let (list, p, params) = (&case.list, &case.sim.particles, &case.sim.params);
        let fluid = p.fluid();
        let density = operator_density(params, &p.density);
        let out = &mut case.vectors[..fluid.len()];
        b.iter(|| {
            operators::gradient(
                Gradient::CorrectedMa2008,
                correction,
                list,
                &p.pressure,
                p.mass,
                density,
                fluid.clone(),
                out,
            )
        });
    });
    stage(c, "free_surface/detect", cases, |b, case| {
        // As S3: the wall rows, then the fluid rows.
        let (list, kernel, p, params) = (
            &case.list,
            &case.sim.kernel,
            &case.sim.particles,
            &case.sim.params,
        );
        let flags = &mut case.flags;
        b.iter(|| {
            for rows in [p.walls(), p.fluid()] {
                isph::fluid::free_surface::detect(
                    &params.method.free_surface,
                    list,
                    kernel,
                    params.rest_density,
                    &p.density,
                    rows.clone(),
                    &mut flags[rows],
                );
            }
        });
    });
    stage(c, "ppe/source", cases, |b, case| {
        // S4: ∇·u* and the mixed source.
        let n = case.n();
        let (list, p, params, dt) = (
            &case.list,
            &case.sim.particles,
            &case.sim.params,
            case.report.dt,
        );
        let density = operator_density(params, &p.density);
        let div = &mut case.reals;
        b.iter(|| {
            operators::divergence(list, p.mass, density, &p.velocity_star, 0..n, div);
            params.method.source.evaluate(
                dt,
                time_unit(params),
                params.rest_density,
                &p.density,
                div,
            );
        });
    });
    stage(c, "ppe/assemble", cases, |b, case| {
        b.iter(|| case.assemble())
    });
    stage(c, "ppe/solve", cases, |b, case| {
        // Includes copying the warm start into x (under 1 % of a solve).
        b.iter(|| case.solve())
    });
    stage(c, "ppe/amg_setup", cases, |b, case| {
        // A full setup of our smoothed-aggregation hierarchy (rebuild interval 1: every
        // `prepare` after the first builds anew), which the step amortises over
        // `rebuild_interval` solves (theory.md §6.5).
        let mut amg = AmgPreconditioner::default();
        let a = &mut case.assembly.matrix;
        let mut work = vec![0.0; a.n_rows()];
        b.iter(|| {
            let prepared = amg
                .prepare(
                    std::mem::take(a),
                    1,
                    Coarsening::SmoothedAggregation,
                    &mut work,
                )
                .map_err(|(_, message)| message)
                .expect("AMG setup");
            *a = prepared.into_matrix();
        })
    });
    stage(c, "ppe/solve_in_pool", cases, |b, case| {
        // The same solve inside `ThreadPool::install`: no job injection per parallel call.
        b.iter_custom(|iters| {
            pool.install(|| {
                let start = Instant::now();
                for _ in 0..iters {
                    black_box(case.solve());
                }
                start.elapsed()
            })
        });
    });
    stage(c, "step", cases, |b, case| {
        b.iter(|| case.sim.step().expect("step"))
    });
    stage(c, "step_in_pool", cases, |b, case| {
        let sim = &mut case.sim;
        b.iter_custom(|iters| {
            pool.install(|| {
                let start = Instant::now();
                for _ in 0..iters {
                    black_box(sim.step().expect("step"));
                }
                start.elapsed()
            })
        });
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = stages
}
criterion_main!(benches);

/// The time units of the relaxed sources.
fn time_unit(params: &Params<2>) -> isph::pressure::source::TimeUnits {
    isph::pressure::source::TimeUnits::new(
        params.smoothing_length,
        params.time_step.velocity_scale,
        params.gravity.norm(),
    )
}
