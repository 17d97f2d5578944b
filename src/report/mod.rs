//! `cutface report`: one self-contained HTML page (inline SVG figures, embedded overlays, no
//! network) from any mix of a scores table, a `compare` JSON, a `validate` folder and a sweep.
//!
//! [`load`] reads an input and tells its kind from its content; [`build`] is a pure function
//! from the loaded inputs to the page; the CLI writes it with [`crate::table::write_atomic`].

pub mod html;
mod inputs;
mod page;
pub mod svg;

pub use inputs::{
    embed_overlays, load, sha256_hex, Figure, Hashes, Input, Overlay, Scores, Sweep, Validate,
};
pub use page::{build, metric_label, Provenance};
