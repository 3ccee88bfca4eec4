//! Parallel Jacobi stepping gives bitwise the serial results, on both rigs,
//! through the timed windows (the first, and the one at step 4096 that
//! spreads the instances anew) and the thread hand-offs; and a system reset
//! (fmi2Reset) runs again as it ran first, as the rig's studies rely on. Needs fmu/rig.ssp and fmu/rig-long.ssp (tests/run.sh builds them).

use std::path::PathBuf;

use master::observer::{Ended, Flow, Observer};
use master::run::{Run, Settings};
use master::system::System;
use master::Error;

/// Every sample's bits.
#[derive(Default)]
struct Rows(Vec<Vec<u64>>);

impl Observer for Rows {
    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        self.0.push(std::iter::once(t).chain(values.iter().copied()).map(f64::to_bits).collect());
        Ok(Flow::Continue)
    }
}

fn run(system: &System, stop: f64, threads: usize) -> Vec<Vec<u64>> {
    let settings = Settings { stop_time: Some(stop), step: Some(2e-4), threads, ..Default::default() };
    let mut rows = Rows::default();
    let report = Run::new(system, &settings).unwrap().execute(system, &mut [&mut rows]).unwrap();
    assert!(matches!(report.ended, Ended::Completed), "on {threads} threads");
    rows.0
}

fn rows(ssp: &str, threads: usize) -> Vec<Vec<u64>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu").join(ssp);
    run(&System::load(&path, false, 3).expect("built rig"), 1.0, threads)
}

#[test]
fn parallel_stepping_is_bitwise_serial() {
    for ssp in ["rig.ssp", "rig-long.ssp"] {
        let serial = rows(ssp, 1);
        assert_eq!(serial.len(), 5001);
        for threads in [2, 3, 6] {
            let parallel = rows(ssp, threads);
            let first = serial.iter().zip(&parallel).position(|(a, b)| a != b);
            assert_eq!(first, None, "{ssp} on {threads} threads differs from serial from row {first:?}");
            assert_eq!(serial.len(), parallel.len());
        }
    }
}

#[test]
fn a_reset_system_runs_again_bitwise_the_same() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu/rig.ssp");
    let system = System::load(&path, false, 3).expect("built rig");
    let first = run(&system, 0.3, 1);
    system.reset().expect("every instance resets");
    assert!(first == run(&system, 0.3, 1), "the second run differs");
}
