//! The co-simulation against the monolithic reference: how the piston
//! position error falls with the communication step (the work–precision
//! table of docs/thesis-results.md), and the 0.1 mm bound at the rig's
//! default step. Needs fmu/rig.ssp and fmu/rig-long.ssp (tests/run.sh builds them).

use std::path::PathBuf;

use controller::Mode;
use master::observer::{find, Column, Flow, Observer};
use master::run::{Run, Settings};
use master::system::System;
use master::Error;
use rig::variants::Variant;

fn systems() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu")
}

/// Keeps the piston position every `every` steps.
struct Positions {
    every: u64,
    x: usize,
    out: Vec<(f64, f64)>,
}

impl Observer for Positions {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.x = find(columns, "cylinder.x")?;
        Ok(())
    }

    fn wants(&self, step: u64, _: bool) -> bool {
        step.is_multiple_of(self.every)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        self.out.push((t, values[self.x]));
        Ok(Flow::Continue)
    }
}

/// Piston positions of the co-simulated rig at every millisecond, and the
/// wall time of the run.
fn cosim(variant: Variant, h: f64, stop: f64) -> (Vec<(f64, f64)>, f64) {
    let system = System::load(&systems().join(format!("{}.ssp", variant.name())), false, 3).expect("built rig");
    let settings = Settings { stop_time: Some(stop), step: Some(h), ..Default::default() };
    let mut positions = Positions { every: ((1e-3 / h).round() as u64).max(1), x: 0, out: Vec::new() };
    let report = Run::new(&system, &settings).unwrap().execute(&system, &mut [&mut positions]).unwrap();
    (positions.out, report.wall)
}

#[test]
fn position_error_falls_with_the_step_and_is_below_a_tenth_of_a_millimetre_at_the_default() {
    let stop = 2.0;
    for variant in Variant::ALL {
        let length = variant.tube_length();
        let p = rig::RigParams::new(variant, Mode::PZ, controller::ControllerParams::DEFAULT.kp, 1.0);
        let began = std::time::Instant::now();
        let reference = rig::reference(&p, stop, 1e-5, 5e-5);
        let reference_wall = began.elapsed().as_secs_f64();
        println!(
            "{length} m tubes, 1 Hz, PZ at Kp = {} A/m; reference (δ = 10 µs) {reference_wall:.2} s wall",
            controller::ControllerParams::DEFAULT.kp
        );
        println!("| step [ms] | max |x − x_ref| [mm] | RMS [mm] | wall [s] |");
        let mut at_default = f64::NAN;
        let mut previous = f64::INFINITY;
        for h in [8e-4, 4e-4, 2e-4, 1e-4, 5e-5] {
            let (run, wall) = cosim(variant, h, stop);
            let errors: Vec<f64> = run
                .iter()
                .map(|(t, x)| {
                    let k = (t / 5e-5).round() as usize;
                    assert!((reference[k].t - t).abs() < 1e-7);
                    (x - reference[k].x).abs()
                })
                .collect();
            let max = errors.iter().cloned().fold(0.0, f64::max);
            let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
            println!("| {} | {:.4} | {:.4} | {wall:.3} |", h * 1e3, max * 1e3, rms * 1e3);
            if h == 2e-4 {
                at_default = max;
            }
            if h <= 2e-4 {
                assert!(max < previous * 1.05, "the error must fall with the step: {max} after {previous}");
            }
            previous = max;
        }
        assert!(at_default < 1e-4, "{length} m: {at_default} m at the default step");
    }
}
