//! Synthetic sections with ground truth: the appearance model (shared with the DEM renderer)
//! and the generator of microscope-like photos from a known face profile; a second, physical
//! appearance family ([`optics`]) and the broadened set drawn over hard conditions ([`family`]).

pub mod appearance;
pub mod family;
pub mod generate;
pub mod optics;
pub mod write;

pub use appearance::{render, Appearance, Coverage, Mark, Plate};
pub use family::{broad_params, issue_params, Condition, CONDITIONS, ISSUE_CASES};
pub use generate::{generate, DefectPlan, PlateChoice, Section, SynthParams, TrueDefects, Truth};
pub use optics::Optics;
pub use write::{encode, write_section, Format};
