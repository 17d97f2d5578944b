//! `render`: particle readers on real-tool files and malformed variants, the retained
//! fragment, and the image path checked against the exact envelope.

mod cli;
mod image_path;
mod readers;
mod resolution;
pub mod stalk;
