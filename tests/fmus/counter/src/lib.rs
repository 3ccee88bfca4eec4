//! A test FMU for the master: y integrates u; a step ending after fail_at
//! returns fmi2Error, one reaching stop_at ends the simulation (fmi2Discard
//! with fmi2Terminated). Hostile on request: a step ending after nan_at
//! gives y = NaN with fmi2OK, after crash_at kills the process with
//! SIGSEGV, after abort_at aborts it (SIGABRT), after hang_at never returns.

use fmi2_export::{real, Context, DefaultExperiment, ModelInfo, StaticModel, StepEnd, Variable};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Counter {
    u: f64,
    y: f64,
    fail_at: f64,
    stop_at: f64,
    nan_at: f64,
    crash_at: f64,
    abort_at: f64,
    hang_at: f64,
}

type Var = Variable<Counter>;

static VARIABLES: [Variable<Counter>; 8] = [
    Var::input("u", real!(Counter, u), 1.0).describe("Rate"),
    Var::output("y", real!(Counter, y)).describe("Integral of u").depends_on(&[]),
    Var::parameter("fail_at", real!(Counter, fail_at), 1e9).unit("s").describe("A step ending after this fails"),
    Var::parameter("stop_at", real!(Counter, stop_at), 1e9).unit("s").describe("A step ending after this ends the run"),
    Var::parameter("nan_at", real!(Counter, nan_at), 1e9)
        .unit("s")
        .describe("A step ending after this gives y = NaN with fmi2OK"),
    Var::parameter("crash_at", real!(Counter, crash_at), 1e9)
        .unit("s")
        .describe("A step ending after this kills the process (SIGSEGV)"),
    Var::parameter("abort_at", real!(Counter, abort_at), 1e9).unit("s").describe("A step ending after this aborts the process"),
    Var::parameter("hang_at", real!(Counter, hang_at), 1e9).unit("s").describe("A step ending after this never returns"),
];

impl StaticModel for Counter {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "counter",
        "Test FMU: integrates u; fails at fail_at, ends the simulation at stop_at",
        "1",
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.01 },
        1,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        self.y = 0.0;
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        if t + h > self.fail_at + 1e-12 {
            return Err(format!("told to fail after t = {}", self.fail_at));
        }
        let end = t + h;
        if end > self.crash_at + 1e-12 {
            // The default action, not the host's handler (Rust's own returns
            // from a raised SIGSEGV): the process dies here.
            // SAFETY: setting a default action and raising a signal are always sound; the point is the crash.
            unsafe {
                libc::signal(libc::SIGSEGV, libc::SIG_DFL);
                libc::raise(libc::SIGSEGV);
            }
        }
        if end > self.abort_at + 1e-12 {
            std::process::abort();
        }
        if end > self.hang_at + 1e-12 {
            // Hang: the point of this parameter.
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        self.y += self.u * h;
        if end > self.nan_at + 1e-12 {
            self.y = f64::NAN;
            return Ok(StepEnd::Continue);
        }
        if t + h >= self.stop_at - 1e-12 {
            return Ok(StepEnd::Terminate(format!("told to stop at t = {}", self.stop_at)));
        }
        Ok(StepEnd::Continue)
    }
}

fmi2_export::export_fmu!(Counter);
