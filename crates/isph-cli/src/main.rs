//! `isph`: run, check and inspect ISPH cases from the command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use isph_cli::case::{self, LoadedCase};
use isph_cli::run::{run, Progress, RunOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    },
    /// Validate a case and print what it would run, without running it.
    Check {
        /// Case file (TOML).
        case: PathBuf,
    },
    /// Run the validation cases against their reference data and report a table of metrics.
    ///
    /// Cases: hydrostatic_tank, martin_moyce_1952, buchner_2002, lobovsky_2014 (default: all).
    /// Each writes its run outputs, plots and metrics.csv into <out>/<name>/, and the table
    /// goes to <out>/summary.md. The exit status is 0 even when a metric fails (it is a report).
    Validate {
        /// Cases to run (default: all; with --ablation: hydrostatic_tank, buchner_2002).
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

fn run_validate(names: &[String], out: PathBuf, quick: bool, ablation: bool) -> Result<()> {
    use isph_cli::validate::{self, cases::CaseId};
    if ablation {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn execute(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        if n == 0 {
            anyhow::bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot set up the thread pool")?;
    }
    let command = cli.command.unwrap_or(Command::Run {
        case: None,
        out: None,
        quiet: false,
    });
    match command {
        Command::Validate {
            names,
            out,
            quick,
            ablation,
        } => run_validate(&names, out, quick, ablation)?,
        Command::Check { case } => {
            let loaded = load(Some(&case))?;
            print!("{}", isph_cli::check::summary(&loaded));
            println!("ok: {} is valid", case.display());
        }
        Command::Run { case, out, quiet } => {
            let loaded = load(case.as_deref())?;
            let out_dir = out.unwrap_or_else(|| PathBuf::from("out").join(&loaded.name));
            let options = RunOptions {
                out_dir: out_dir.clone(),
                progress: if quiet {
                    Progress::Quiet
                } else {
                    Progress::Auto
                },
            };
            if !quiet {
                eprint!("{}", isph_cli::check::summary(&loaded));
            }
            let summary = run(&loaded, &options)?;
            if !quiet {
                let per_step = summary.wall_seconds / summary.steps.max(1) as f64;
                println!(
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
            }
        }
    }
    Ok(())
}
