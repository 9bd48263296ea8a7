//! The `sph` command's library: from a case file to a running, monomorphised simulation
//! ([`driver::build`]), the run loop with its output ([`run::run`]), and the checks `sph
//! check` prints ([`plan`]).
//!
//! The case chooses dimension, precision and kernel; these are resolved once at start-up
//! into one `Simulation<R, D, _, K, ..>` type (16 in all). The formulation
//! ([`formulation::AnyFormulation`]), the neighbour finder and the boundary model are
//! enums whose methods run once per particle or per rate evaluation, never per pair.

pub mod driver;
pub mod formulation;
pub mod interpolation;
pub mod plot;
pub mod render;
pub mod report;
pub mod run;
pub mod score;
pub mod setup;
pub mod study;

use sph_io::Case;

/// Errors of the command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A case file, output or checkpoint problem.
    #[error(transparent)]
    Io(#[from] sph_io::Error),
    /// Bad geometry or parameters found while setting up.
    #[error("setting up the case: {0}")]
    Setup(String),
    /// The scheme refused the input or blew up.
    #[error(transparent)]
    Scheme(#[from] sph_schemes::Error),
    /// The run blew up; the state it reached was written as the last frame.
    #[error(
        "{error} (particle {particle} is id {id} in the output files; the state at the \
         blow-up is the last frame)"
    )]
    BlowUp {
        /// The scheme's error.
        error: sph_schemes::Error,
        /// The particle's current index.
        particle: usize,
        /// Its id in the output.
        id: u32,
    },
    /// Standard output could not be written; a closed pipe (`sph check CASE | head -1`) is
    /// not reported, the reader has what it wanted.
    #[error("writing to standard output: {0}")]
    Stdout(std::io::Error),
    /// The case needs more memory than the machine has.
    #[error(
        "the case needs about {needed} of memory and {available} is available; \
         coarsen fluid.dx or pass --force"
    )]
    Memory {
        /// Estimated need.
        needed: String,
        /// Available now.
        available: String,
    },
}

impl From<sph_core::Error> for CliError {
    fn from(e: sph_core::Error) -> Self {
        CliError::Setup(e.to_string())
    }
}

/// Reads a case with overrides; returns it and its effective text (for checkpoints).
pub fn read_case(path: &std::path::Path, set: &[String]) -> Result<(Case, String), CliError> {
    let case = Case::read_with(path, set)?;
    let text = std::fs::read_to_string(path).map_err(|e| sph_io::Error::file(path, e))?;
    let text = sph_io::apply_overrides(&text, &path.display().to_string(), set)?;
    Ok((case, text))
}

/// Bytes in a human unit.
pub fn bytes(n: u64) -> String {
    let n = n as f64;
    if n >= 1e9 {
        format!("{:.1} GB", n / 1e9)
    } else if n >= 1e6 {
        format!("{:.1} MB", n / 1e6)
    } else {
        format!("{:.0} kB", n / 1e3)
    }
}

/// The memory the system has available now (`MemAvailable` of `/proc/meminfo`), if known.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuses a case whose estimate exceeds the available memory, before anything is
/// allocated.
pub fn check_memory(case: &Case, force: bool) -> Result<(), CliError> {
    let need = case.estimate()?.memory_bytes;
    match available_memory() {
        Some(have) if need > have && !force => Err(CliError::Memory {
            needed: bytes(need),
            available: bytes(have),
        }),
        _ => Ok(()),
    }
}

/// What `sph check` reports of a case.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The estimate from the geometry.
    pub estimate: sph_io::Estimate,
    /// Fluid particles generated.
    pub fluid_particles: usize,
    /// Boundary contributors placed.
    pub boundary_points: usize,
    /// The first step size.
    pub first_dt: f64,
    /// Steps to the end time at the first step size.
    pub steps_estimate: f64,
    /// Reference sound speed.
    pub sound_speed: f64,
}

/// Builds the case (particles, walls, one rate evaluation) without stepping it.
pub fn plan(case: &Case) -> Result<Plan, CliError> {
    let estimate = case.estimate()?;
    let mut driver = driver::build(case)?;
    let first_dt = driver.next_dt()?;
    Ok(Plan {
        estimate,
        fluid_particles: driver.fluid_count(),
        boundary_points: driver.boundary_count(),
        first_dt,
        steps_estimate: case.simulation.end_time / first_dt,
        sound_speed: case.sound_speed(),
    })
}
