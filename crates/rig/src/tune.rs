//! `rig tune`: the pole/zero design at the operating point (DESIGN §3.4).
//! The co-simulated rig runs PZ at the equal gain on the study's 1 Hz
//! command until it has settled; the plant's poles are fitted at the
//! settled period-mean chamber pressures and piston position; PZ runs again
//! with those poles, until they move by less than 1 %, at most 10 times.

use std::path::Path;

use cylinder::{CylinderParams, ThermalModel};
use master::system::System;
use master::Error;

use crate::plant::{fitted_poles_at, rounded, OperatingPoint, PlantPoles};
use crate::study::{run_case, Case, CONTROLLERS};
use crate::variants::Variant;

/// Poles that move by less than this between rounds are tuned.
pub const CONVERGED: f64 = 0.01;
pub const MAX_ROUNDS: usize = 10;

/// One round of the tuning: the poles PZ ran with, and what it settled at.
#[derive(Debug, Clone)]
pub struct Round {
    pub poles: PlantPoles,
    pub operating: OperatingPoint,
    pub e_rms: f64,
}

/// The tuned poles of a variant and chamber model, with the rounds taken.
#[derive(Debug, Clone)]
pub struct Tuned {
    pub variant: Variant,
    pub thermal_model: ThermalModel,
    pub poles: PlantPoles,
    pub rounds: Vec<Round>,
}

pub fn tune(systems: &Path, variant: Variant, thermal_model: ThermalModel, kp: f64) -> Result<Tuned, Error> {
    tune_length(systems, variant, variant.tube_length(), thermal_model, kp)
}

/// Tunes a variant's rig with both tubes of `length`.
pub fn tune_length(systems: &Path, variant: Variant, length: f64, thermal_model: ThermalModel, kp: f64) -> Result<Tuned, Error> {
    let system = System::load(&systems.join(format!("{}.ssp", variant.name())), false, 3)?;
    let cylinder = CylinderParams { thermal_model, ..CylinderParams::DEFAULT };
    let tube = tube::TubeParams { length, ..tube::TubeParams::DEFAULT };
    let pz = CONTROLLERS[2];
    let mut poles = rounded(crate::plant::fitted_poles(&cylinder, &tube));
    let mut rounds = Vec::new();
    for round in 0..MAX_ROUNDS {
        if round > 0 {
            system.reset().map_err(|e| Error::new(e.to_string()))?;
        }
        let mut case = Case::on(variant, pz, 1.0, kp).with_tubes(length, poles);
        case.extra.push(("cylinder.thermal_model".into(), (thermal_model as i32).to_string()));
        let measured = run_case(&system, &case)?;
        let next = rounded(fitted_poles_at(&cylinder, &tube, measured.operating));
        rounds.push(Round { poles, operating: measured.operating, e_rms: measured.e_rms });
        let moved = ((next.omega - poles.omega) / poles.omega).abs().max(((next.zeta - poles.zeta) / poles.zeta).abs());
        poles = next;
        if moved < CONVERGED {
            return Ok(Tuned { variant, thermal_model, poles, rounds });
        }
    }
    Err(Error::new(format!(
        "the poles of {} still moved by more than {} % after {MAX_ROUNDS} rounds: {rounds:?}",
        variant.name(),
        CONVERGED * 100.0
    )))
}
