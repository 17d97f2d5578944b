//! What runs on the DEM engine ([`crate::sim`]): scenario files and the system they build
//! ([`build_system`]), one driver ([`driver`]: the [`Protocol`] trait and the one time loop with
//! its sampling/snapshot schedule, energy guard and non-finite stop), the test protocols (the
//! double-shear box [`shear`], the cutting test [`cut`] with its tools, kinematics and fracture
//! modes, and a free run), parameter sweeps as plans plus a runner ([`sweep`]) and calibration
//! ([`calibrate`]).
//!
//! Above the renderer and the scorer in the crate's dependency graph: a cut's face is rendered by
//! [`crate::render`] and scored by [`crate::section`], the same code as photos.

pub mod bend;
pub mod calibrate;
pub mod cut;
pub mod dem_model;
pub mod driver;
pub(crate) mod scenario;
mod setup;
pub mod shear;
pub mod sweep;
pub mod tension;

pub use calibrate::{
    calibrate, calibrate_joint, rewrite_strengths, scaled, Adjust, Calibration, CalibrationOptions,
    Iteration, JointCalibration, JointStep, JointTarget,
};
pub use cut::{run_cut, CutConfig, CutFixture, CutResult, FaceConfig};
pub use driver::{
    drive, particles_inside_tools, Control, EnergyGuard, Progress, ProgressThrottle, Protocol,
    RunOptions, RunStats, RunStatus, Schedule,
};
pub use scenario::{
    build_system, tool_material, Axis, BendConfig, BondPairConfig, BondsConfig, Built, ClampConfig,
    ClampEnds, ClampRegion, ContactLawKind, ContactPairConfig, ContactsConfig, GeometryConfig,
    GeometryFormat, MaterialsConfig, OutputConfig, Scenario, ScenarioFile, ShearConfig,
    SimulationConfig, WallConfig, WallShape, FINE_MATERIAL_NAMES, TOOL_MATERIAL_NAME,
};
pub use setup::{
    check_runnable, preflight, prepare, Estimate, Prepared, Test, MAX_STEPS_UNCONFIRMED,
    PARTICLE_STEPS_PER_THREAD_S,
};
pub use shear::{
    add_shear_fixture, force_table, run, speed_check, write_results, ForceSample, ForceTest,
    RunResult, ShearFixture, SpeedCheck,
};
