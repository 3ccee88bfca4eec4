//! The bundled co-simulation master: imports any FMI 2.0 Co-Simulation FMU
//! ([`fmu`], [`instance`]), reads SSP 1.0 systems of them ([`ssp`]), couples
//! and steps them ([`system`]), and writes results ([`run`], [`plot`]).

pub mod experiment;
pub mod fmu;
pub mod input;
pub mod instance;
pub mod parallel;
pub mod plot;
pub mod run;
pub mod ssp;
pub mod system;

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
