//! Parameter sweeps of the cutting test: any numeric scenario parameter (`blade_angle_deg`,
//! `cut.rpm`, `bonds.el_el.normal_strength_pa`, ...) over a range or a list; several swept
//! parameters make a grid; several scenario files (e.g. the modular and the conventional tool)
//! join one sweep, each swept over the parameters it has. Runs go in parallel, each into its
//! own folder; a finished run (its `result.json` matches the run's configuration) is skipped
//! when the sweep is run again. One results table (conditions + forces + fracture + face
//! scores), one scores table of every rendered face, and the figures of [`figures`].
//!
//! [`plan`] expands the axes into fingerprinted runs, [`runner`] runs them, [`figures`] draws
//! from the merged results.

mod figures;
pub mod plan;
pub mod runner;

pub use plan::{expand, fingerprint, resolve_key, set_parameter, Case, SweepAxis};
pub use runner::{run_sweep, CaseReport, SweepOptions, SweepReport, RESULT_JSON};
