//! Statistics (issue 3): cross-checks against scipy.stats / statsmodels on shared vectors,
//! `compare` on generated tables through the library and the real binary, bad input, plots.

mod cli;
mod crosscheck;
mod reference;
mod units;
