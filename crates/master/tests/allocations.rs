//! The engine's stepping loop allocates nothing in steady state: propagation,
//! doStep calls and sampling the results every step; serial, Gauss-Seidel
//! and parallel. Runs fmu/rig.ssp (tests/run.sh builds it); its FMUs
//! allocate through their own libraries, not counted here (the export
//! framework's own test counts those).

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;
use std::path::PathBuf;

use master::observer::{Ended, Flow, Observer};
use master::run::{Run, Settings};
use master::spec::Scheme;
use master::system::System;
use master::Error;

struct Counting;

thread_local! {
    // Per thread, so that tests running in parallel do not see each other.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: every method forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        Heap.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        Heap.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        Heap.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        Heap.dealloc(ptr, layout)
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Counts allocations between its 100th sample and its last.
#[derive(Default)]
struct Counter {
    samples: u64,
    before: u64,
    after: u64,
}

impl Observer for Counter {
    fn sample(&mut self, _: f64, _: &[f64]) -> Result<Flow, Error> {
        self.samples += 1;
        if self.samples == 100 {
            self.before = allocations();
        }
        self.after = allocations();
        Ok(Flow::Continue)
    }
}

#[test]
fn the_engines_step_loop_does_not_allocate() {
    let ssp = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu/rig.ssp");
    for (scheme, threads) in [(Scheme::Jacobi, 1), (Scheme::GaussSeidel, 1), (Scheme::Jacobi, 2)] {
        let system = System::load(&ssp, false, 3).expect("built rig");
        // Past step 4096, where parallel stepping spreads the instances anew.
        let settings = Settings { stop_time: Some(1.0), step: Some(2e-4), scheme: Some(scheme), threads, ..Default::default() };
        let mut counter = Counter::default();
        let report = Run::new(&system, &settings).unwrap().execute(&system, &mut [&mut counter]).unwrap();
        assert!(matches!(report.ended, Ended::Completed), "{scheme:?}");
        let per_step = (counter.after - counter.before) as f64 / (counter.samples - 100) as f64;
        println!("{scheme:?} on {threads} thread(s): {per_step} allocations per step over {} steps", counter.samples - 100);
        assert_eq!(per_step, 0.0, "{scheme:?} on {threads} thread(s)");
    }
}
