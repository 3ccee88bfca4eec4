//! The servo-pneumatic rig, in one place: its variants, connection table and
//! SSD writer ([`variants`]), the PZ plant fit ([`plant`]) and its tuning at
//! the operating point ([`tune`], [`tuned`]), the monolithic
//! reference ([`reference`]), and the thesis study with its plots
//! ([`study`], [`plots`], [`thesis`]) and the tube-length study
//! ([`tubes`]), written as study files ([`studies`]) and run on the general
//! engine's study runner (the `master` crate), which knows nothing of the rig.

pub mod plant;
pub mod plots;
pub mod reference;
pub mod studies;
pub mod study;
pub mod thesis;
pub mod tubes;
pub mod tune;
pub mod tuned;
pub mod variants;

pub use reference::{reference, Rig, RigParams, State};
