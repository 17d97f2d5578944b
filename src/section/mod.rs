//! The section pipeline (design.md, "The method"): image → crop → Gaussian σ = 5 px → colour
//! channel → Otsu segmentation → morphology → column scanline → [`Profile`](crate::profile::Profile)
//! → roughness and failure modes, with the robustness stages of docs/scoring-qc.md (flat-field
//! correction fitted to the plate, per-band threshold levels, hysteresis) and the quality checks
//! ([`qc`]). One file per stage; [`score`] runs them all.

pub mod blur;
pub mod colour;
pub mod crop;
pub mod defects;
pub mod flatfield;
pub mod load;
pub mod morph;
pub mod overlay;
pub mod pipeline;
pub mod plane;
pub mod qc;
pub mod scanline;
pub mod segment;

pub use blur::BlurParams;
pub use colour::Channel;
pub use crop::{CropMode, CropParams};
pub use defects::{DefectParams, Defects};
pub use flatfield::FlatFieldParams;
pub use load::{load, Loaded};
pub use morph::MorphParams;
pub use pipeline::{score, Params, SectionScore, StageTimes};
pub use plane::CropBox;
pub use qc::{Qc, QcParams};
pub use scanline::Edge;
pub use segment::{Level, Polarity, SegmentParams};
