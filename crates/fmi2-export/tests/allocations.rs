//! Steady-state stepping allocates nothing in any of the four FMUs' calls
//! per step (fmi2SetReal, fmi2DoStep, fmi2GetReal/Integer/Boolean), counted
//! with a counting global allocator. The FMUs run here through the same
//! generic C-ABI functions their shared libraries export, linked in-process
//! so that this allocator sees them.

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;
use std::ffi::CString;

use fmi2_export::abi;
use fmi2_export::fmi2_sys::CallbackFunctions;
use fmi2_export::variables::{Causality, Kind};
use fmi2_export::StaticModel;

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

const H: f64 = 2e-4;

/// Allocations over 2000 steps of one FMU, after 100 steps of warm-up, with
/// every Real input set (its start value, varied) and every Real output read.
fn allocations_per_step<M: StaticModel>() -> f64 {
    let vrs = |causality: Causality, kind: Kind| -> Vec<u32> {
        let table = M::variables();
        (0..table.len())
            .filter(|&k| table[k].causality == causality && table[k].field.kind() == kind)
            .map(|k| k as u32 + 1)
            .collect()
    };
    let inputs = vrs(Causality::Input, Kind::Real);
    let outputs = vrs(Causality::Output, Kind::Real);
    let integers = vrs(Causality::Output, Kind::Integer);
    let booleans = vrs(Causality::Output, Kind::Boolean);
    let name = CString::new("probe").unwrap();
    let guid = CString::new(fmi2_export::model_description::guid(&M::with_start_values())).unwrap();
    let functions = CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let ok = 0;
    // SAFETY: every pointer passed is a live local buffer of the length given.
    unsafe {
        let c = abi::instantiate::<M>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &functions, 0, 0);
        assert!(!c.is_null(), "{} instantiates", M::INFO.identifier);
        assert_eq!(abi::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), ok);
        assert_eq!(abi::enter_initialization_mode::<M>(c), ok);
        assert_eq!(abi::exit_initialization_mode::<M>(c), ok);
        let mut start = vec![0.0; inputs.len()];
        assert_eq!(abi::get_real::<M>(c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()), ok);
        let mut u = start.clone();
        let mut y = vec![0.0; outputs.len()];
        let (mut yi, mut yb) = (vec![0; integers.len()], vec![0; booleans.len()]);
        let mut before = 0;
        for k in 0..2100 {
            if k == 100 {
                before = allocations();
            }
            for (u, s) in u.iter_mut().zip(&start) {
                *u = s * (1.0 + 1e-3 * (k as f64 * 0.01).sin());
            }
            assert_eq!(abi::set_real::<M>(c, inputs.as_ptr(), inputs.len(), u.as_ptr()), ok);
            assert_eq!(abi::do_step::<M>(c, k as f64 * H, H, 1), ok, "{} steps", M::INFO.identifier);
            assert_eq!(abi::get_real::<M>(c, outputs.as_ptr(), outputs.len(), y.as_mut_ptr()), ok);
            assert_eq!(abi::get_integer::<M>(c, integers.as_ptr(), integers.len(), yi.as_mut_ptr()), ok);
            assert_eq!(abi::get_boolean::<M>(c, booleans.as_ptr(), booleans.len(), yb.as_mut_ptr()), ok);
        }
        let per_step = (allocations() - before) as f64 / 2000.0;
        abi::free_instance::<M>(c);
        per_step
    }
}

#[test]
fn every_fmu_steps_without_allocating() {
    let measured = [
        ("valve", allocations_per_step::<valve::fmu::ValveFmu>()),
        ("tube", allocations_per_step::<tube::fmu::TubeFmu>()),
        ("cylinder", allocations_per_step::<cylinder::fmu::CylinderFmu>()),
        ("controller", allocations_per_step::<controller::fmu::ControllerFmu>()),
    ];
    println!("allocations per step (set inputs, doStep, get outputs): {measured:?}");
    for (name, per_step) in measured {
        assert_eq!(per_step, 0.0, "{name}");
    }
}
