//! ParaView output: VTK XML unstructured grids (`.vtu`) and the PVD collection that indexes
//! them as a time series.
//!
//! The format is the VTK file-format document's XML `UnstructuredGrid`: points as `Float64`,
//! one `VTK_VERTEX` cell per point (so every ParaView representation shows them), and point
//! data arrays, each stored `format="binary"`: base64 of a `UInt64` byte count followed by
//! the little-endian values. A PVD file lists `(timestep, part, file)` triples; parts
//! separate fluid and boundary so ParaView shows them as two blocks.

use std::io::Write;
use std::path::{Path, PathBuf};

use base64::Engine;

use crate::error::Error;
use crate::points::{PointCloud, write_atomic};

/// Writes `cloud` as a VTU file at `path` (atomically).
pub fn write_vtu(path: &Path, cloud: &PointCloud) -> Result<(), Error> {
    cloud.check()?;
    write_atomic(path, |out| {
        let n = cloud.len();
        writeln!(out, "<?xml version=\"1.0\"?>")?;
        writeln!(
            out,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\">"
        )?;
        writeln!(out, "  <UnstructuredGrid>")?;
        writeln!(
            out,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
        )?;
        writeln!(out, "      <PointData>")?;
        for (name, values) in &cloud.scalars {
            data_array(out, "Float64", name, 1, &f64_bytes(values.iter().copied()))?;
        }
        for (name, values) in &cloud.vectors {
            data_array(
                out,
                "Float64",
                name,
                3,
                &f64_bytes(values.iter().flatten().copied()),
            )?;
        }
        for (name, values) in &cloud.tensors {
            data_array(
                out,
                "Float64",
                name,
                9,
                &f64_bytes(values.iter().flatten().copied()),
            )?;
        }
        for (name, values) in &cloud.integers {
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            data_array(out, "UInt32", name, 1, &bytes)?;
        }
        writeln!(out, "      </PointData>")?;
        writeln!(out, "      <Points>")?;
        data_array(
            out,
            "Float64",
            "Points",
            3,
            &f64_bytes(cloud.points.iter().flatten().copied()),
        )?;
        writeln!(out, "      </Points>")?;
        writeln!(out, "      <Cells>")?;
        let ids: Vec<u8> = (0..n as i64).flat_map(|k| k.to_le_bytes()).collect();
        data_array(out, "Int64", "connectivity", 1, &ids)?;
        let offsets: Vec<u8> = (1..=n as i64).flat_map(|k| k.to_le_bytes()).collect();
        data_array(out, "Int64", "offsets", 1, &offsets)?;
        // VTK_VERTEX = 1.
        data_array(out, "UInt8", "types", 1, &vec![1u8; n])?;
        writeln!(out, "      </Cells>")?;
        writeln!(out, "    </Piece>")?;
        writeln!(out, "  </UnstructuredGrid>")?;
        writeln!(out, "</VTKFile>")
    })
}

fn f64_bytes(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(f64::to_le_bytes).collect()
}

fn data_array(
    out: &mut impl Write,
    kind: &str,
    name: &str,
    components: usize,
    bytes: &[u8],
) -> std::io::Result<()> {
    let mut block = Vec::with_capacity(8 + bytes.len());
    block.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    block.extend_from_slice(bytes);
    let encoded = base64::engine::general_purpose::STANDARD.encode(&block);
    writeln!(
        out,
        "        <DataArray type=\"{kind}\" Name=\"{}\" NumberOfComponents=\"{components}\" \
         format=\"binary\">",
        xml_escape(name)
    )?;
    writeln!(out, "          {encoded}")?;
    writeln!(out, "        </DataArray>")
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One dataset of a PVD series.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// Simulated time.
    pub time: f64,
    /// Part (0 fluid, 1 boundary).
    pub part: u32,
    /// The file, relative to the PVD file.
    pub file: PathBuf,
}

/// A PVD collection: the time-series index ParaView opens.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PvdSeries {
    /// The datasets, in the order written.
    pub entries: Vec<PvdEntry>,
}

impl PvdSeries {
    /// Writes the index (atomically).
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        write_atomic(path, |out| {
            writeln!(out, "<?xml version=\"1.0\"?>")?;
            writeln!(
                out,
                "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
            )?;
            writeln!(out, "  <Collection>")?;
            for e in &self.entries {
                writeln!(
                    out,
                    "    <DataSet timestep=\"{}\" group=\"\" part=\"{}\" file=\"{}\"/>",
                    e.time,
                    e.part,
                    xml_escape(&e.file.to_string_lossy())
                )?;
            }
            writeln!(out, "  </Collection>")?;
            writeln!(out, "</VTKFile>")
        })
    }
}
