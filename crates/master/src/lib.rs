//! The bundled co-simulation engine: a general FMI 2.0 Co-Simulation
//! importer. A system is read into a typed [`spec::SystemSpec`] (an SSP
//! `.ssd`/`.ssp`, or one `.fmu`), built into a [`system::System`] of
//! instances and connections, and run by a [`run::Run`] while
//! [`observer::Observer`]s watch: the CSV writer ([`results`]), the plotter
//! ([`plot`]) and a study's [`observer::Metric`]s. The `master` CLI is one
//! client of it; it knows no particular model.

pub mod archive;
pub mod clock;
pub mod fmu;
pub mod input;
pub mod instance;
pub mod isolate;
pub mod observer;
pub mod parallel;
pub mod plot;
pub mod results;
pub mod run;
pub mod shared;
pub mod spec;
pub mod study;
pub mod system;
pub mod value;

/// An error for the user: what went wrong, in words.
#[derive(Debug, Clone, PartialEq)]
pub struct Error(pub String);

impl Error {
    pub fn new(message: impl Into<String>) -> Self {
        Error(message.into())
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}
