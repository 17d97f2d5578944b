//! DEM fracture faces rendered as microscope sections: particle readers ([`io`]), the retained
//! stalk ([`fragment`]), the orthographic side view ([`view`]) with exact disc coverage and the
//! exact top envelope ([`raster`]); the image is then scored by the same `section` code as
//! photos.

pub mod batch;
pub mod face;
pub mod fragment;
mod grid;
pub mod io;
pub mod raster;
pub mod rows;
pub mod view;

pub use batch::{BatchParams, FaceResult};
pub use face::{
    face_particle_size_um, picture, pieces, render_piece, resolvable_ra_c_um, Look, Piece,
    FLAT_CUT_RA_C_UM_PER_MM2,
};
pub use fragment::{retained, Axis, End, Fragment, FragmentParams, Loose, Pieces};
pub use io::{
    open_particles, read_bonds, read_particles, Bond, FileId, Format, ParticleSnapshot,
    ReadOptions, TimestepSel,
};
pub use rows::{cut_id, face_row, failed_row, sample_name, RowSource, FACE_COLUMNS};
pub use view::{View, ViewParams};
