//! `plunge study`: runs of a scene set and their report (Markdown + PNG).
pub mod cost;
pub mod paper;
pub mod plot;
pub mod series;
