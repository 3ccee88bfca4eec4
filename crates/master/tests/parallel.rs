//! Parallel Jacobi stepping gives bitwise the serial results, on both rigs,
//! through the timed windows (the first, and the one at step 4096 that
//! spreads the instances anew) and the thread hand-offs; and a system reset
//! (fmi2Reset) runs again as it ran first, as `master experiment` relies
//! on. Needs fmu/rig.ssp and fmu/rig-long.ssp (tests/run.sh builds them).

use std::path::PathBuf;

use master::system::{Ended, Scheme, System};

fn rows(ssp: &str, threads: usize) -> Vec<Vec<u64>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu").join(ssp);
    let system = System::load(&path, false, 3).expect("built rig");
    system.initialize(0.0, &[], &[], None).expect("initializes");
    system.set_threads(threads);
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let ended = system.run(0.0, 2e-4, 1.0, Scheme::Jacobi, &[], None, |t, sys| {
        sys.sample(&mut row)?;
        rows.push(std::iter::once(t).chain(row.iter().copied()).map(f64::to_bits).collect());
        Ok(())
    });
    assert!(matches!(ended, Ended::Completed), "{ssp} on {threads} threads");
    rows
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
    let run = |system: &System| {
        system.initialize(0.0, &[], &[], None).expect("initializes");
        let (mut rows, mut row) = (Vec::new(), Vec::new());
        let ended = system.run(0.0, 2e-4, 0.3, Scheme::Jacobi, &[], None, |_, sys| {
            sys.sample(&mut row)?;
            rows.push(row.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            Ok(())
        });
        assert!(matches!(ended, Ended::Completed));
        rows
    };
    let first = run(&system);
    system.reset().expect("every instance resets");
    assert!(first == run(&system), "the second run differs");
}
