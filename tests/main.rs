//! The one integration-test binary; each module tests one area end to end.

mod cut;
mod fuzz;
mod layout;
mod reliability;
mod render;
mod score_cli;
mod section;
mod sim;
mod stats;
mod util;
mod validate;
mod walls;
