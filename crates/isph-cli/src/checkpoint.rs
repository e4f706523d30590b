//! Checkpoint files: what a restarted run continues from (README, "Checkpoint and restart").
//!
//! A checkpoint is `<out>/checkpoints/checkpoint_<step>.isph`: the magic line
//! [`MAGIC`], the format version (u32, little-endian), the payload's length (u64) and the
//! payload, a [`CheckpointFile`] in postcard's serde encoding (a compact binary format whose
//! wire format is fixed at its 1.0). It is written to a temporary name, synced, and renamed,
//! so a checkpoint that carries its final name is complete. It holds the simulation's
//! state ([`isph::simulation::Checkpoint`]), the run loop's counters, the lengths the CSV
//! tables had, and the resolved case it was run from.

use crate::output::{write_atomically, Durability};
use anyhow::{bail, Context, Result};
use isph::math::Real;
use isph::simulation::Checkpoint;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// First bytes of every checkpoint file.
pub const MAGIC: &[u8; 16] = b"isph checkpoint\n";

/// Version of the payload's layout; raised whenever [`CheckpointFile`] or anything it holds
/// changes, so that an older file is refused rather than misread.
pub const FORMAT_VERSION: u32 = 2;

/// The folder of a run's checkpoints, under its output folder.
pub const FOLDER: &str = "checkpoints";

/// What the run loop needs besides the simulation to go on as if it had never stopped.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LoopState {
    /// Time of the next output frame \[s\].
    pub next_output: Real,
    /// Frames written (the next frame's number).
    pub frame: usize,
    /// Simulated time at which the next checkpoint falls due \[s\].
    pub next_checkpoint: Real,
    /// Steps whose PPE solve missed its tolerance so far.
    pub unconverged_steps: usize,
    /// Wall-clock time of the stepping so far \[s\].
    pub wall_seconds: Real,
    /// Bytes of whole rows in `probes.csv`, `diagnostics.csv` and `bodies.csv` (if written).
    pub csv_lengths: [Option<u64>; 3],
    /// The frames `particles.pvd` listed: time \[s\] and file name.
    pub pvd_frames: Vec<(Real, String)>,
    /// The probe rows so far (time and values), for the end-of-run products.
    pub probe_rows: Vec<(Real, Vec<Real>)>,
    /// The `bodies.csv` rows so far.
    pub body_rows: Vec<(Real, Vec<Real>)>,
}

/// The payload of a checkpoint file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointFile {
    /// Version of isph that wrote it.
    pub isph_version: String,
    /// The resolved case (`case.resolved.toml`) it was run from.
    pub case: String,
    /// The run loop's state.
    pub run: LoopState,
    /// The simulation's state.
    pub simulation: Checkpoint<2>,
}

/// The file of the checkpoint after `steps` steps.
pub fn file_name(steps: usize) -> String {
    format!("checkpoint_{steps:010}.isph")
}

/// Writes `checkpoint` into `dir` (created if missing) and deletes all but the newest `keep`
/// checkpoints there. Returns the file written.
pub fn write(dir: &Path, checkpoint: &CheckpointFile, keep: usize) -> Result<PathBuf> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the checkpoint folder {}", dir.display()))?;
    let path = dir.join(file_name(checkpoint.simulation.steps));
    let payload = postcard::to_stdvec(checkpoint)
        .with_context(|| format!("cannot encode the checkpoint {}", path.display()))?;
    write_atomically(&path, Durability::Sync, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&FORMAT_VERSION.to_le_bytes())?;
        w.write_all(&(payload.len() as u64).to_le_bytes())?;
        w.write_all(&payload)
    })
    .with_context(|| format!("cannot write the checkpoint {}", path.display()))?;
    let all = list(dir)?;
    for (_, old) in all.iter().rev().skip(keep.max(1)) {
        std::fs::remove_file(old)
            .with_context(|| format!("cannot delete the old checkpoint {}", old.display()))?;
    }
    Ok(path)
}

/// The complete checkpoints in `dir`, oldest first, with their step counts (temporary files
/// of an interrupted write are not listed). An absent folder has none.
pub fn list(dir: &Path) -> Result<Vec<(usize, PathBuf)>> {
    let mut found: Vec<(usize, PathBuf)> = crate::output::folder_entries(dir)?
        .into_iter()
        .filter_map(|(name, path)| {
            let step = name
                .strip_prefix("checkpoint_")?
                .strip_suffix(".isph")?
                .parse::<usize>()
                .ok()?;
            Some((step, path))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// The checkpoint `--restart PATH` names: PATH itself if it is a file; else the newest in
/// `PATH/checkpoints` (an output folder) or in PATH (a checkpoint folder).
pub fn locate(path: &Path) -> Result<PathBuf> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    if !path.is_dir() {
        bail!(
            "--restart {}: no such checkpoint file or output folder",
            path.display()
        );
    }
    for dir in [path.join(FOLDER), path.to_path_buf()] {
        if let Some((_, newest)) = list(&dir)?.pop() {
            return Ok(newest);
        }
    }
    bail!(
        "--restart {}: no checkpoint in {} (was output.checkpoint_interval set?)",
        path.display(),
        path.join(FOLDER).display()
    )
}

/// Reads a checkpoint file, refusing one of another format version or isph version.
pub fn read(path: &Path) -> Result<CheckpointFile> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read the checkpoint {}", path.display()))?;
    let fail =
        |why: String| anyhow::anyhow!("{} is not a usable checkpoint: {why}", path.display());
    if bytes.len() < 28 || &bytes[..16] != MAGIC {
        return Err(fail("it does not start as an isph checkpoint does".into()));
    }
    let version = u32::from_le_bytes(bytes[16..20].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(fail(format!(
            "its format version is {version}, this isph reads version {FORMAT_VERSION}; continue it with the isph that wrote it"
        )));
    }
    let len = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
    if bytes.len() as u64 != 28 + len {
        return Err(fail(format!(
            "{} bytes of payload announced, {} present (truncated or damaged)",
            len,
            bytes.len() - 28
        )));
    }
    let file: CheckpointFile =
        postcard::from_bytes(&bytes[28..]).map_err(|e| fail(format!("cannot decode it ({e})")))?;
    let here = env!("CARGO_PKG_VERSION");
    if file.isph_version != here {
        return Err(fail(format!(
            "it was written by isph {}, this is isph {here}",
            file.isph_version
        )));
    }
    Ok(file)
}

/// The parts of a case a restart may change: how long it runs, what it writes, and the time
/// step and solver settings (to step past a failure more carefully). With any of them changed
/// the restarted run is no longer the uninterrupted one, but it is the same flow.
pub const CHANGEABLE: [&str; 5] = ["end_time", "output_interval", "output", "time", "solver"];

/// Whether a checkpoint's case and the case of a restart describe the same flow: equal resolved
/// cases except for the [`CHANGEABLE`] keys. Returns the first differing key otherwise.
pub fn same_run(saved: &str, now: &str) -> std::result::Result<(), String> {
    let strip = |text: &str| -> std::result::Result<toml::Table, String> {
        let mut t: toml::Table = text.parse().map_err(|e| format!("{e}"))?;
        for key in CHANGEABLE {
            t.remove(key);
        }
        Ok(t)
    };
    let (a, b) = (strip(saved)?, strip(now)?);
    if a == b {
        return Ok(());
    }
    let key = first_difference(&a, &b, "");
    Err(key)
}

fn first_difference(a: &toml::Table, b: &toml::Table, prefix: &str) -> String {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for k in keys {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) if x != y => {
                return first_difference(x, y, &name)
            }
            (x, y) if x != y => return name,
            _ => {}
        }
    }
    prefix.to_string()
}
