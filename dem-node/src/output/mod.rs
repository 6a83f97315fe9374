//! Outputs: ParaView particle series (VTU + PVD) and CSV time series.
pub mod csv;
pub mod vtu;
