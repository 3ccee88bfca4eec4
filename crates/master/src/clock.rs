//! Which instance's fmi2 call is running, and since when: in memory shared
//! with a parent process (so that an isolated run's parent can name the
//! instance that killed its child), and read by a watchdog thread.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::{Duration, Instant};

use crate::shared::SharedMemory;

/// The fmi2 functions the engine calls, as the clock records them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Call {
    SetupExperiment = 1,
    EnterInitializationMode,
    ExitInitializationMode,
    GetReal,
    SetReal,
    GetInteger,
    GetBoolean,
    SetInteger,
    SetBoolean,
    SetString,
    DoStep,
    Terminate,
    Reset,
    GetFmuState,
    SetFmuState,
    SerializeFmuState,
    DeSerializeFmuState,
    SetDebugLogging,
}

impl Call {
    const ALL: [Call; 18] = [
        Call::SetupExperiment,
        Call::EnterInitializationMode,
        Call::ExitInitializationMode,
        Call::GetReal,
        Call::SetReal,
        Call::GetInteger,
        Call::GetBoolean,
        Call::SetInteger,
        Call::SetBoolean,
        Call::SetString,
        Call::DoStep,
        Call::Terminate,
        Call::Reset,
        Call::GetFmuState,
        Call::SetFmuState,
        Call::SerializeFmuState,
        Call::DeSerializeFmuState,
        Call::SetDebugLogging,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::GetReal => "fmi2GetReal",
            Call::SetReal => "fmi2SetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::DoStep => "fmi2DoStep",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::SetDebugLogging => "fmi2SetDebugLogging",
        }
    }

    /// The call of an fmi2 function's name.
    pub fn named(name: &str) -> Option<Call> {
        Call::ALL.into_iter().find(|c| c.name() == name)
    }

    fn from_code(code: u64) -> Option<Call> {
        Call::ALL.into_iter().find(|c| *c as u64 == code)
    }
}

/// One instance's slot.
#[repr(C)]
struct Slot {
    /// The running [`Call`], 0 when none.
    call: AtomicU64,
    /// Microseconds after the clock's epoch when a doStep began (plus 1); 0 when none runs.
    started: AtomicU64,
    /// The communication point of the running or last doStep (f64 bits).
    time: AtomicU64,
}

/// What is running in one instance, as another thread or process reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Running {
    pub instance: usize,
    pub call: Call,
    pub time: f64,
    /// Seconds a doStep has been running; 0 for the other calls.
    pub for_seconds: f64,
}

/// One slot per instance, in an anonymous shared mapping: a child forked
/// after the clock is made writes where its parent reads.
pub struct CallClock {
    memory: SharedMemory,
    capacity: usize,
    /// Copied into a forked child unchanged, so both read one monotonic clock.
    epoch: Instant,
    /// Whether a doStep's start is timed (for a step timeout); otherwise
    /// only marked, which saves a clock read per doStep.
    timed: std::sync::atomic::AtomicBool,
}

impl CallClock {
    /// A clock for `instances` instances (at least one slot).
    pub fn new(instances: usize) -> Result<CallClock, crate::Error> {
        let capacity = instances.max(1);
        // Zeroed memory is valid atomics: no call running.
        let memory = SharedMemory::new(capacity * std::mem::size_of::<Slot>())?;
        Ok(CallClock { memory, capacity, epoch: Instant::now(), timed: false.into() })
    }

    fn slot(&self, instance: usize) -> Option<&Slot> {
        let slots = self.memory.as_ptr() as *const Slot;
        // SAFETY: `instance` is within the `capacity` slots mapped in `new`,
        // page-aligned, and a Slot is atomics only.
        (instance < self.capacity).then(|| unsafe { &*slots.add(instance) })
    }

    fn micros(&self) -> u64 {
        self.epoch.elapsed().as_micros() as u64 + 1
    }

    /// Times every doStep from now on, for a step timeout (set before a
    /// child is forked, which copies it).
    pub fn time_steps(&self) {
        self.timed.store(true, Relaxed);
    }

    /// `instance` begins `call`; a doStep also notes its time and start.
    pub fn enter(&self, instance: usize, call: Call, time: Option<f64>) {
        if let Some(slot) = self.slot(instance) {
            if let Some(t) = time {
                slot.time.store(t.to_bits(), Relaxed);
            }
            if call == Call::DoStep {
                slot.started.store(if self.timed.load(Relaxed) { self.micros() } else { u64::MAX }, Relaxed);
            }
            slot.call.store(call as u64, Relaxed);
        }
    }

    /// The call of `instance` returned.
    pub fn leave(&self, instance: usize) {
        if let Some(slot) = self.slot(instance) {
            slot.call.store(0, Relaxed);
            slot.started.store(0, Relaxed);
        }
    }

    /// `instance` has reached communication point `t`.
    pub fn reached(&self, instance: usize, t: f64) {
        if let Some(slot) = self.slot(instance) {
            slot.time.store(t.to_bits(), Relaxed);
        }
    }

    /// The calls running now, in instance order.
    pub fn running(&self) -> Vec<Running> {
        (0..self.capacity)
            .filter_map(|instance| {
                let slot = self.slot(instance)?;
                let call = Call::from_code(slot.call.load(Relaxed))?;
                let started = slot.started.load(Relaxed);
                let for_seconds =
                    if started == 0 || started == u64::MAX { 0.0 } else { self.micros().saturating_sub(started) as f64 * 1e-6 };
                Some(Running { instance, call, time: f64::from_bits(slot.time.load(Relaxed)), for_seconds })
            })
            .collect()
    }

    /// A doStep running longer than `limit`.
    pub fn overdue(&self, limit: Duration) -> Option<Running> {
        self.running().into_iter().find(|r| r.call == Call::DoStep && r.for_seconds > limit.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forked_child_writes_where_the_parent_reads() {
        let clock = CallClock::new(3).unwrap();
        clock.time_steps();
        // SAFETY: the child only stores into the shared slots and exits at once.
        let pid = unsafe { libc::fork() };
        if pid == 0 {
            clock.enter(2, Call::DoStep, Some(0.25));
            // SAFETY: ends the child without running the parent's destructors.
            unsafe { libc::_exit(0) };
        }
        let mut status = 0;
        // SAFETY: waits for the child forked above.
        unsafe { libc::waitpid(pid, &mut status, 0) };
        let running = clock.running();
        assert_eq!(running.len(), 1);
        assert_eq!((running[0].instance, running[0].call, running[0].time), (2, Call::DoStep, 0.25));
        assert!(clock.overdue(Duration::from_secs(3600)).is_none());
        clock.leave(2);
        assert!(clock.running().is_empty());
    }
}
