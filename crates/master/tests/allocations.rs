//! Steady-state stepping allocates nothing: neither the master's loop
//! (propagation, doStep calls, sampling the results; serial or parallel)
//! nor any of the four FMUs' calls per step (fmi2SetReal, fmi2DoStep,
//! fmi2GetReal/Integer/Boolean), counted with a counting global allocator.
//! The FMUs run here through the same generic C-ABI functions their shared
//! libraries export, linked in-process so that this allocator sees them.
//! The master runs fmu/rig.ssp (tests/run.sh builds it); its FMUs allocate
//! through their own libraries, not counted here, which is what the first
//! test is for.

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;
use std::ffi::CString;
use std::path::PathBuf;

use fmi2_export::ffi::{self, CallbackFunctions};
use fmi2_export::variables::{Causality, Field};
use fmi2_export::Model;
use master::system::{Scheme, System};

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
fn allocations_per_step<M: Model>() -> f64 {
    let vrs = |causality: Causality, of_type: fn(&Field<M>) -> bool| -> Vec<u32> {
        let table = M::variables();
        (0..table.len()).filter(|&k| table[k].causality == causality && of_type(&table[k].field)).map(|k| k as u32 + 1).collect()
    };
    let inputs = vrs(Causality::Input, |f| matches!(f, Field::Real(_)));
    let outputs = vrs(Causality::Output, |f| matches!(f, Field::Real(_)));
    let integers = vrs(Causality::Output, |f| matches!(f, Field::Integer(_)));
    let booleans = vrs(Causality::Output, |f| matches!(f, Field::Boolean(_)));
    let name = CString::new("probe").unwrap();
    let guid = CString::new(fmi2_export::model_description::guid::<M>()).unwrap();
    let functions = CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let ok = 0;
    unsafe {
        let c = ffi::instantiate::<M>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &functions, 0, 0);
        assert!(!c.is_null(), "{} instantiates", M::INFO.identifier);
        assert_eq!(ffi::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), ok);
        assert_eq!(ffi::enter_initialization_mode::<M>(c), ok);
        assert_eq!(ffi::exit_initialization_mode::<M>(c), ok);
        let mut start = vec![0.0; inputs.len()];
        assert_eq!(ffi::get_real::<M>(c, inputs.as_ptr(), inputs.len(), start.as_mut_ptr()), ok);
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
            assert_eq!(ffi::set_real::<M>(c, inputs.as_ptr(), inputs.len(), u.as_ptr()), ok);
            assert_eq!(ffi::do_step::<M>(c, k as f64 * H, H, 1), ok, "{} steps", M::INFO.identifier);
            assert_eq!(ffi::get_real::<M>(c, outputs.as_ptr(), outputs.len(), y.as_mut_ptr()), ok);
            assert_eq!(ffi::get_integer::<M>(c, integers.as_ptr(), integers.len(), yi.as_mut_ptr()), ok);
            assert_eq!(ffi::get_boolean::<M>(c, booleans.as_ptr(), booleans.len(), yb.as_mut_ptr()), ok);
        }
        let per_step = (allocations() - before) as f64 / 2000.0;
        ffi::free_instance::<M>(c);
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

#[test]
fn the_masters_step_loop_does_not_allocate() {
    let ssp = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fmu/rig.ssp");
    for (scheme, threads) in [(Scheme::Jacobi, 1), (Scheme::GaussSeidel, 1), (Scheme::Jacobi, 2)] {
        let system = System::load(&ssp, false, 3).expect("built rig");
        system.initialize(0.0, &[], &[], None).expect("initializes");
        system.set_threads(threads);
        let mut row = Vec::with_capacity(system.columns().len());
        let (mut k, mut before, mut after) = (0, 0, 0);
        // Past step 4096, where parallel stepping spreads the instances anew.
        let ended = system.run(0.0, H, 1.0, scheme, &[], None, |_, sys| {
            // Sample the results every step, as `master run` does by default.
            sys.sample(&mut row)?;
            k += 1;
            if k == 100 {
                before = allocations();
            }
            after = allocations();
            Ok(())
        });
        assert!(matches!(ended, master::system::Ended::Completed), "{scheme:?}");
        let per_step = (after - before) as f64 / (k - 100) as f64;
        println!("{scheme:?} on {threads} thread(s): {per_step} allocations per step over {} steps", k - 100);
        assert_eq!(per_step, 0.0, "{scheme:?} on {threads} thread(s)");
    }
}
