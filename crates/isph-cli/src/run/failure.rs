//! What a run that fails leaves behind: the diagnosis of the failed step, `failed.vtu` with the
//! particles it points at, and the last valid step rebuilt (README, "When a run fails").
//!
//! A step changes the particles in place, so when it fails the state before it is gone. It is
//! rebuilt instead of kept: a run repeats itself bit for bit from a checkpoint (or from its
//! start), so the failed run's steps are repeated from the newest checkpoint it wrote or was
//! continued from up to the last restart point before the failure, where a checkpoint is
//! written, and on to the last valid step, which is written as `last_valid.vtu`. The failing
//! step is then taken once more, and a warning is added if it does not fail as it did. This
//! costs nothing while the run goes well (no copy of the state per step); the repetition is
//! skipped when it would take longer than [`REBUILD_WALL_LIMIT`].

use super::{Outputs, RunOptions, RunSummary};
use crate::case::LoadedCase;
use crate::checkpoint::{self, CheckpointFile, LoopState};
use anyhow::{Context, Result};
use isph::math::Real;
use isph::simulation::{Simulation, StepError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Particles named in a failure's message (and flagged in `failed.vtu`).
const SUSPECTS_NAMED: usize = 5;

/// The longest the steps before a failure are repeated to rebuild its last valid step, in
/// estimated wall-clock seconds (the failed run's own time per step) \[s\]. A longer repetition
/// is left to the user: `output.checkpoint_wall_interval` keeps it shorter.
pub(super) const REBUILD_WALL_LIMIT: Real = 600.0;

/// The file the last valid step of a failed run is written to.
pub(super) const LAST_VALID: &str = "last_valid.vtu";

/// The run loop's state after the newest restart point it passed: what a checkpoint taken there
/// afterwards needs. The tables and frame lists only grow, so their lengths stand for their rows.
#[derive(Clone, Debug)]
pub(super) struct RestartMark {
    /// Steps taken at the restart point.
    pub(super) steps: usize,
    /// The loop state there, without its rows and frames (their lengths are below).
    pub(super) state: LoopState,
    /// Probe rows, body rows and `.pvd` frames there.
    pub(super) lengths: [usize; 3],
}

impl RestartMark {
    /// The mark of the run after `sim`'s last step: the loop's counters and the lengths its
    /// tables, row lists and frame list have now.
    pub(super) fn now(
        sim: &Simulation<2>,
        out: &Outputs,
        summary: &RunSummary,
        next_output: Real,
        next_checkpoint: Real,
    ) -> Self {
        Self {
            steps: sim.steps,
            state: LoopState {
                next_output,
                frame: out.frame,
                next_checkpoint,
                unconverged_steps: summary.unconverged_steps,
                wall_seconds: summary.wall_seconds,
                csv_lengths: out.csv_lengths(),
                pvd_frames: Vec::new(),
                probe_rows: Vec::new(),
                body_rows: Vec::new(),
            },
            lengths: [
                summary.probe_rows.len(),
                summary.body_rows.len(),
                out.pvd_frames().len(),
            ],
        }
    }

    /// The loop state at the mark, its rows taken from the longer lists of the run since.
    pub(super) fn loop_state(
        &self,
        summary: &RunSummary,
        pvd_frames: &[(Real, String)],
    ) -> LoopState {
        let [probes, bodies, frames] = self.lengths;
        LoopState {
            probe_rows: summary.probe_rows[..probes].to_vec(),
            body_rows: summary.body_rows[..bodies].to_vec(),
            pvd_frames: pvd_frames[..frames].to_vec(),
            ..self.state.clone()
        }
    }
}

/// Where the failed run's steps can be repeated from, and what it knows of them.
pub(super) struct Rebuild<'a> {
    /// The newest checkpoint the run wrote or was continued from; `None`: its start.
    pub(super) from: Option<PathBuf>,
    /// The run loop's state at the last restart point before the failure.
    pub(super) mark: &'a RestartMark,
    /// Steps and time \[s\] after the last valid step.
    pub(super) last_valid: (usize, Real),
    /// The failed run's wall-clock time per step \[s\].
    pub(super) wall_per_step: Real,
    /// The frames `particles.pvd` listed at the failure.
    pub(super) pvd_frames: Vec<(Real, String)>,
    /// Checkpoints to keep.
    pub(super) keep: usize,
}

/// The message of a failed step: what happened, at which step and time, the particles it
/// points at, the likely causes and settings, and what was kept. Writes `failed.vtu` (the
/// state at the failure, the named particles flagged `suspect = 1`), then drops `sim` and
/// rebuilds the last valid step ([`rebuild`]).
pub(super) fn explain(
    sim: Simulation<2>,
    e: &StepError,
    out: &Outputs,
    loaded: &LoadedCase,
    summary: &RunSummary,
    options: &RunOptions,
    rebuild_from: Rebuild<'_>,
) -> String {
    let suspects = sim.suspects(e, SUSPECTS_NAMED);
    let mut text = format!(
        "the run stopped in step {}: {e}\nparticles involved:",
        rebuild_from.last_valid.0 + 1
    );
    for s in &suspects {
        let body = s.nearest_body.map_or(String::new(), |(b, d)| {
            format!(", {:.3} m from {}", d, sim.bodies.list[b].name)
        });
        let _ = write!(
            text,
            "\n  id {} ({:?}, {}): at ({:.4}, {:.4}) m, velocity ({:.3}, {:.3}) m/s, pressure {:.1} Pa{body}",
            s.id,
            s.kind,
            s.reason,
            s.position[0],
            s.position[1],
            s.velocity[0],
            s.velocity[1],
            s.pressure
        );
    }
    let _ = write!(text, "\nlikely causes: {}", e.likely_causes());
    let flagged: Vec<usize> = suspects.iter().map(|s| s.index).collect();
    let saved = match out.write_vtk(&sim, "failed.vtu", Some(&flagged)) {
        Ok(()) => {
            "the state at the failure is in failed.vtu (the particles above have suspect = 1)"
                .to_string()
        }
        Err(w) => format!("the state at the failure could not be written ({w:#})"),
    };
    let _ = write!(
        text,
        "\noutputs up to t = {:.6} s are kept in {}; {saved}",
        summary.probe_rows.last().map_or(0.0, |r| r.0),
        options.out_dir.display()
    );
    drop(sim);
    let restart = format!(
        "`isph run {} --restart {}` continues from it; [time], [solver] and [output] settings may be changed for it",
        loaded.file.display(),
        options.out_dir.display()
    );
    match rebuild(e, out, loaded, summary, &rebuild_from) {
        Ok(Rebuilt::Done {
            checkpoint,
            repeated,
            same_failure,
        }) => {
            let (steps, time) = rebuild_from.last_valid;
            let _ = write!(
                text,
                "\nthe last valid step, {steps} (t = {time:.6} s), is in {LAST_VALID} (rebuilt by repeating {repeated} steps from {}); {} holds step {}, the last restart point before the failure: {restart}",
                rebuild_from
                    .from
                    .as_ref()
                    .map_or_else(|| "the start".to_string(), |p| p.display().to_string()),
                checkpoint.display(),
                rebuild_from.mark.steps,
            );
            if let Err(again) = same_failure {
                let _ = write!(
                    text,
                    "\nwarning: the repeated step {} did not fail as the run did ({again}); the run does not repeat itself, which it should: please report it",
                    steps + 1
                );
            }
        }
        Ok(Rebuilt::TooLong { steps, seconds }) => {
            let _ = write!(
                text,
                "\nthe last valid step was not rebuilt: repeating its {steps} steps would take about {seconds:.0} s (set output.checkpoint_wall_interval to keep a checkpoint closer)"
            );
            newest_checkpoint(&mut text, &options.out_dir, &restart);
        }
        Err(w) => {
            let _ = write!(text, "\nthe last valid step could not be rebuilt ({w:#})");
            newest_checkpoint(&mut text, &options.out_dir, &restart);
        }
    }
    text
}

/// Names the newest checkpoint in `out`'s checkpoint folder, or says there is none.
fn newest_checkpoint(text: &mut String, out: &Path, restart: &str) {
    match checkpoint::list(&out.join(checkpoint::FOLDER))
        .ok()
        .and_then(|mut l| l.pop())
    {
        Some((step, path)) => {
            let _ = write!(
                text,
                "\nthe newest checkpoint is {} (step {step}): {restart}",
                path.display()
            );
        }
        None => text.push_str(
            "\nno checkpoint was written (set output.checkpoint_interval to be able to restart before a failure)",
        ),
    }
}

/// What [`rebuild`] did.
enum Rebuilt {
    /// The checkpoint at the mark and the last valid frame were written; the failing step was
    /// repeated and failed as before (`Ok`) or not (`Err`, what it did).
    Done {
        checkpoint: PathBuf,
        repeated: usize,
        same_failure: std::result::Result<(), String>,
    },
    /// The repetition would take `seconds` for `steps` steps, over [`REBUILD_WALL_LIMIT`].
    TooLong { steps: usize, seconds: Real },
}

/// Repeats the failed run's steps from `r.from` to the restart point of `r.mark` (writing its
/// checkpoint there unless it is `r.from` itself) and on to the last valid step (writing
/// [`LAST_VALID`]), then takes the failing step once more and compares its error with `failed`.
fn rebuild(
    failed: &StepError,
    out: &Outputs,
    loaded: &LoadedCase,
    summary: &RunSummary,
    r: &Rebuild<'_>,
) -> Result<Rebuilt> {
    let (mut sim, _) = loaded
        .case
        .simulation()
        .map_err(|e| anyhow::anyhow!("{}: {e}", loaded.file.display()))?;
    if let Some(path) = &r.from {
        let file = checkpoint::read(path)?;
        sim.restore(file.simulation)
            .with_context(|| format!("cannot continue from {}", path.display()))?;
    }
    let from_steps = sim.steps;
    let (last_steps, last_time) = r.last_valid;
    let steps = last_steps - from_steps;
    let seconds = steps as Real * r.wall_per_step;
    if seconds > REBUILD_WALL_LIMIT {
        return Ok(Rebuilt::TooLong { steps, seconds });
    }
    let step_to = |sim: &mut Simulation<2>, target: usize| -> Result<()> {
        while sim.steps < target {
            sim.step().map_err(|e| {
                anyhow::anyhow!(
                    "the repeated run failed earlier, in step {}: {e}",
                    sim.steps + 1
                )
            })?;
        }
        Ok(())
    };
    step_to(&mut sim, r.mark.steps)?;
    let checkpoint = match &r.from {
        Some(path) if from_steps == r.mark.steps => path.clone(),
        _ => {
            let file = CheckpointFile {
                isph_version: env!("CARGO_PKG_VERSION").to_string(),
                case: loaded.case.resolved_toml(),
                run: r.mark.loop_state(summary, &r.pvd_frames),
                simulation: sim.checkpoint().context("the mark is at a restart point")?,
            };
            checkpoint::write(&out.dir.join(checkpoint::FOLDER), &file, r.keep)?
        }
    };
    step_to(&mut sim, last_steps)?;
    if sim.time.to_bits() != last_time.to_bits() {
        anyhow::bail!(
            "the repeated run reached t = {} s after {last_steps} steps, the run t = {last_time} s",
            sim.time
        );
    }
    out.write_vtk(&sim, LAST_VALID, None)?;
    // The kind and time of the failure are compared, not its numbers: with re-sorting off,
    // the checkpoint just taken dropped the AMG hierarchy that the failed step still had.
    let same_failure = match sim.step() {
        Err(e)
            if std::mem::discriminant(&e) == std::mem::discriminant(failed)
                && time_of(&e).to_bits() == time_of(failed).to_bits() =>
        {
            Ok(())
        }
        Err(e) => Err(e.to_string()),
        Ok(_) => Err("it did not fail".to_string()),
    };
    Ok(Rebuilt::Done {
        checkpoint,
        repeated: steps,
        same_failure,
    })
}

/// The time a step error gives \[s\].
fn time_of(e: &StepError) -> Real {
    match e {
        StepError::PressureNotConverged { time, .. }
        | StepError::ParticleLeftDomain { time, .. }
        | StepError::BlowUp { time, .. } => *time,
    }
}
