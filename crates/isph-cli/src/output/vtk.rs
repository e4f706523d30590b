//! VTK XML output of particle data: one `.vtu` file per frame and a `.pvd` collection that
//! ParaView opens as a time series.
//!
//! Why hand-written: vtkio, the only Rust VTK writer (last stable release 2021, newest a 2023
//! release candidate), builds the whole file as an in-memory base64 string and has no
//! "appended raw" mode; in the project's dependency study it was about 15x slower and 32 %
//! larger than appended raw output on 1 M particles. The subset needed here (points, one
//! vertex cell per point, per-point arrays) is small enough to write directly.
//!
//! The writers are units-agnostic: values are stored exactly as given (bit-for-bit), so the
//! files carry whatever unit system the case uses.

use super::{write_atomically, Durability};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// One named per-particle array, stored in the `.vtu` point data.
///
/// `F64` arrays hold `components` values per point, interleaved (`[x0, y0, z0, x1, ...]` for a
/// 3-component vector); the other kinds hold one value per point.
pub enum PointArray<'a> {
    /// `Float64` array with `components` values per point.
    F64 {
        /// Array name shown in ParaView.
        name: &'a str,
        /// Values per point (1 for a scalar, 3 for a vector).
        components: usize,
        /// `components * n_points` values, point-major.
        data: &'a [f64],
    },
    /// `Int32` scalar per point.
    I32 {
        /// Array name shown in ParaView.
        name: &'a str,
        /// One value per point.
        data: &'a [i32],
    },
    /// `UInt8` scalar per point.
    U8 {
        /// Array name shown in ParaView.
        name: &'a str,
        /// One value per point.
        data: &'a [u8],
    },
    /// `UInt64` scalar per point.
    U64 {
        /// Array name shown in ParaView.
        name: &'a str,
        /// One value per point.
        data: &'a [u64],
    },
}

impl PointArray<'_> {
    /// Describes the array's appended block, checking its length against `n_points`.
    fn block(&self, n_points: usize) -> io::Result<Block<'_>> {
        let (name, ty, components, len, size) = match self {
            Self::F64 {
                name,
                components,
                data,
            } => (*name, "Float64", *components, data.len(), 8),
            Self::I32 { name, data } => (*name, "Int32", 1, data.len(), 4),
            Self::U8 { name, data } => (*name, "UInt8", 1, data.len(), 1),
            Self::U64 { name, data } => (*name, "UInt64", 1, data.len(), 8),
        };
        if components == 0 || len != components * n_points {
            let msg = format!("array {name:?}: {len} values for {n_points} points x {components}");
            return Err(io::Error::new(io::ErrorKind::InvalidInput, msg));
        }
        Ok(Block::new(name, ty, components, len * size))
    }

    fn write_data(&self, w: &mut impl Write) -> io::Result<()> {
        match self {
            Self::F64 { data, .. } => data.iter().try_for_each(|v| w.write_all(&v.to_ne_bytes())),
            Self::I32 { data, .. } => data.iter().try_for_each(|v| w.write_all(&v.to_ne_bytes())),
            Self::U8 { data, .. } => w.write_all(data),
            Self::U64 { data, .. } => data.iter().try_for_each(|v| w.write_all(&v.to_ne_bytes())),
        }
    }
}

/// One block of the appended section, as declared by its `DataArray` tag.
struct Block<'a> {
    name: &'a str,
    ty: &'static str,
    components: usize,
    bytes: usize,
}

impl<'a> Block<'a> {
    fn new(name: &'a str, ty: &'static str, components: usize, bytes: usize) -> Self {
        Self {
            name,
            ty,
            components,
            bytes,
        }
    }

    fn tag(&self, offset: usize) -> String {
        let (ty, name, comps) = (self.ty, escape(self.name), self.components);
        format!(
            "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" \
             format=\"appended\" offset=\"{offset}\"/>\n"
        )
    }

    /// Writes the UInt64 byte count that precedes the block's data.
    fn write_len(&self, w: &mut impl Write) -> io::Result<()> {
        w.write_all(&(self.bytes as u64).to_ne_bytes())
    }
}

/// Writes `points` and `arrays` as a VTK XML unstructured grid (`.vtu`) at `path`.
///
/// Each point gets one `VTK_VERTEX` cell so that ParaView renders it directly. Points always
/// have 3 components (pass z = 0 in 2D). All data (points, Int64 connectivity and offsets,
/// UInt8 cell types, then the arrays in order) goes in one `AppendedData` section in raw
/// binary, native byte order, each block preceded by its UInt64 byte count
/// (`header_type="UInt64"`). Values are stored bit-for-bit, whatever their units. The file is
/// written to `<path>.tmp` and renamed into place, so an interrupted run never leaves a
/// truncated frame. Fails with `InvalidInput`, writing nothing, if an array's length does not
/// match the number of points.
pub fn write_vtu(path: &Path, points: &[[f64; 3]], arrays: &[PointArray<'_>]) -> io::Result<()> {
    let n = points.len();
    let geometry = [
        Block::new("Points", "Float64", 3, 24 * n),
        Block::new("connectivity", "Int64", 1, 8 * n),
        Block::new("offsets", "Int64", 1, 8 * n),
        Block::new("types", "UInt8", 1, n),
    ];
    let data: Vec<Block> = arrays
        .iter()
        .map(|a| a.block(n))
        .collect::<io::Result<_>>()?;
    let (mut tags, mut offset) = (Vec::new(), 0);
    for b in geometry.iter().chain(&data) {
        tags.push(b.tag(offset));
        offset += 8 + b.bytes;
    }
    let order = if cfg!(target_endian = "little") {
        "LittleEndian"
    } else {
        "BigEndian"
    };
    write_atomically(path, Durability::Rename, |w| {
        write!(
            w,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
             byte_order=\"{order}\" header_type=\"UInt64\">\n<UnstructuredGrid>\n\
             <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n\
             <PointData>\n{}</PointData>\n<Points>\n{}</Points>\n\
             <Cells>\n{}</Cells>\n</Piece>\n</UnstructuredGrid>\n\
             <AppendedData encoding=\"raw\">\n_",
            tags[4..].concat(),
            tags[0],
            tags[1..4].concat(),
        )?;
        geometry[0].write_len(w)?;
        points
            .as_flattened()
            .iter()
            .try_for_each(|v| w.write_all(&v.to_ne_bytes()))?;
        geometry[1].write_len(w)?; // cell i is point i ...
        (0..n as i64).try_for_each(|i| w.write_all(&i.to_ne_bytes()))?;
        geometry[2].write_len(w)?; // ... and ends at connectivity entry i + 1
        (1..=n as i64).try_for_each(|i| w.write_all(&i.to_ne_bytes()))?;
        geometry[3].write_len(w)?;
        w.write_all(&vec![1u8; n])?; // VTK_VERTEX
        for (array, block) in arrays.iter().zip(&data) {
            block.write_len(w)?;
            array.write_data(w)?;
        }
        write!(w, "\n</AppendedData>\n</VTKFile>\n")
    })
}

/// A ParaView collection file (`.pvd`): the list of (time, frame file) pairs of a run.
///
/// Times are written exactly as given (shortest round-trip decimal), in whatever unit the run
/// uses. Every [`push`](Self::push) rewrites the whole file atomically (temp file in the same
/// folder, then rename), so an interrupted run always leaves a valid collection of the frames
/// written so far.
pub struct PvdCollection {
    path: PathBuf,
    frames: Vec<(f64, String)>,
}

impl PvdCollection {
    /// Creates an empty collection that will be written to `path` (nothing is written yet).
    pub fn new(path: PathBuf) -> Self {
        Self {
            path,
            frames: Vec::new(),
        }
    }

    /// A collection that already lists `frames` (time, file name), as a restarted run takes
    /// it over; nothing is written until the next [`PvdCollection::push`].
    pub fn resume(path: PathBuf, frames: Vec<(f64, String)>) -> Self {
        Self { path, frames }
    }

    /// The frames listed so far: time \[s\] and file name.
    pub fn frames(&self) -> &[(f64, String)] {
        &self.frames
    }

    /// Appends a frame at `time` and rewrites the `.pvd`. `file_name` is stored as given and
    /// must be relative to the `.pvd`'s folder (e.g. `"frame_000042.vtu"`). Fails with
    /// `InvalidInput` (adding nothing) if `time` is not finite; on a write error the frame stays
    /// listed and the previous `.pvd` is left intact until the next successful `push`.
    pub fn push(&mut self, time: f64, file_name: &str) -> io::Result<()> {
        if !time.is_finite() {
            let msg = format!("frame {file_name:?}: time {time} is not finite");
            return Err(io::Error::new(io::ErrorKind::InvalidInput, msg));
        }
        self.frames.push((time, file_name.to_owned()));
        write_atomically(&self.path, Durability::Rename, |w| {
            writeln!(w, "<?xml version=\"1.0\"?>")?;
            writeln!(
                w,
                "<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>"
            )?;
            for (t, file) in &self.frames {
                let file = escape(file);
                writeln!(
                    w,
                    "<DataSet timestep=\"{t:?}\" part=\"0\" file=\"{file}\"/>"
                )?;
            }
            writeln!(w, "</Collection>\n</VTKFile>")
        })
    }
}

/// Escapes a string for use inside a double-quoted XML attribute.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    /// A fresh, empty folder under the system temp dir.
    fn scratch_dir(tag: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap();
        let name = format!("isph-vtk-{tag}-{}-{}", std::process::id(), nanos.as_nanos());
        let dir = std::env::temp_dir().join(name);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn file_names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    }

    /// Value of attribute `key` in an XML tag.
    fn attr<'t>(tag: &'t str, key: &str) -> &'t str {
        let start = tag
            .find(&format!(" {key}=\""))
            .unwrap_or_else(|| panic!("{key} in {tag}"));
        let rest = &tag[start + key.len() + 3..];
        &rest[..rest.find('"').unwrap()]
    }

    /// (name, type, components, data bytes) of one `DataArray`, read back from a file.
    type ReadBlock = (String, String, usize, Vec<u8>);

    /// A parsed `.vtu`: the XML header and its `DataArray`s in header order.
    fn read_vtu(path: &Path) -> (String, Vec<ReadBlock>) {
        let bytes = fs::read(path).unwrap();
        let marker = b"<AppendedData encoding=\"raw\">\n_";
        let at = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .unwrap();
        let header = String::from_utf8(bytes[..at].to_vec()).unwrap();
        let data = &bytes[at + marker.len()..];
        let mut arrays = Vec::new();
        let mut end = 0;
        for tag in header.split("<DataArray").skip(1) {
            let offset: usize = attr(tag, "offset").parse().unwrap();
            let len = u64::from_le_bytes(data[offset..offset + 8].try_into().unwrap()) as usize;
            let block = data[offset + 8..offset + 8 + len].to_vec();
            end = end.max(offset + 8 + len);
            let comps = attr(tag, "NumberOfComponents").parse().unwrap();
            arrays.push((
                attr(tag, "Name").into(),
                attr(tag, "type").into(),
                comps,
                block,
            ));
        }
        assert_eq!(
            &data[end..],
            b"\n</AppendedData>\n</VTKFile>\n",
            "blocks tile the data"
        );
        (header, arrays)
    }

    fn words<const N: usize>(block: &[u8]) -> impl Iterator<Item = [u8; N]> + '_ {
        assert_eq!(block.len() % N, 0);
        block.chunks_exact(N).map(|c| c.try_into().unwrap())
    }

    #[test]
    fn vtu_round_trips_every_value() {
        let dir = scratch_dir("vtu");
        let path = dir.join("frame.vtu");
        let points = [
            [0.0, 1.0, 0.0],
            [-2.5, 1e-300, 0.0],
            [f64::MAX, -0.0, 3.25],
            [0.1, 0.2, 0.3],
            [7.0, -7.0, 1e9],
        ];
        let velocity: Vec<f64> = (0..15).map(|i| (i as f64 - 7.0) / 3.0).collect();
        let pressure = [101325.0, -1.5, f64::MIN_POSITIVE, 5e-324, f64::NAN];
        let kind = [0, 1, -1, i32::MAX, i32::MIN];
        let flag = [0, 1, 2, 254, 255];
        let id = [0, 1, 42, 1 << 40, u64::MAX];
        let arrays = [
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
            PointArray::U8 {
                name: "flag",
                data: &flag,
            },
            PointArray::U64 {
                name: "id",
                data: &id,
            },
        ];
        write_vtu(&path, &points, &arrays).unwrap();
        assert_eq!(file_names(&dir), ["frame.vtu"], "temp file renamed away");

        let (header, blocks) = read_vtu(&path);
        let root = &header[header.find("<VTKFile").unwrap()..];
        assert_eq!(attr(root, "type"), "UnstructuredGrid");
        assert_eq!(attr(root, "header_type"), "UInt64");
        assert_eq!(attr(root, "byte_order"), "LittleEndian"); // tests run on x86 / ARM
        let piece = &header[header.find("<Piece").unwrap()..];
        assert_eq!(
            (attr(piece, "NumberOfPoints"), attr(piece, "NumberOfCells")),
            ("5", "5")
        );
        let layout: Vec<_> = blocks
            .iter()
            .map(|b| (b.0.as_str(), b.1.as_str(), b.2))
            .collect();
        assert_eq!(
            layout,
            [
                ("velocity", "Float64", 3),
                ("pressure", "Float64", 1),
                ("kind", "Int32", 1),
                ("flag", "UInt8", 1),
                ("id", "UInt64", 1),
                ("Points", "Float64", 3),
                ("connectivity", "Int64", 1),
                ("offsets", "Int64", 1),
                ("types", "UInt8", 1),
            ]
        );
        let f64_bits = |b: &[u8]| words(b).map(u64::from_le_bytes).collect::<Vec<_>>();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let i64s = |b: &[u8]| words(b).map(i64::from_le_bytes).collect::<Vec<_>>();
        assert_eq!(f64_bits(&blocks[0].3), bits(&velocity));
        assert_eq!(
            f64_bits(&blocks[1].3),
            bits(&pressure),
            "NaN and subnormals bit-exact"
        );
        assert_eq!(
            words(&blocks[2].3)
                .map(i32::from_le_bytes)
                .collect::<Vec<_>>(),
            kind
        );
        assert_eq!(blocks[3].3, flag);
        assert_eq!(
            words(&blocks[4].3)
                .map(u64::from_le_bytes)
                .collect::<Vec<_>>(),
            id
        );
        assert_eq!(f64_bits(&blocks[5].3), bits(points.as_flattened()));
        assert_eq!(
            i64s(&blocks[6].3),
            [0, 1, 2, 3, 4],
            "connectivity: one point per cell"
        );
        assert_eq!(
            i64s(&blocks[7].3),
            [1, 2, 3, 4, 5],
            "offsets: end of each cell"
        );
        assert_eq!(blocks[8].3, [1; 5], "VTK_VERTEX cells");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn mismatched_array_is_rejected_without_leaving_files() {
        let dir = scratch_dir("bad");
        let path = dir.join("bad.vtu");
        let short = [1.0, 2.0];
        let bad = [PointArray::F64 {
            name: "v",
            components: 3,
            data: &short,
        }];
        let err = write_vtu(&path, &[[0.0; 3]], &bad).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(file_names(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pvd_lists_frames_in_order_and_leaves_no_temp_files() {
        let dir = scratch_dir("pvd");
        let mut pvd = PvdCollection::new(dir.join("run.pvd"));
        let times = [0.0, 0.1, 0.30000000000000004, 1e-7];
        let mut names = vec!["run.pvd".to_string()];
        for (i, &t) in times.iter().enumerate() {
            let name = format!("frame_{i:04}.vtu");
            write_vtu(&dir.join(&name), &[[t, 0.0, 0.0]], &[]).unwrap();
            pvd.push(t, &name).unwrap();
            names.insert(i, name);
            assert_eq!(
                file_names(&dir),
                names,
                "only finished files after frame {i}"
            );

            let text = fs::read_to_string(dir.join("run.pvd")).unwrap();
            assert!(text.starts_with("<?xml") && text.ends_with("</Collection>\n</VTKFile>\n"));
            let sets: Vec<_> = text.split("<DataSet").skip(1).collect();
            assert_eq!(sets.len(), i + 1, "one DataSet per frame pushed so far");
            for (j, set) in sets.iter().enumerate() {
                assert_eq!(
                    attr(set, "timestep").parse::<f64>().unwrap(),
                    times[j],
                    "exact time"
                );
                assert_eq!(
                    attr(set, "file"),
                    format!("frame_{j:04}.vtu"),
                    "relative name"
                );
            }
        }
        assert!(pvd.push(f64::NAN, "nan.vtu").is_err());
        assert_eq!(
            fs::read_to_string(dir.join("run.pvd"))
                .unwrap()
                .matches("<DataSet")
                .count(),
            4
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}
