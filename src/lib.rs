//! cutface scores the cut faces of crop stalks (first: leek / Chinese chive) from
//! stereo-microscope images, renders simulated (DEM) fracture faces into sections scored by the
//! same code, simulates the cut with a bonded-particle DEM, compares tool groups statistically,
//! and holds physical models against measurements.
//!
//! The data flow (see `docs/design.md`): image → [`section::score`] → [`profile::Profile`] →
//! [`roughness`] → scores [`table::Table`].
#![deny(missing_docs)]

pub mod batch;
#[cfg(test)]
mod doc_defaults;
pub mod error;
pub mod experiment;
pub mod limits;
pub mod manifest;
pub mod model;
pub mod plot;
pub mod profile;
pub mod render;
pub mod report;
pub mod roughness;
pub mod safe_out;
pub mod scores;
pub mod section;
pub mod sim;
pub mod stats;
pub mod synth;
pub mod table;
pub mod union_find;
pub mod validate;

pub use error::{Error, Result};
