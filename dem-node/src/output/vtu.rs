//! ParaView particle series: one VTK XML UnstructuredGrid (`.vtu`, ASCII, one vertex cell
//! per particle) per output time and a `.pvd` collection that lists them with their times.
use crate::error::DemError;
use crate::particles::Particles;
use plunge_proto::series::PvdSeries;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `particles_NNNNN.vtu` files and keeps `particles.pvd` current after each one,
/// so a run that stops early still leaves a readable series
/// ([`plunge_proto::series::PvdSeries`]).
#[derive(Debug)]
pub struct VtuSeries {
    series: PvdSeries,
}

const PREFIX: &str = "particles_";
const EXT: &str = ".vtu";
const PVD: &str = "particles.pvd";

impl VtuSeries {
    /// A series in `dir` (created by the caller). Frames of an earlier run in `dir` are
    /// removed first, so the folder never holds frames its PVD does not list (issue 14).
    pub fn new(dir: impl AsRef<Path>) -> Self {
        VtuSeries {
            series: PvdSeries::new(dir.as_ref(), PREFIX, EXT, PVD),
        }
    }

    /// The series of a run restarted from a checkpoint, whose PVD listed `entries`: later
    /// frames are removed and the PVD lists these again.
    pub fn resume(dir: impl AsRef<Path>, entries: Vec<(f64, String)>) -> Result<Self, DemError> {
        let dir = dir.as_ref();
        PvdSeries::resume(dir, PREFIX, EXT, PVD, entries)
            .map(|series| VtuSeries { series })
            .map_err(|e| DemError::io(dir.join(PVD), e))
    }

    /// The frames written (time, file name), for a checkpoint.
    pub fn entries(&self) -> &[(f64, String)] {
        self.series.entries()
    }

    /// Number of frames written.
    pub fn len(&self) -> usize {
        self.series.entries().len()
    }

    /// True when no frame was written yet.
    pub fn is_empty(&self) -> bool {
        self.series.entries().is_empty()
    }

    /// Write one frame at time `t` and update the PVD.
    pub fn write(&mut self, p: &Particles, t: f64) -> Result<(), DemError> {
        let name = self.series.next_name();
        let path = self.series.dir().join(&name);
        std::fs::write(&path, frame_xml(p)).map_err(|e| DemError::io(&path, e))?;
        self.series
            .push(t, name)
            .map_err(|e| DemError::io(self.series.pvd_path(), e))
    }
}

/// The VTU document of one frame.
pub fn frame_xml(p: &Particles) -> String {
    let n = p.len();
    let mut s = String::with_capacity(200 + n * 300);
    let _ = write!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n"
    );
    for x in &p.x {
        let _ = writeln!(s, "{:.9e} {:.9e} {:.9e}", x.x, x.y, x.z);
    }
    s.push_str("        </DataArray>\n      </Points>\n      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    scalar_array(&mut s, "id", "Int64", (0..n).map(|i| i.to_string()));
    scalar_array(&mut s, "set", "Int32", p.set.iter().map(|v| v.to_string()));
    scalar_array(
        &mut s,
        "radius",
        "Float64",
        p.radius.iter().map(|v| format!("{v:.9e}")),
    );
    vector_array(&mut s, "velocity", &p.v);
    vector_array(&mut s, "angular_velocity", &p.omega);
    vector_array(&mut s, "force", &p.force);
    s.push_str("      </PointData>\n      <Cells>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = writeln!(s, "{i}");
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = writeln!(s, "{}", i + 1);
    }
    s.push_str("        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        s.push_str("1\n");
    }
    s.push_str(
        "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n",
    );
    s
}

fn scalar_array(s: &mut String, name: &str, ty: &str, values: impl Iterator<Item = String>) {
    let _ = writeln!(
        s,
        "        <DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
    );
    for v in values {
        s.push_str(&v);
        s.push('\n');
    }
    s.push_str("        </DataArray>\n");
}

fn vector_array(s: &mut String, name: &str, values: &[crate::Vec3]) {
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for v in values {
        let _ = writeln!(s, "{:.9e} {:.9e} {:.9e}", v.x, v.y, v.z);
    }
    s.push_str("        </DataArray>\n");
}
