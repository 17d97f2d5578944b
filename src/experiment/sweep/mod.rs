//! Parameter sweeps of the cutting test: any numeric scenario parameter (`blade_angle_deg`,
//! `cut.rpm`, `bonds.el_el.normal_strength_pa`, ...) over a range or a list; several swept
//! parameters make a grid; several scenario files (e.g. the modular and the conventional tool)
//! join one sweep, each swept over the parameters it has. Runs go in parallel, each into its
//! own folder; a finished run (its `result.json` matches the run's configuration) is skipped
//! when the sweep is run again. One results table (conditions + forces + fracture + face
//! scores), one scores table of every rendered face, and the figures of [`figures`].
//!
//! [`plan`] expands the axes into fingerprinted runs and writes them down as a [`Plan`] file
//! that can be split into shards; [`runner`] runs all of a plan or a shard's share into the
//! run store of [`store`] (also the run cache, keyed by the full scenario's fingerprint);
//! [`runner::merge`] and [`figures`] build the tables and figures from the stored runs;
//! [`slurm`] writes a plan as a Slurm job array with a dependent merge job.
//! `docs/cluster.md` has the workflow on a Slurm cluster.

mod figures;
pub mod plan;
pub mod runner;
pub mod slurm;
pub mod store;

pub use plan::{
    expand, fingerprint, from_value, full_value, get_number, matching_keys, resolve_key,
    scenario_fingerprint, set_number, set_parameter, Case, Plan, PlannedRun, Selection, SweepAxis,
    PLAN_FORMAT,
};
pub use runner::{
    condition_summary, merge, run_cases, run_one, run_sweep, store_run, CaseReport, RunProgress,
    SweepOptions, SweepReport, SEED_KEY, SUMMARY_CSV,
};
pub use slurm::{job_script, SlurmOptions};
pub use store::{find_cached, RESULT_JSON, TIMING_COLUMNS};
