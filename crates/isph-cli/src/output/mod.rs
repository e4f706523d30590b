//! Output writers: VTK particle files, CSV tables written a whole row at a time, plots, and
//! the atomic replacement of a file that every writer of a whole file uses.

pub mod csv;
pub mod plot;
pub mod vtk;

use anyhow::Context;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// How far [`write_atomically`] makes sure a file is complete before it takes its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// The rename alone: a killed process leaves the old file or the new one, whole.
    Rename,
    /// The data synced to the disk before the rename (checkpoints): a whole file after a
    /// power loss too.
    Sync,
}

/// Writes through a buffered temp file `<path>.tmp`, then renames it over `path`: `path`
/// always holds either its old contents or the complete new ones. On error the temp file is
/// removed and `path` is untouched.
pub fn write_atomically(
    path: &Path,
    durability: Durability,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = File::create(&tmp).and_then(|file| {
        let mut w = BufWriter::with_capacity(1 << 20, file);
        body(&mut w)?;
        w.flush()?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        if durability == Durability::Sync {
            file.sync_all()?;
        }
        drop(file);
        fs::rename(&tmp, path)
    });
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The entries of `dir` as (file name, path), names that are not UTF-8 left out; an absent
/// folder has none. Errors name the folder.
pub fn folder_entries(dir: &Path) -> anyhow::Result<Vec<(String, PathBuf)>> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot list {}", dir.display())),
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot list {}", dir.display()))?;
        if let Some(name) = entry.file_name().to_str() {
            found.push((name.to_string(), entry.path()));
        }
    }
    Ok(found)
}
