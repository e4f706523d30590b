//! The run loop: steps a case to its end time and writes its outputs (VTK frames and `.pvd`,
//! `probes.csv`, `diagnostics.csv`, `case.resolved.toml`, front plots), with progress reporting.

mod failure;

use crate::case::LoadedCase;
use crate::checkpoint::{self, CheckpointFile, LoopState};
use crate::output::csv::RowFile;
use crate::output::plot::{line_chart, Series, Style};
use crate::output::vtk::{write_vtu, PointArray, PvdCollection};
use crate::output::{write_atomically, Durability};
use crate::reference;
use anyhow::{Context, Result};
use failure::{Rebuild, RestartMark};
use indicatif::{ProgressBar, ProgressStyle};
use isph::math::Real;
use isph::probes::Probe;
use isph::simulation::{Simulation, StepReport};
use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A progress bar on a terminal, plain periodic lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// Options of one run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder (created if missing).
    pub out_dir: PathBuf,
    /// Progress reporting.
    pub progress: Progress,
    /// Continue from this checkpoint file, in the output folder it belongs to.
    pub restart: Option<PathBuf>,
    /// Clear the files of an earlier run in `out_dir` first (without it, a folder that holds
    /// one is refused).
    pub overwrite: bool,
}

impl RunOptions {
    /// A fresh run into `out_dir`.
    pub fn new(out_dir: impl Into<PathBuf>, progress: Progress) -> Self {
        Self {
            out_dir: out_dir.into(),
            progress,
            restart: None,
            overwrite: false,
        }
    }
}

/// What a finished run measured.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Steps taken.
    pub steps: usize,
    /// Fluid particles.
    pub n_fluid: usize,
    /// All particles.
    pub n_particles: usize,
    /// Wall-clock time of the stepping loop \[s\].
    pub wall_seconds: Real,
    /// What the packing before the first step did (`None`: the case asks for none, or the run
    /// continued from a checkpoint).
    pub packed: Option<isph::simulation::PackReport>,
    /// Steps whose PPE solve missed its tolerance.
    pub unconverged_steps: usize,
    /// Probe names, in column order.
    pub probe_names: Vec<String>,
    /// Probe rows: output time \[s\] and one value per probe.
    pub probe_rows: Vec<(Real, Vec<Real>)>,
    /// Column names of `bodies.csv` after `time` (empty when nothing moves or carries a load).
    pub body_columns: Vec<String>,
    /// Rows of `bodies.csv`: output time \[s\] and one value per column.
    pub body_rows: Vec<(Real, Vec<Real>)>,
}

impl RunSummary {
    /// The time series of one probe, by name.
    pub fn series(&self, name: &str) -> Option<Vec<(Real, Real)>> {
        let k = self.probe_names.iter().position(|n| n == name)?;
        Some(self.probe_rows.iter().map(|(t, v)| (*t, v[k])).collect())
    }

    /// The time series of one `bodies.csv` column (`box_fz`, `paddle_x`, …).
    pub fn body_series(&self, column: &str) -> Option<Vec<(Real, Real)>> {
        let k = self.body_columns.iter().position(|n| n == column)?;
        Some(self.body_rows.iter().map(|(t, v)| (*t, v[k])).collect())
    }

    /// For each body in `bodies.csv`, the number of single-sample spikes
    /// ([`isph::waves::analysis::single_sample_spikes`]) in its `fx`, `fz` and `moment` records
    /// (the t = 0 row, before any pressure, left out).
    pub fn load_spikes(&self) -> Vec<(String, [usize; 3])> {
        self.body_columns
            .iter()
            .filter_map(|c| c.strip_suffix("_fx"))
            .map(|name| {
                let count = |f: &str| {
                    let y: Vec<Real> = self
                        .body_series(&format!("{name}_{f}"))
                        .unwrap_or_default()
                        .into_iter()
                        .skip(1)
                        .map(|(_, v)| v)
                        .collect();
                    isph::waves::analysis::single_sample_spikes(&y).len()
                };
                (
                    name.to_string(),
                    [count("fx"), count("fz"), count("moment")],
                )
            })
            .collect()
    }
}

/// The bodies written to `bodies.csv`: every body except a fixed tank.
fn reported_bodies(sim: &Simulation<2>) -> Vec<usize> {
    (0..sim.bodies.list.len())
        .filter(|&k| k > 0 || !matches!(sim.bodies.list[0].motion, isph::bodies::Motion::Fixed))
        .collect()
}

/// `bodies.csv` columns of one body: reference-point position [m], angle [rad], velocity
/// [m/s], angular velocity [rad/s], force [N/m] and moment [N m/m] (README, "Bodies and loads").
const BODY_FIELDS: [&str; 9] = ["x", "z", "angle", "u", "w", "omega", "fx", "fz", "moment"];

fn body_values(sim: &Simulation<2>, k: usize) -> [Real; 9] {
    let b = &sim.bodies.list[k];
    let (s, r) = (&b.state, b.reference_point());
    [
        r[0],
        r[1],
        s.angle,
        s.velocity[0],
        s.velocity[1],
        s.angular_velocity,
        b.load.force[0],
        b.load.force[1],
        b.load.moment,
    ]
}

struct Outputs {
    dir: PathBuf,
    pvd: Option<PvdCollection>,
    probes: RowFile,
    diagnostics: RowFile,
    bodies: Option<(RowFile, Vec<usize>)>,
    frame: usize,
    with_boundary: bool,
}

/// The header of `diagnostics.csv` (README, "Outputs").
const DIAGNOSTICS_HEADER: &str = "time,dt,dt_limit,ppe_iterations,ppe_residual,ppe_converged,kinetic_energy,potential_energy,dissipated_energy,total_energy,viscous_work,pressure_work,shifting_work,collision_work,wall_work,damping_work,removed_energy,max_speed,min_pressure,max_pressure,n_particles,n_free_surface,n_gradient_fallbacks,n_wall_corrections,n_collisions,max_shift,max_divergence,max_density_error,mean_density_error,n_removed,coupling_iterations,coupling_converged";

/// The files an earlier run leaves in its output folder (the ones `--overwrite` clears).
fn earlier_run_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found: Vec<PathBuf> = crate::output::folder_entries(dir)?
        .into_iter()
        .filter(|(name, _)| {
            matches!(
                name.as_str(),
                "case.resolved.toml"
                    | "probes.csv"
                    | "diagnostics.csv"
                    | "bodies.csv"
                    | "particles.pvd"
                    | "failed.vtu"
                    | failure::LAST_VALID
                    | checkpoint::FOLDER
            ) || (name.starts_with("particles_") && name.ends_with(".vtu"))
                || [
                    "_martin_moyce.csv",
                    "_martin_moyce.png",
                    "_loads.png",
                    "_motion.png",
                ]
                .iter()
                .any(|end| name.ends_with(end))
        })
        .map(|(_, path)| path)
        .collect();
    found.sort();
    Ok(found)
}

/// Refuses an output folder that holds an earlier run, or clears that run's files when
/// `overwrite` is set.
fn prepare_fresh_folder(dir: &Path, overwrite: bool) -> Result<()> {
    let earlier = earlier_run_files(dir)?;
    let holds_run = earlier.iter().any(|p| {
        p.file_name()
            .is_some_and(|n| n == "case.resolved.toml" || n == "diagnostics.csv")
    });
    if holds_run && !overwrite {
        anyhow::bail!(
            "the output folder {} holds an earlier run; give --overwrite to replace it, --restart {} to continue it, or another --out",
            dir.display(),
            dir.display()
        );
    }
    for path in earlier {
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.with_context(|| format!("cannot delete {} of the earlier run", path.display()))?;
    }
    Ok(())
}

impl Outputs {
    fn open(
        loaded: &LoadedCase,
        dir: &Path,
        probe_names: &[String],
        sim: &Simulation<2>,
        summary: &mut RunSummary,
        resume: Option<&LoopState>,
    ) -> Result<Self> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the output folder {}", dir.display()))?;
        std::fs::write(dir.join("case.resolved.toml"), loaded.case.resolved_toml()).with_context(
            || format!("cannot write {}", dir.join("case.resolved.toml").display()),
        )?;
        let lengths = resume.map(|r| r.csv_lengths);
        let table = |name: &str, header: &str, k: usize| -> Result<RowFile> {
            let path = dir.join(name);
            match lengths {
                None => RowFile::create(&path, header)
                    .with_context(|| format!("cannot create {}", path.display())),
                Some(l) => {
                    let len = l[k].with_context(|| {
                        format!("the checkpoint has no {name}, the case writes one")
                    })?;
                    RowFile::resume(&path, len).with_context(|| {
                        format!("cannot continue {} from the checkpoint", path.display())
                    })
                }
            }
        };
        let mut probe_header = String::from("time");
        for n in probe_names {
            probe_header.push(',');
            probe_header.push_str(n);
        }
        let probes = table("probes.csv", &probe_header, 0)?;
        let diagnostics = table("diagnostics.csv", DIAGNOSTICS_HEADER, 1)?;
        let reported = reported_bodies(sim);
        let bodies = if reported.is_empty() {
            None
        } else {
            let mut header = String::from("time");
            for &k in &reported {
                for f in BODY_FIELDS {
                    let column = format!("{}_{f}", sim.bodies.list[k].name);
                    let _ = write!(header, ",{column}");
                    summary.body_columns.push(column);
                }
            }
            Some((table("bodies.csv", &header, 2)?, reported))
        };
        let pvd_path = dir.join("particles.pvd");
        let pvd = loaded.case.output.vtk.then(|| match resume {
            Some(r) => PvdCollection::resume(pvd_path, r.pvd_frames.clone()),
            None => PvdCollection::new(pvd_path),
        });
        let frame = resume.map_or(0, |r| r.frame);
        if resume.is_some() {
            // Frames after the checkpoint, and the failure of the run that stopped, are the
            // earlier run's: the restarted one writes its own.
            for path in earlier_run_files(dir)? {
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
                let stale = name.as_deref().is_some_and(|n| {
                    n == "failed.vtu"
                        || n == failure::LAST_VALID
                        || n.strip_prefix("particles_")
                            .and_then(|n| n.strip_suffix(".vtu"))
                            .and_then(|k| k.parse::<usize>().ok())
                            .is_some_and(|k| k >= frame)
                });
                if stale {
                    std::fs::remove_file(&path).with_context(|| {
                        format!("cannot delete {} of the interrupted run", path.display())
                    })?;
                }
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            pvd,
            probes,
            diagnostics,
            bodies,
            frame,
            with_boundary: loaded.case.output.vtk_boundary,
        })
    }

    fn frame(
        &mut self,
        sim: &Simulation<2>,
        probes: &[(String, Probe<2>)],
        summary: &mut RunSummary,
    ) -> Result<()> {
        let values: Vec<Real> = probes.iter().map(|(_, p)| p.sample(sim)).collect();
        self.probes.field(sim.time);
        for v in &values {
            self.probes.field(v);
        }
        self.probes.end_row()?;
        summary.probe_rows.push((sim.time, values));
        if let Some((w, reported)) = &mut self.bodies {
            let mut row = Vec::new();
            w.field(sim.time);
            for &k in reported.iter() {
                for v in body_values(sim, k) {
                    w.field(v);
                    row.push(v);
                }
            }
            w.end_row()?;
            summary.body_rows.push((sim.time, row));
        }
        if self.pvd.is_some() {
            let name = format!("particles_{:05}.vtu", self.frame);
            self.write_vtk(sim, &name, None)?;
            if let Some(pvd) = &mut self.pvd {
                pvd.push(sim.time, &name).with_context(|| {
                    format!("cannot update {}", self.dir.join("particles.pvd").display())
                })?;
            }
        }
        self.frame += 1;
        Ok(())
    }

    /// Writes a frame of the current state as `name`; `flagged` particles (store indices) get
    /// `suspect = 1` in an extra point array (`failed.vtu`).
    fn write_vtk(&self, sim: &Simulation<2>, name: &str, flagged: Option<&[usize]>) -> Result<()> {
        let p = &sim.particles;
        let range = if self.with_boundary {
            0..p.len()
        } else {
            p.fluid()
        };
        let points: Vec<[f64; 3]> = range
            .clone()
            .map(|i| [p.position[i][0], p.position[i][1], 0.0])
            .collect();
        let velocity: Vec<f64> = range
            .clone()
            .flat_map(|i| [p.velocity[i][0], p.velocity[i][1], 0.0])
            .collect();
        let pressure: Vec<f64> = p.pressure[range.clone()].to_vec();
        let density: Vec<f64> = p.density[range.clone()].to_vec();
        let kind: Vec<i32> = range.clone().map(|i| p.kind(i).code()).collect();
        let surface: Vec<u8> = range.clone().map(|i| u8::from(p.free_surface[i])).collect();
        let n_boundary = p.boundary().len();
        let body: Vec<i32> = range
            .clone()
            .map(|i| {
                if i < n_boundary {
                    i32::from(p.body[i])
                } else {
                    -1
                }
            })
            .collect();
        let id: Vec<u64> = p.id[range.clone()].to_vec();
        let suspect: Vec<u8> = flagged.map_or_else(Vec::new, |f| {
            range.map(|i| u8::from(f.contains(&i))).collect()
        });
        let path = self.dir.join(name);
        let mut arrays = vec![
            PointArray::F64 {
                name: "velocity",
                components: 3,
                data: &velocity,
            },
            PointArray::F64 {
                name: "pressure",
                components: 1,
                data: &pressure,
            },
            PointArray::F64 {
                name: "density",
                components: 1,
                data: &density,
            },
            PointArray::I32 {
                name: "kind",
                data: &kind,
            },
            PointArray::I32 {
                name: "body",
                data: &body,
            },
            PointArray::U8 {
                name: "free_surface",
                data: &surface,
            },
            PointArray::U64 {
                name: "id",
                data: &id,
            },
        ];
        if flagged.is_some() {
            arrays.push(PointArray::U8 {
                name: "suspect",
                data: &suspect,
            });
        }
        write_vtu(&path, &points, &arrays)
            .with_context(|| format!("cannot write {}", path.display()))
    }

    fn diagnostics(&mut self, sim: &Simulation<2>, r: &StepReport) -> Result<()> {
        let p = &sim.particles;
        let (ke, pe) = sim.energies();
        let e = &sim.energy;
        let f = p.fluid();
        let max_speed = f.clone().map(|i| p.velocity[i].norm()).fold(0.0, Real::max);
        let (pmin, pmax) = f
            .map(|i| p.pressure[i])
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        write!(
            self.diagnostics.buffer(),
            "{},{:e},{:?},{},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{},{:e},{:e},{:e},{:e},{},{},{}",
            sim.time,
            r.dt,
            r.dt_limit,
            r.ppe_iterations,
            r.ppe_residual,
            r.ppe_converged,
            ke,
            pe,
            e.dissipated(),
            ke + pe + e.dissipated(),
            e.viscous,
            e.pressure,
            e.shifting,
            e.collision,
            e.wall,
            e.damping,
            e.removed,
            max_speed,
            pmin,
            pmax,
            p.len(),
            r.n_free_surface,
            r.n_gradient_fallbacks,
            r.n_wall_corrections,
            r.n_collisions,
            r.max_shift,
            r.max_divergence,
            r.max_density_error,
            r.mean_density_error,
            r.n_removed,
            r.coupling_iterations,
            r.coupling_converged
        )?;
        self.diagnostics.end_row()?;
        Ok(())
    }

    /// Bytes of whole rows in `probes.csv`, `diagnostics.csv` and `bodies.csv`.
    /// The frames `particles.pvd` lists (none without VTK output).
    fn pvd_frames(&self) -> &[(Real, String)] {
        self.pvd.as_ref().map_or(&[], |p| p.frames())
    }

    fn csv_lengths(&self) -> [Option<u64>; 3] {
        [
            Some(self.probes.len()),
            Some(self.diagnostics.len()),
            self.bodies.as_ref().map(|(w, _)| w.len()),
        ]
    }
}

struct Reporter {
    bar: Option<ProgressBar>,
    plain: bool,
    next_plain: Real,
    start: Instant,
}

impl Reporter {
    fn new(progress: Progress, end: Real) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (progress == Progress::Auto && terminal).then(|| {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template(
                    "{bar:30} {percent:>3}% {msg} [{elapsed_precise} < {eta_precise}]",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        });
        let _ = end;
        Self {
            bar,
            plain: progress == Progress::Auto && !terminal,
            next_plain: 0.0,
            start: Instant::now(),
        }
    }

    fn update(&mut self, sim: &Simulation<2>, r: &StepReport, end: Real) {
        let fraction = (sim.time / end).clamp(0.0, 1.0);
        let msg = format!(
            "t = {:.4} s, Δt = {:.2e} s, PPE {} it",
            sim.time, r.dt, r.ppe_iterations
        );
        if let Some(bar) = &self.bar {
            bar.set_position((fraction * 1000.0) as u64);
            bar.set_message(msg);
        } else if self.plain && fraction >= self.next_plain {
            let elapsed = self.start.elapsed().as_secs_f64();
            let eta = if fraction > 0.0 {
                elapsed * (1.0 - fraction) / fraction
            } else {
                0.0
            };
            crate::tell!(
                "{:5.1}% {msg}, step {}, elapsed {elapsed:.1} s, ETA {eta:.1} s",
                100.0 * fraction,
                sim.steps
            );
            self.next_plain += 0.1;
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A run stopped by SIGINT or SIGTERM after writing a checkpoint and its end-of-run products
/// (`isph` exits with status 130).
#[derive(Debug, thiserror::Error)]
#[error("interrupted at t = {time:.6} s after {steps} steps; the outputs so far are in {out}, and `isph run {case} --restart {out}` continues from {checkpoint}")]
pub struct Interrupted {
    /// Simulated time reached \[s\].
    pub time: Real,
    /// Steps taken.
    pub steps: usize,
    /// The output folder.
    pub out: String,
    /// The case file, as the restart command names it.
    pub case: String,
    /// The checkpoint written.
    pub checkpoint: String,
}

/// When checkpoints fall due (`[output]` checkpoint settings).
struct CheckpointPlan {
    dir: PathBuf,
    interval: Option<Real>,
    wall_interval: Option<Real>,
    keep: usize,
    next: Real,
    last_wall: Instant,
}

impl CheckpointPlan {
    fn due(&self, time: Real, tiny: Real) -> bool {
        time >= self.next - tiny
            || self
                .wall_interval
                .is_some_and(|w| self.last_wall.elapsed().as_secs_f64() >= w)
    }

    /// Moves the next due time past `time` after a checkpoint was written at `time`.
    fn written(&mut self, time: Real, tiny: Real) {
        if let Some(dt) = self.interval {
            while self.next <= time + tiny {
                self.next += dt;
            }
        }
        self.last_wall = Instant::now();
    }
}

/// Runs a checked 2D case to its end time, writing every output under `options.out_dir`, or
/// continues it from `options.restart`.
///
/// If a step fails, the outputs written so far are kept, the failing state is written to
/// `failed.vtu`, and the error says what happened and where the files are. If `interrupt` is
/// raised (SIGINT, SIGTERM), the run steps on to its next restart point (at most
/// `method.reorder_interval` steps), writes a checkpoint and its end-of-run products, and
/// returns [`Interrupted`].
pub fn run(loaded: &LoadedCase, options: &RunOptions) -> Result<RunSummary> {
    run_until(loaded, options, None)
}

/// [`run`], stopping cleanly once `interrupt` is set.
pub fn run_until(
    loaded: &LoadedCase,
    options: &RunOptions,
    interrupt: Option<&std::sync::atomic::AtomicBool>,
) -> Result<RunSummary> {
    let case = &loaded.case;
    let (mut sim, resolved) = case
        .simulation()
        .map_err(|e| anyhow::anyhow!("{}: {e}", loaded.file.display()))?;
    let resumed = match &options.restart {
        Some(path) => {
            let file = checkpoint::read(path)?;
            checkpoint::same_run(&file.case, &case.resolved_toml()).map_err(|key| {
                anyhow::anyhow!(
                    "{} was written for another case: `{key}` differs from {} (only end_time, output_interval, [output], [time] and [solver] may change on a restart)",
                    path.display(),
                    loaded.file.display()
                )
            })?;
            sim.restore(file.simulation)
                .with_context(|| format!("cannot continue from {}", path.display()))?;
            Some(file.run)
        }
        None => {
            prepare_fresh_folder(&options.out_dir, options.overwrite)?;
            None
        }
    };
    let probe_names: Vec<String> = resolved
        .scene
        .probes
        .iter()
        .map(|(n, _)| n.clone())
        .collect();
    let mut summary = RunSummary {
        steps: 0,
        n_fluid: sim.particles.fluid().len(),
        n_particles: sim.particles.len(),
        wall_seconds: resumed.as_ref().map_or(0.0, |r| r.wall_seconds),
        packed: sim.packed.filter(|_| resumed.is_none()),
        unconverged_steps: resumed.as_ref().map_or(0, |r| r.unconverged_steps),
        probe_names: probe_names.clone(),
        probe_rows: resumed
            .as_ref()
            .map_or_else(Vec::new, |r| r.probe_rows.clone()),
        body_columns: Vec::new(),
        body_rows: resumed
            .as_ref()
            .map_or_else(Vec::new, |r| r.body_rows.clone()),
    };
    let mut out = Outputs::open(
        loaded,
        &options.out_dir,
        &probe_names,
        &sim,
        &mut summary,
        resumed.as_ref(),
    )?;
    if resumed.is_none() {
        out.frame(&sim, &resolved.scene.probes, &mut summary)?;
    } else {
        // Checkpoints after the one continued from belong to the run it replaces.
        for (step, path) in checkpoint::list(&options.out_dir.join(checkpoint::FOLDER))? {
            if step > sim.steps {
                std::fs::remove_file(&path).with_context(|| {
                    format!("cannot delete {} of the replaced run", path.display())
                })?;
            }
        }
    }
    let end = case.end_time;
    let interval = resolved.output_interval;
    let mut next_output = resumed.as_ref().map_or(interval, |r| r.next_output);
    let tiny = 1e-9 * interval;
    let spec = &case.output;
    let mut plan = CheckpointPlan {
        dir: options.out_dir.join(checkpoint::FOLDER),
        interval: spec.checkpoint_interval,
        wall_interval: spec.checkpoint_wall_interval,
        keep: spec.checkpoints_kept,
        next: resumed.as_ref().map_or_else(
            || spec.checkpoint_interval.unwrap_or(Real::INFINITY),
            |r| r.next_checkpoint,
        ),
        last_wall: Instant::now(),
    };
    let mut reporter = Reporter::new(options.progress, end);
    let start = Instant::now();
    let earlier_wall = summary.wall_seconds;
    let mut stopping = false;
    let first_step = sim.steps;
    let mut mark = RestartMark::now(&sim, &out, &summary, next_output, plan.next);
    let mut rebuild_from = options.restart.clone();
    while sim.time < end - tiny {
        let last_valid = (sim.steps, sim.time);
        let report = match sim.step() {
            Ok(r) => r,
            Err(e) => {
                reporter.finish();
                let rebuild = Rebuild {
                    from: rebuild_from,
                    mark: &mark,
                    last_valid,
                    wall_per_step: start.elapsed().as_secs_f64()
                        / (last_valid.0 + 1 - first_step) as Real,
                    pvd_frames: out.pvd_frames().to_vec(),
                    keep: plan.keep,
                };
                let text = failure::explain(sim, &e, &out, loaded, &summary, options, rebuild);
                anyhow::bail!("{text}");
            }
        };
        if !report.ppe_converged {
            summary.unconverged_steps += 1;
            if summary.unconverged_steps <= 10 {
                reporter.finish();
                crate::tell!(
                    "warning: t = {:.6} s: PPE did not converge ({} iterations, relative residual {:.2e}); going on (solver.on_failure = \"warn\")",
                    sim.time, report.ppe_iterations, report.ppe_residual
                );
            }
        }
        out.diagnostics(&sim, &report)?;
        if sim.time >= next_output - tiny || sim.time >= end - tiny {
            out.frame(&sim, &resolved.scene.probes, &mut summary)?;
            while next_output <= sim.time + tiny {
                next_output += interval;
            }
        }
        reporter.update(&sim, &report, end);
        let interrupted = interrupt.is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
        if interrupted && !stopping {
            stopping = true;
            reporter.finish();
            crate::tell!(
                "interrupted at t = {:.6} s: stepping on to the next restart point (at most {} steps) to write a checkpoint; interrupt again to stop at once",
                sim.time, sim.params.reorder_interval
            );
        }
        if sim.at_restart_point() {
            summary.wall_seconds = earlier_wall + start.elapsed().as_secs_f64();
            let due = stopping || plan.due(sim.time, tiny);
            if due {
                plan.written(sim.time, tiny);
            }
            mark = RestartMark::now(&sim, &out, &summary, next_output, plan.next);
            if !due {
                continue;
            }
            let file = CheckpointFile {
                isph_version: env!("CARGO_PKG_VERSION").to_string(),
                case: case.resolved_toml(),
                run: mark.loop_state(&summary, out.pvd_frames()),
                simulation: sim.checkpoint().expect("at a restart point"),
            };
            let written = checkpoint::write(&plan.dir, &file, plan.keep)?;
            rebuild_from = Some(written.clone());
            if stopping {
                summary.steps = sim.steps;
                write_front_comparisons(loaded, &options.out_dir, &summary)?;
                write_body_plots(&options.out_dir, &summary)?;
                return Err(Interrupted {
                    time: sim.time,
                    steps: sim.steps,
                    out: options.out_dir.display().to_string(),
                    case: loaded.file.display().to_string(),
                    checkpoint: written.display().to_string(),
                }
                .into());
            }
        }
    }
    reporter.finish();
    summary.steps = sim.steps;
    summary.wall_seconds = earlier_wall + start.elapsed().as_secs_f64();
    write_front_comparisons(loaded, &options.out_dir, &summary)?;
    write_body_plots(&options.out_dir, &summary)?;
    Ok(summary)
}

/// For each front probe with a `martin_moyce` normalisation, writes `<name>_martin_moyce.csv`
/// (T, Z simulated, Z experimental interpolated) and `<name>_martin_moyce.png`.
/// `<body>_loads.png` for every body in `bodies.csv` (force components over time) and, for a
/// body that moves, `<body>_motion.png` (displacement of its reference point and angle).
fn write_body_plots(dir: &Path, summary: &RunSummary) -> Result<()> {
    let names: Vec<&str> = summary
        .body_columns
        .iter()
        .filter_map(|c| c.strip_suffix("_fx"))
        .collect();
    for name in names {
        let column = |f: &str| {
            summary
                .body_series(&format!("{name}_{f}"))
                .unwrap_or_default()
        };
        // The t = 0 row has no pressure yet (zero loads): the load plot starts after it.
        let solved = |f: &str| column(f).into_iter().skip(1).collect::<Vec<_>>();
        let (fx, fz, m) = (solved("fx"), solved("fz"), solved("moment"));
        let png = dir.join(format!("{name}_loads.png"));
        line_chart(
            &png,
            &format!("{name}: pressure force and moment (per metre of width)"),
            "t [s]",
            "F [N/m], M [N m/m]",
            &[
                Series {
                    label: "F_x",
                    points: &fx,
                    style: Style::Line,
                },
                Series {
                    label: "F_z",
                    points: &fz,
                    style: Style::Line,
                },
                Series {
                    label: "M",
                    points: &m,
                    style: Style::Line,
                },
            ],
        )
        .with_context(|| format!("cannot write {}", png.display()))?;
        let relative = |f: &str| {
            let s = column(f);
            let first = s.first().map_or(0.0, |p| p.1);
            s.iter().map(|&(t, v)| (t, v - first)).collect::<Vec<_>>()
        };
        let (x, z, angle) = (relative("x"), relative("z"), column("angle"));
        let moves = [&x, &z, &angle]
            .iter()
            .any(|s| s.iter().any(|p| p.1.abs() > 1e-12));
        if moves {
            let png = dir.join(format!("{name}_motion.png"));
            line_chart(
                &png,
                &format!("{name}: motion of the reference point"),
                "t [s]",
                "displacement [m], angle [rad]",
                &[
                    Series {
                        label: "x − x(0)",
                        points: &x,
                        style: Style::Line,
                    },
                    Series {
                        label: "z − z(0)",
                        points: &z,
                        style: Style::Line,
                    },
                    Series {
                        label: "angle",
                        points: &angle,
                        style: Style::Line,
                    },
                ],
            )
            .with_context(|| format!("cannot write {}", png.display()))?;
        }
    }
    Ok(())
}

fn write_front_comparisons(loaded: &LoadedCase, dir: &Path, summary: &RunSummary) -> Result<()> {
    let g = loaded.case.gravity_magnitude();
    let experiment = reference::martin_moyce_front();
    for probe in &loaded.case.probes.front {
        let Some(mm) = &probe.martin_moyce else {
            continue;
        };
        let Some(series) = summary.series(&probe.name) else {
            continue;
        };
        let scale = (2.0 * g / mm.column_width).sqrt();
        // Times without a front (NaN: no fluid on the bed) are left out.
        let normalised: Vec<(Real, Real)> = series
            .iter()
            .filter(|(_, x)| x.is_finite())
            .map(|&(t, x)| (t * scale, (x - mm.wall) / mm.column_width))
            .collect();
        let csv_path = dir.join(format!("{}_martin_moyce.csv", probe.name));
        write_atomically(&csv_path, Durability::Rename, |csv| {
            writeln!(csv, "# Surge front Z = (x - wall)/a against T = t sqrt(2g/a), a = {} m; Z_experiment: Martin & Moyce (1952), doi:10.1098/rsta.1952.0006, linearly interpolated", mm.column_width)?;
            writeln!(csv, "T,Z_simulated,Z_experiment")?;
            for &(t, z) in &normalised {
                let e = reference::interpolate(&experiment, t)
                    .map_or(String::new(), |v| format!("{v}"));
                writeln!(csv, "{t},{z},{e}")?;
            }
            Ok(())
        })
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
        let png = dir.join(format!("{}_martin_moyce.png", probe.name));
        line_chart(
            &png,
            &format!(
                "Dam-break surge front: {} vs Martin & Moyce (1952)",
                loaded.name
            ),
            "T = t √(2g/a)",
            "Z = z / a",
            &[
                Series {
                    label: "isph",
                    points: &normalised,
                    style: Style::Line,
                },
                Series {
                    label: "Martin & Moyce (1952)",
                    points: &experiment,
                    style: Style::Points,
                },
            ],
        )
        .with_context(|| format!("cannot write {}", png.display()))?;
    }
    Ok(())
}
