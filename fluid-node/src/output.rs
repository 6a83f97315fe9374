//! ParaView output of the fluid: VTK XML RectilinearGrid (`.vtr`, ASCII) snapshots with
//! cell data (velocity at cell centres, pressure departure, ε) and a `.pvd` collection
//! rewritten after each snapshot, plus a centreline probe CSV.
use crate::solver::FluidSolver;
use plunge_proto::series::PvdSeries;
use std::fmt::Write as _;
use std::path::Path;

/// Snapshot series in one directory: `fluid_NNNNN.vtr` listed in `fluid.pvd`
/// ([`plunge_proto::series::PvdSeries`]).
#[derive(Debug)]
pub struct VtrSeries {
    series: PvdSeries,
}

const PREFIX: &str = "fluid_";
const EXT: &str = ".vtr";
const PVD: &str = "fluid.pvd";

impl VtrSeries {
    /// A series in `dir`; the numbered snapshots of an earlier run there are removed first,
    /// so the folder never holds snapshots its PVD does not list (issue 14).
    pub fn new(dir: impl AsRef<Path>) -> Self {
        VtrSeries {
            series: PvdSeries::new(dir.as_ref(), PREFIX, EXT, PVD),
        }
    }

    /// The series of a run restarted from a checkpoint, whose PVD listed `entries`: later
    /// snapshots are removed and the PVD lists these again.
    pub fn resume(dir: impl AsRef<Path>, entries: Vec<(f64, String)>) -> std::io::Result<Self> {
        PvdSeries::resume(dir.as_ref(), PREFIX, EXT, PVD, entries)
            .map(|series| VtrSeries { series })
    }

    /// The snapshots written (time, file name), for a checkpoint.
    pub fn entries(&self) -> &[(f64, String)] {
        self.series.entries()
    }

    /// Write a snapshot of `s` and update `fluid.pvd`.
    pub fn write(&mut self, s: &FluidSolver) -> std::io::Result<()> {
        let name = self.series.next_name();
        std::fs::write(self.series.dir().join(&name), snapshot_xml(s))?;
        self.series.push(s.time, name)
    }
}

/// The VTR document of the current state.
pub fn snapshot_xml(s: &FluidSolver) -> String {
    let g = s.cfg.grid;
    let [nx, ny, nz] = g.n;
    let mut x = String::new();
    let _ = write!(
        x,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <RectilinearGrid WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\">\n    <Piece Extent=\"0 {nx} 0 {ny} 0 {nz}\">\n      <CellData Vectors=\"velocity\" Scalars=\"pressure\">\n"
    );
    x.push_str("        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let v = [0, 1, 2].map(|a| s.centre_velocity(a, i, j, k));
                let _ = writeln!(x, "{:.9e} {:.9e} {:.9e}", v[0], v[1], v[2]);
            }
        }
    }
    x.push_str("        </DataArray>\n        <DataArray type=\"Float64\" Name=\"pressure\" format=\"ascii\">\n");
    for v in &s.phi {
        let _ = writeln!(x, "{v:.9e}");
    }
    x.push_str("        </DataArray>\n        <DataArray type=\"Float64\" Name=\"void_fraction\" format=\"ascii\">\n");
    for v in &s.eps {
        let _ = writeln!(x, "{v:.9e}");
    }
    x.push_str("        </DataArray>\n      </CellData>\n      <Coordinates>\n");
    for a in 0..3 {
        let _ = writeln!(
            x,
            "        <DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
            ["x", "y", "z"][a]
        );
        for i in 0..=g.n[a] {
            let _ = writeln!(x, "{:.9e}", g.origin[a] + i as f64 * g.h[a]);
        }
        x.push_str("        </DataArray>\n");
    }
    x.push_str("      </Coordinates>\n    </Piece>\n  </RectilinearGrid>\n</VTKFile>\n");
    x
}

/// CSV of the x-velocity along the vertical line through the middle of the box
/// (`z,u_x` at cell centres), the cavity's centreline.
pub fn centreline_csv(s: &FluidSolver) -> String {
    let g = s.cfg.grid;
    let (i, j) = (g.n[0] / 2, g.n[1] / 2);
    let mut out = String::from("z,u_x\n");
    for k in 0..g.n[2] {
        let z = g.origin[2] + (k as f64 + 0.5) * g.h[2];
        let _ = writeln!(out, "{z:.9e},{:.9e}", s.u[0][g.f(0, i, j, k)]);
    }
    out
}

/// Header of `layers.csv`.
pub const LAYERS_HEADER: &str = "t,k,z,void_fraction,pressure,velocity_z";

/// One row per horizontal cell layer k: its height, the mean ε, the mean pressure departure
/// ρφ (Pa) and the mean vertical velocity at the cell centres (a vertical line probe of
/// layer averages: the pressure drop across a bed, a fluidisation curve).
pub fn layer_rows(s: &FluidSolver, density: f64) -> String {
    let g = s.cfg.grid;
    let [nx, ny, nz] = g.n;
    let n = (nx * ny) as f64;
    let mut out = String::new();
    for k in 0..nz {
        let (mut e, mut p, mut w) = (0.0, 0.0, 0.0);
        for j in 0..ny {
            for i in 0..nx {
                let c = g.c(i, j, k);
                e += s.eps[c];
                p += s.phi[c];
                w += s.centre_velocity(2, i, j, k);
            }
        }
        let z = g.origin[2] + (k as f64 + 0.5) * g.h[2];
        let _ = writeln!(
            out,
            "{:.9e},{k},{z:.6e},{:.9e},{:.9e},{:.9e}",
            s.time,
            e / n,
            density * p / n,
            w / n
        );
    }
    out
}
