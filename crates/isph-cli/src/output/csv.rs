//! CSV tables that never hold a partial row: each row is formatted in memory and handed to the
//! operating system in one write, and a write that fails part-way (a full disk) is cut back to
//! the last whole row before the error is reported.
//!
//! A process killed between two rows leaves every row before it whole, as the file's length
//! only ever moves from one row's end to the next. (A kill inside the kernel's copy of a row
//! that straddles two pages of the page cache could in principle stop between them; rows are
//! a few hundred bytes, and a restart cuts the file back to its checkpoint's length anyway.)

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// A CSV file written a whole row at a time.
#[derive(Debug)]
pub struct RowFile {
    path: PathBuf,
    file: File,
    /// Bytes of whole rows in the file.
    len: u64,
    row: String,
}

impl RowFile {
    /// Creates (or empties) `path` and writes the `header` row.
    pub fn create(path: &Path, header: &str) -> io::Result<Self> {
        let file = File::create(path)?;
        let mut f = Self {
            path: path.to_path_buf(),
            file,
            len: 0,
            row: String::with_capacity(1024),
        };
        f.row.push_str(header);
        f.end_row()?;
        Ok(f)
    }

    /// Opens `path` to append after its first `len` bytes, cutting off whatever follows (the
    /// rows a restarted run writes again). Fails if the file is shorter than `len`.
    pub fn resume(path: &Path, len: u64) -> io::Result<Self> {
        let file = OpenOptions::new().read(true).append(true).open(path)?;
        let have = file.metadata()?.len();
        if have < len {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!("{have} bytes, the checkpoint needs its first {len}"),
            ));
        }
        file.set_len(len)?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            len,
            row: String::with_capacity(1024),
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes of whole rows written so far.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether nothing has been written (not even a header).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends `value` to the row being built (`,`-separated after the first).
    pub fn field(&mut self, value: impl std::fmt::Display) {
        if !self.row.is_empty() {
            self.row.push(',');
        }
        // Writing into a String cannot fail.
        let _ = write!(self.row, "{value}");
    }

    /// The row being built, to format into directly (`write!(f.buffer(), …)`).
    pub fn buffer(&mut self) -> &mut String {
        &mut self.row
    }

    /// Writes the row built so far, with its newline, in one write. On an error the file is
    /// cut back to its last whole row, and the error names the file.
    pub fn end_row(&mut self) -> io::Result<()> {
        self.row.push('\n');
        let result = self.file.write_all(self.row.as_bytes());
        let n = self.row.len() as u64;
        self.row.clear();
        match result {
            Ok(()) => {
                self.len += n;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                Err(io::Error::new(
                    e.kind(),
                    format!(
                        "cannot append a row to {}: {e} (the file keeps its {} bytes of whole rows)",
                        self.path.display(),
                        self.len
                    ),
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("isph-csv-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("t.csv")
    }

    #[test]
    fn rows_are_appended_whole_and_a_resume_cuts_back_to_a_length() {
        let path = temp("resume");
        let mut f = RowFile::create(&path, "time,a").unwrap();
        f.field(0.5);
        f.field(1);
        f.end_row().unwrap();
        let after_first = f.len();
        f.field(1.0);
        f.field(2);
        f.end_row().unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "time,a\n0.5,1\n1,2\n"
        );
        drop(f);
        let mut g = RowFile::resume(&path, after_first).unwrap();
        g.field(0.75);
        g.field(3);
        g.end_row().unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "time,a\n0.5,1\n0.75,3\n"
        );
        assert!(
            RowFile::resume(&path, 10_000).is_err(),
            "a file shorter than asked"
        );
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn a_full_disk_leaves_whole_rows_and_names_the_file() {
        // /dev/full accepts the open and fails every write with ENOSPC.
        let Ok(file) = OpenOptions::new().write(true).open("/dev/full") else {
            return;
        };
        let mut f = RowFile {
            path: PathBuf::from("/dev/full"),
            file,
            len: 0,
            row: String::new(),
        };
        f.field("x");
        let e = f.end_row().unwrap_err();
        assert!(e.to_string().contains("/dev/full"), "{e}");
        assert_eq!(f.len(), 0);
    }
}
