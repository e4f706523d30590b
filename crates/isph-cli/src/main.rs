//! `isph`: run, check and inspect ISPH cases from the command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use isph_cli::case::{self, LoadedCase};
use isph_cli::run::{run_until, Interrupted, Progress, RunOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// isph: hybrid-stabilized incompressible SPH for free-surface water flows.
///
/// With no command, runs the embedded default case (the 2D Martin & Moyce dam break).
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS).
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Refuse `run` and `check` of a case whose estimated memory exceeds this many GiB
    /// (default: the memory available on the machine).
    #[arg(long, global = true, value_name = "GIB")]
    max_memory: Option<f64>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a case (the embedded default case when CASE is omitted).
    Run {
        /// Case file (TOML).
        case: Option<PathBuf>,
        /// Output folder [default: out/<case name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Continue a run from a checkpoint: an output folder (its newest checkpoint), a
        /// checkpoint folder, or a checkpoint file. The outputs continue in the checkpoint's
        /// output folder; give the same case file (only end_time, output_interval, [output],
        /// [time] and [solver] may differ).
        #[arg(long, value_name = "PATH")]
        restart: Option<PathBuf>,
        /// Clear the files of an earlier run in the output folder first (a folder holding one
        /// is refused otherwise).
        #[arg(long, conflicts_with = "restart")]
        overwrite: bool,
    },
    /// Time the steps of a case (default: the peer dam break, cases/dam_break_peer_2d.toml) and
    /// print particle-steps per second, the share of time per stage, PPE iterations per step,
    /// peak memory per particle and the machine's memory bandwidth, then one JSON line.
    Bench {
        /// Case file (TOML).
        case: Option<PathBuf>,
        /// Rescale the spacing so that the fluid regions hold about N particles.
        #[arg(long)]
        particles: Option<usize>,
        /// Time K steps after 3 untimed warm-up steps (default: every step to the case's end
        /// time).
        #[arg(long)]
        steps: Option<usize>,
        /// Override the case's PPE preconditioner: `jacobi`, `amg:K` (our smoothed-aggregation
        /// AMG rebuilt every K solves) or `amg-rs:K` (algebra_linear's Ruge–Stüben AMG).
        #[arg(long)]
        preconditioner: Option<String>,
    },
    /// Validate a case and print what it would run, without running it.
    Check {
        /// Case file (TOML).
        case: PathBuf,
    },
    /// Run the validation cases against their reference data and report a table of metrics.
    ///
    /// Each case writes its run outputs, plots and metrics.csv into <out>/<name>/, and the table
    /// goes to <out>/summary.md; its case file, reference data and gates (tolerances with their
    /// reasons) are in validation/<name>/. The exit status is 0 even when a metric fails (it is
    /// a report).
    Validate {
        /// Cases to run (default: all; with --ablation: hydrostatic_tank, buchner_2002).
        #[arg(value_parser = clap::builder::PossibleValuesParser::new(
            isph_cli::validate::cases::CaseId::ALL.map(isph_cli::validate::cases::CaseId::name)
        ))]
        names: Vec<String>,
        /// Output folder.
        #[arg(long, default_value = "out/validate")]
        out: PathBuf,
        /// Coarse resolutions (minutes in total) instead of the full ones.
        #[arg(long)]
        quick: bool,
        /// Run the stabilisation ablation instead and write its tables to docs/validation.md
        /// (with --quick: to <out>/validation.md, so a smoke test never replaces the measured file).
        #[arg(long)]
        ablation: bool,
        /// Run the convergence study instead (Buchner P1 and Lobovsky S1–S4 at C_CFL = 0.4, 0.2,
        /// 0.1, 0.05 and at three spacings, both sources) and write its tables to
        /// docs/convergence.md (with --quick: to <out>/convergence.md).
        #[arg(long, conflicts_with = "ablation")]
        convergence: bool,
    },
}

fn load(path: Option<&Path>) -> Result<LoadedCase> {
    Ok(match path {
        Some(p) => case::load(p)?,
        None => case::parse(
            case::DEFAULT_CASE,
            Path::new("<embedded default case: cases/dam_break_2d.toml>"),
            "dam_break_2d",
        )?,
    })
}

fn run_validate(
    names: &[String],
    out: PathBuf,
    quick: bool,
    ablation: bool,
    convergence: bool,
) -> Result<()> {
    use isph_cli::validate::{self, cases::CaseId};
    if convergence {
        anyhow::ensure!(
            names.is_empty(),
            "--convergence runs buchner_2002 and lobovsky_2014 and takes no case names"
        );
        let doc = if quick {
            out.join("convergence.md")
        } else {
            PathBuf::from("docs/convergence.md")
        };
        std::fs::create_dir_all(&out)?;
        validate::convergence::convergence(quick, &out, &doc)
    } else if ablation {
        let ids = validate::parse_names(names, &[CaseId::HydrostaticTank, CaseId::Buchner2002])?;
        let doc = if quick {
            out.join("validation.md")
        } else {
            PathBuf::from("docs/validation.md")
        };
        validate::ablation::ablation(&ids, quick, &out, &doc)
    } else {
        let ids = validate::parse_names(names, &CaseId::ALL)?;
        validate::validate(&ids, &validate::Options { out, quick }).map(|_| ())
    }
}

/// Fixes glibc's mmap threshold at its initial 128 KiB.
///
/// glibc raises the threshold to the size of each mmapped block that is freed, up to 32 MiB.
/// After the first steps had freed a few buffers of a megabyte or more, the buffers that still
/// grow (the neighbour list, the PPE matrix, the AMG levels) came from the heap instead: a
/// grown copy took new pages, while the freed block stayed resident for blocks that never
/// came. With the threshold fixed, every large buffer is its own mapping, given back when
/// freed and grown in place by `mremap`. Peer dam break at Δx = 0.01 m, 2 threads, peak
/// resident memory per particle: 1081 → 1038 bytes over the first 400 steps, 1113 → 1083
/// over the whole 0.5 s (`isph bench`). Small blocks are not affected, and a warmed-up
/// step allocates nothing, so the mapping calls cost no time in the step.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)] // one call into the C library; the workspace denies `unsafe` elsewhere
fn fix_mmap_threshold() {
    const THRESHOLD: libc::c_int = 128 * 1024;
    // SAFETY: `mallopt` only sets an allocator parameter; it is called before any thread of
    // ours exists and takes no pointers.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn fix_mmap_threshold() {}

/// Exit status of a run stopped by SIGINT or SIGTERM (after its checkpoint, or at once on a
/// second signal): 128 + SIGINT, as shells report a Ctrl-C.
const EXIT_INTERRUPTED: u8 = 130;

/// A flag that SIGINT and SIGTERM raise; a second signal, once it is raised, ends the process
/// at once with [`EXIT_INTERRUPTED`] (every output row is whole at any moment, so nothing is
/// torn).
fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(
            signal,
            i32::from(EXIT_INTERRUPTED),
            Arc::clone(&flag),
        )
        .context("cannot install the interrupt handler")?;
        signal_hook::flag::register(signal, Arc::clone(&flag))
            .context("cannot install the interrupt handler")?;
    }
    Ok(flag)
}

fn main() -> ExitCode {
    fix_mmap_threshold();
    let cli = Cli::parse();
    match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<Interrupted>() => {
            isph_cli::tell!("{e:#}");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            isph_cli::tell!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs the command inside a thread pool of `--threads` workers (default: rayon's, all cores or
/// RAYON_NUM_THREADS). Inside the pool, parallel loops are queued on the workers' own deques;
/// started from the main thread, each one would be injected through rayon's global queue, which
/// allocates a block every 63 jobs (several times per step, measured by
/// crates/isph/tests/no_alloc.rs) and adds a hand-over per loop.
fn execute(cli: Cli) -> Result<()> {
    let threads = match cli.threads {
        Some(0) => anyhow::bail!("--threads must be at least 1"),
        Some(n) => n,
        None => 0, // rayon's default
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot set up the thread pool")?;
    pool.install(|| execute_in_pool(cli))
}

/// The memory limit of `run` and `check` [bytes] and where it comes from.
fn memory_limit(max_memory: Option<f64>) -> Result<Option<(f64, &'static str)>> {
    match max_memory {
        Some(g) if !(g.is_finite() && g > 0.0) => {
            anyhow::bail!("--max-memory must be a positive number of GiB, got {g}")
        }
        Some(g) => Ok(Some((
            g * 1024.0 * 1024.0 * 1024.0,
            "given by --max-memory",
        ))),
        None => Ok(isph_cli::check::available_memory().map(|b| {
            (
                b,
                "available on this machine (MemAvailable in /proc/meminfo)",
            )
        })),
    }
}

fn execute_in_pool(cli: Cli) -> Result<()> {
    let limit = memory_limit(cli.max_memory)?;
    // The bare command is the demo (`cargo run --release`): it replaces its own earlier output,
    // so that running it again does not fail.
    let command = cli.command.unwrap_or(Command::Run {
        case: None,
        out: None,
        quiet: false,
        restart: None,
        overwrite: true,
    });
    match command {
        Command::Validate {
            names,
            out,
            quick,
            ablation,
            convergence,
        } => run_validate(&names, out, quick, ablation, convergence)?,
        Command::Bench {
            case,
            particles,
            steps,
            preconditioner,
        } => {
            use isph_cli::bench::{self, BenchOptions};
            let mut loaded = match &case {
                Some(path) => case::load(path)?,
                None => case::parse(
                    bench::PEER_CASE,
                    Path::new("<embedded benchmark case: cases/dam_break_peer_2d.toml>"),
                    "dam_break_peer_2d",
                )?,
            };
            if let Some(p) = preconditioner {
                loaded.case.solver.preconditioner = bench::parse_preconditioner(&p)?;
            }
            if let Some(n) = particles {
                loaded = bench::resize(&loaded, n)?;
            }
            if steps == Some(0) {
                anyhow::bail!("--steps must be at least 1");
            }
            let report = bench::bench(&loaded, &BenchOptions { steps, warmup: 3 })?;
            isph_cli::say!(raw: "{}", report.table());
            isph_cli::say!("{}", report.json());
        }
        Command::Check { case } => {
            let loaded = load(Some(&case))?;
            isph_cli::check::refuse_if_too_large(&loaded, limit).map_err(anyhow::Error::msg)?;
            isph_cli::say!(raw: "{}", isph_cli::check::summary(&loaded));
            for w in isph_cli::check::warnings(&loaded) {
                isph_cli::say!("warning: {w}");
            }
            isph_cli::say!("ok: {} is valid", case.display());
        }
        Command::Run {
            case,
            out,
            quiet,
            restart,
            overwrite,
        } => {
            let loaded = load(case.as_deref())?;
            isph_cli::check::refuse_if_too_large(&loaded, limit).map_err(anyhow::Error::msg)?;
            let restart = restart
                .map(|p| isph_cli::checkpoint::locate(&p))
                .transpose()?;
            // A checkpoint lies in <out>/checkpoints/: its run goes on in <out>.
            let restart_dir = restart.as_ref().and_then(|p| {
                let folder = p.parent()?;
                (folder.file_name()? == isph_cli::checkpoint::FOLDER)
                    .then(|| folder.parent().map(Path::to_path_buf))
                    .flatten()
            });
            let out_dir = match (out, restart_dir) {
                (Some(o), Some(r)) if o != r => anyhow::bail!(
                    "--out {} and --restart: a restart continues in the output folder of its checkpoint, {}",
                    o.display(),
                    r.display()
                ),
                (Some(o), _) => o,
                (None, Some(r)) => r,
                (None, None) if restart.is_some() => anyhow::bail!(
                    "--restart: the checkpoint is not in an output folder's {}/ folder; give --out",
                    isph_cli::checkpoint::FOLDER
                ),
                (None, None) => PathBuf::from("out").join(&loaded.name),
            };
            let options = RunOptions {
                restart,
                overwrite,
                ..RunOptions::new(
                    &out_dir,
                    if quiet {
                        Progress::Quiet
                    } else {
                        Progress::Auto
                    },
                )
            };
            if !quiet {
                isph_cli::tell!(raw: "{}", isph_cli::check::summary(&loaded));
                for w in isph_cli::check::warnings(&loaded) {
                    isph_cli::tell!("warning: {w}");
                }
            }
            let interrupt = interrupt_flag()?;
            let summary = run_until(&loaded, &options, Some(&interrupt))?;
            if !quiet {
                let per_step = summary.wall_seconds / summary.steps.max(1) as f64;
                isph_cli::say!(
                    "done: {} steps, {} particles ({} fluid), {:.1} s wall time ({:.2} ms/step){}; outputs in {}",
                    summary.steps,
                    summary.n_particles,
                    summary.n_fluid,
                    summary.wall_seconds,
                    1e3 * per_step,
                    if summary.unconverged_steps > 0 {
                        format!(", {} steps with an unconverged PPE", summary.unconverged_steps)
                    } else {
                        String::new()
                    },
                    out_dir.display()
                );
                if let Some(p) = summary.packed {
                    isph_cli::say!(
                        "packing: {} passes before the first step ({} fluid particles near walls off the lattice moved, {} of them within 2h of the surface along it only), largest shift {:.3} Δx in the first, {:.3} Δx in the last; largest density error of the others {:.1} % before, {:.1} % after",
                        p.passes,
                        p.moving,
                        p.near_surface,
                        p.first_shift / loaded.case.particles.spacing,
                        p.last_shift / loaded.case.particles.spacing,
                        100.0 * p.density_error.0,
                        100.0 * p.density_error.1
                    );
                }
                for (body, [fx, fz, moment]) in summary.load_spikes() {
                    isph_cli::say!(
                        "loads of {body}: single-sample spikes F_x {fx}, F_z {fz}, M {moment} (samples off the median of 5 by more than 3 local RMS)"
                    );
                }
            }
        }
    }
    Ok(())
}
