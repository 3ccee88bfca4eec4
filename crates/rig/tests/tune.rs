//! The tuned poles that the SSPs ship are what tuning finds again, and it
//! converges: PZ's poles at the operating point of each rig (DESIGN §3.4).
//! Needs fmu/rig.ssp and fmu/rig-long.ssp (tests/run.sh builds them).

use std::path::PathBuf;

use cylinder::ThermalModel;
use rig::tune::{tune, CONVERGED};
use rig::variants::Variant;

#[test]
fn tuning_finds_the_shipped_poles_at_the_operating_point() {
    let systems = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu");
    for variant in Variant::ALL {
        let tuned = tune(&systems, variant, ThermalModel::Energy, controller::ControllerParams::DEFAULT.kp).expect("converges");
        let shipped = variant.poles();
        println!("{}: tuned {:?} in {} rounds, shipped {shipped:?}", variant.name(), tuned.poles, tuned.rounds.len());
        assert!((tuned.poles.omega / shipped.omega - 1.0).abs() < CONVERGED);
        assert!((tuned.poles.zeta / shipped.zeta - 1.0).abs() < CONVERGED);
        // The settled chambers sit well above the start's 3.5 / 4.0 bar.
        let op = tuned.rounds.last().unwrap().operating;
        assert!(op.p_a > 4.5e5 && op.p_b > 5e5, "{op:?}");
    }
}
