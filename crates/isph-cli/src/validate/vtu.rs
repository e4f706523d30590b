//! Reads back a particle frame written by [`crate::output::vtk::write_vtu`] (appended raw
//! binary, UInt64 block headers, native byte order): only what a snapshot plot needs.

use anyhow::{bail, Context, Result};
use isph::math::Real;
use std::path::{Path, PathBuf};

/// The fluid particles of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Positions (x, y) \[m\].
    pub positions: Vec<(Real, Real)>,
    /// Pressures \[Pa\].
    pub pressure: Vec<Real>,
}

/// The last `particles_NNNNN.vtu` frame in `dir` (by name), if any.
pub fn last_frame(dir: &Path) -> Result<Option<PathBuf>> {
    let mut frames: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("particles_") && n.ends_with(".vtu"))
        })
        .collect();
    frames.sort();
    Ok(frames.pop())
}

/// Value of attribute `name` in an XML tag's text.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// The data bytes of the appended block of the `DataArray` called `name`, with its type.
fn block<'a>(header: &str, appended: &'a [u8], name: &str) -> Result<(&'a [u8], String)> {
    let tag = header
        .split("<DataArray")
        .skip(1)
        .find(|t| attribute(t, "Name") == Some(name))
        .with_context(|| format!("no DataArray `{name}`"))?;
    let ty = attribute(tag, "type").unwrap_or_default().to_string();
    let offset: usize = attribute(tag, "offset")
        .and_then(|o| o.parse().ok())
        .with_context(|| format!("DataArray `{name}` has no offset"))?;
    let len_bytes = appended
        .get(offset..offset + 8)
        .with_context(|| format!("DataArray `{name}`: offset beyond the data"))?;
    let len = u64::from_ne_bytes(len_bytes.try_into()?) as usize;
    let data = appended
        .get(offset + 8..offset + 8 + len)
        .with_context(|| format!("DataArray `{name}`: block truncated"))?;
    Ok((data, ty))
}

fn f64s(bytes: &[u8]) -> Vec<Real> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_ne_bytes(c.try_into().unwrap_or_default()))
        .collect()
}

/// Reads the fluid particles (`kind` = 0) of a `.vtu` frame.
pub fn read_frame(path: &Path) -> Result<Frame> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .with_context(|| format!("{}: no appended raw data", path.display()))?;
    let underscore = bytes[at..]
        .iter()
        .position(|&b| b == b'_')
        .with_context(|| format!("{}: no `_` before the appended data", path.display()))?;
    let header = std::str::from_utf8(&bytes[..at])
        .with_context(|| format!("{}: header is not UTF-8", path.display()))?;
    let native = if cfg!(target_endian = "little") {
        "LittleEndian"
    } else {
        "BigEndian"
    };
    if !header.contains(&format!("byte_order=\"{native}\"")) {
        bail!(
            "{}: not written in this machine's byte order",
            path.display()
        );
    }
    let appended = &bytes[at + underscore + 1..];
    let read = |name: &str, want: &str| -> Result<&[u8]> {
        let (data, ty) =
            block(header, appended, name).with_context(|| format!("{}", path.display()))?;
        if ty != want {
            bail!("{}: `{name}` is {ty}, expected {want}", path.display());
        }
        Ok(data)
    };
    let points = f64s(read("Points", "Float64")?);
    let pressure = f64s(read("pressure", "Float64")?);
    let kind: Vec<i32> = read("kind", "Int32")?
        .chunks_exact(4)
        .map(|c| i32::from_ne_bytes(c.try_into().unwrap_or_default()))
        .collect();
    let n = pressure.len();
    if points.len() != 3 * n || kind.len() != n {
        bail!("{}: array lengths disagree", path.display());
    }
    let fluid = (0..n).filter(|&i| kind[i] == 0);
    Ok(Frame {
        positions: fluid
            .clone()
            .map(|i| (points[3 * i], points[3 * i + 1]))
            .collect(),
        pressure: fluid.map(|i| pressure[i]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::vtk::{write_vtu, PointArray};

    #[test]
    fn reads_back_what_the_writer_wrote() {
        let dir = std::env::temp_dir().join(format!("isph-vtu-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let points = [[0.1, 0.2, 0.0], [0.3, 0.4, 0.0], [0.5, -0.1, 0.0]];
        let pressure = [10.0, 20.0, 30.0];
        let kind = [0, 0, 1];
        let velocity = [0.0; 9];
        for name in ["particles_00000.vtu", "particles_00001.vtu"] {
            write_vtu(
                &dir.join(name),
                &points,
                &[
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
                    PointArray::I32 {
                        name: "kind",
                        data: &kind,
                    },
                ],
            )
            .unwrap();
        }
        let last = last_frame(&dir).unwrap().unwrap();
        assert!(last.ends_with("particles_00001.vtu"));
        let frame = read_frame(&last).unwrap();
        assert_eq!(
            frame.positions,
            [(0.1, 0.2), (0.3, 0.4)],
            "wall particle dropped"
        );
        assert_eq!(frame.pressure, [10.0, 20.0]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
