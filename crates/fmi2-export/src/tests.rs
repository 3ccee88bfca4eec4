//! The framework exercised on a toy model: an integrator y' = gain·u with a
//! calculated parameter and an Integer, a Boolean and a String parameter.

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use crate::instance::Phase;
use crate::model_description::{describe, guid};
use crate::variables::*;
use crate::*;

#[derive(Default, Clone, Serialize, Deserialize)]
struct Integrator {
    gain: f64,
    limit: f64,
    double_gain: f64,
    order: i32,
    enabled: bool,
    label: String,
    u: f64,
    y: f64,
}

type Var = Variable<Integrator>;

static VARIABLES: [Variable<Integrator>; 8] = [
    Var::parameter("gain", real!(Integrator, gain), 2.0).range(Range::Positive).unit("Hz"),
    Var::parameter("limit", real!(Integrator, limit), 100.0),
    Var::calculated_parameter("double_gain", real!(Integrator, double_gain)).depends_on(&["gain"]).unit("Hz"),
    Var::integer_parameter("order", |m| m.order, |m, v| m.order = v, 1, 1, 3),
    Var::boolean_parameter("enabled", |m| &mut m.enabled, true),
    Var::string_parameter("label", |m| &mut m.label, "toy"),
    Var::input("u", real!(Integrator, u), 1.0),
    Var::output("y", real!(Integrator, y)).depends_on(&["u", "gain"]),
];

const VR_GAIN: u32 = 1;
const VR_LIMIT: u32 = 2;
const VR_DOUBLE: u32 = 3;
const VR_ORDER: u32 = 4;
const VR_ENABLED: u32 = 5;
const VR_LABEL: u32 = 6;
const VR_U: u32 = 7;
const VR_Y: u32 = 8;

impl StaticModel for Integrator {
    const INFO: &'static ModelInfo = &ModelInfo::new(
        "integrator",
        "toy integrator",
        "1",
        DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
        1,
    );

    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }

    fn check_parameters(&self) -> Result<(), String> {
        if self.limit <= self.gain {
            return Err(format!("parameter \"limit\" = {} must exceed \"gain\" = {}", self.limit, self.gain));
        }
        Ok(())
    }

    fn initialize(&mut self, _ctx: &mut Context) -> Result<(), String> {
        self.double_gain = 2.0 * self.gain;
        self.y = 0.0;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _ctx: &mut Context) -> Result<StepEnd, String> {
        if !self.enabled {
            return Err("disabled".into());
        }
        self.y += self.gain * self.u * h;
        if self.y > self.limit {
            return Ok(StepEnd::Terminate(format!("y passed {}", self.limit)));
        }
        Ok(StepEnd::Continue)
    }
}

fn toy_guid() -> String {
    guid(&Integrator::with_start_values())
}

fn new_instance() -> Instance<Integrator> {
    let logger = Logger::new(None, std::ptr::null_mut(), CString::new("toy").unwrap(), true);
    Instance::new(Integrator::with_start_values(), logger, toy_guid(), None)
}

fn initialized() -> Instance<Integrator> {
    let mut inst = new_instance();
    assert_eq!(inst.call("enter", crate::instance::allowed::INSTANTIATED, |i| i.enter_initialization()), Status::Ok);
    assert_eq!(inst.call("exit", crate::instance::allowed::INITIALIZATION, |i| i.exit_initialization()), Status::Ok);
    inst
}

fn step(inst: &mut Instance<Integrator>, t: f64, h: f64) -> Status {
    inst.call("fmi2DoStep", crate::instance::allowed::DO_STEP, |i| i.do_step(t, h))
}

fn real(inst: &mut Instance<Integrator>, vr: u32) -> f64 {
    let mut v = [f64::NAN];
    assert_eq!(inst.call("get", crate::instance::allowed::GET, |i| i.get_real(&[vr], &mut v)), Status::Ok);
    v[0]
}

#[test]
fn start_values_come_from_the_table() {
    let mut inst = initialized();
    assert_eq!(real(&mut inst, VR_GAIN), 2.0);
    assert_eq!(real(&mut inst, VR_DOUBLE), 4.0);
    let mut ints = [0];
    inst.get_integer(&[VR_ORDER], &mut ints).unwrap();
    assert_eq!(ints[0], 1);
    let mut bools = [false];
    inst.get_boolean(&[VR_ENABLED], &mut bools).unwrap();
    assert!(bools[0]);
    assert_eq!(inst.get_string(&[VR_LABEL]).unwrap()[0].to_str().unwrap(), "toy");
}

#[test]
fn steps_integrate_and_land_on_t_plus_h() {
    let mut inst = initialized();
    let mut t = 0.0;
    for _ in 0..10 {
        assert_eq!(step(&mut inst, t, 0.1), Status::Ok);
        t += 0.1; // accumulates rounding, as importers do
    }
    assert!((real(&mut inst, VR_Y) - 2.0).abs() < 1e-12);
    assert_eq!(inst.time(), t - 0.1 + 0.1);
}

#[test]
fn a_step_from_the_wrong_time_is_refused() {
    let mut inst = initialized();
    assert_eq!(step(&mut inst, 0.5, 0.1), Status::Error);
    assert!(inst.logger.last_message.contains("does not match"), "{}", inst.logger.last_message);
    assert_eq!(inst.phase(), Phase::Error);
}

#[test]
fn calls_out_of_sequence_are_refused() {
    let mut inst = new_instance();
    assert_eq!(step(&mut inst, 0.0, 0.1), Status::Error);
    assert!(inst.logger.last_message.contains("illegal call sequence"));
    let mut v = [0.0];
    assert_eq!(inst.call("fmi2GetReal", crate::instance::allowed::GET, |i| i.get_real(&[VR_Y], &mut v)), Status::Error);
}

#[test]
fn nan_unknown_references_and_read_only_variables_are_refused_by_name() {
    let mut inst = initialized();
    let set = |inst: &mut Instance<Integrator>, vr: u32, v: f64| {
        inst.call("fmi2SetReal", crate::instance::allowed::SET, |i| i.set_real(&[vr], &[v]))
    };
    assert_eq!(set(&mut inst, VR_U, f64::NAN), Status::Error);
    assert!(inst.logger.last_message.contains("\"u\""), "{}", inst.logger.last_message);

    let mut inst = initialized();
    assert_eq!(set(&mut inst, 99, 1.0), Status::Error);
    assert!(inst.logger.last_message.contains("unknown value reference 99"));

    let mut inst = initialized();
    assert_eq!(set(&mut inst, VR_Y, 1.0), Status::Error);
    assert!(inst.logger.last_message.contains("\"y\"") && inst.logger.last_message.contains("cannot be set"));

    let mut inst = initialized();
    assert_eq!(set(&mut inst, VR_GAIN, 1.0), Status::Error, "fixed parameters are settable only before initialization");

    let mut inst = new_instance();
    assert_eq!(set(&mut inst, VR_ORDER, 1.0), Status::Error);
    assert!(inst.logger.last_message.contains("Integer"));
}

#[test]
fn bad_parameters_are_refused_as_set_or_at_exit_initialization() {
    // A parameter outside its own range is refused by the setter.
    let mut inst = new_instance();
    let refused = inst.set_real(&[VR_GAIN], &[-1.0]).unwrap_err();
    assert!(refused.contains("refused -1 for parameter \"gain\": it must be > 0"), "{refused}");
    // One the model's own check refuses (parameters together) fails at exit.
    let mut inst = new_instance();
    inst.set_real(&[VR_LIMIT], &[1.0]).unwrap();
    inst.enter_initialization().unwrap();
    let status = inst.call("fmi2ExitInitializationMode", crate::instance::allowed::INITIALIZATION, |i| i.exit_initialization());
    assert_eq!(status, Status::Error);
    assert!(inst.logger.last_message.contains("\"limit\""), "{}", inst.logger.last_message);
    let mut inst = new_instance();
    let refused = inst.set_integer(&[VR_ORDER], &[7]).unwrap_err();
    assert!(refused.contains("refused 7 for parameter \"order\": it must lie in [1, 3]"), "{refused}");
}

#[test]
fn initialization_mode_recomputes_after_a_change() {
    let mut inst = new_instance();
    inst.enter_initialization().unwrap();
    assert_eq!(real(&mut inst, VR_DOUBLE), 4.0);
    inst.set_real(&[VR_GAIN], &[3.0]).unwrap();
    assert_eq!(real(&mut inst, VR_DOUBLE), 6.0);
}

#[test]
fn model_termination_is_a_discard_with_terminated_status() {
    let mut inst = new_instance();
    inst.set_real(&[VR_U], &[1000.0]).unwrap();
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    assert_eq!(step(&mut inst, 0.0, 0.1), Status::Discard);
    assert!(inst.terminated());
    assert_eq!(inst.last_successful_time(), 0.1);
    assert_eq!(inst.phase(), Phase::StepFailed);
}

#[test]
fn a_model_error_enters_the_error_state_and_reset_recovers() {
    let mut inst = new_instance();
    inst.set_boolean(&[VR_ENABLED], &[false]).unwrap();
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    assert_eq!(step(&mut inst, 0.0, 0.1), Status::Error);
    assert_eq!(inst.phase(), Phase::Error);
    inst.reset().unwrap();
    assert_eq!(inst.phase(), Phase::Instantiated);
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    assert_eq!(step(&mut inst, 0.0, 0.1), Status::Ok);
}

#[test]
fn restored_and_deserialized_states_continue_bitwise() {
    let mut inst = initialized();
    inst.set_real(&[VR_U], &[0.3]).unwrap();
    step(&mut inst, 0.0, 0.1);
    let saved = inst.snapshot().unwrap();
    let bytes = inst.serialize(&saved);
    let run = |inst: &mut Instance<Integrator>| {
        let mut ys = Vec::new();
        let mut t = inst.time();
        for _ in 0..5 {
            assert_eq!(step(inst, t, 0.07), Status::Ok);
            t += 0.07;
            ys.push(real(inst, VR_Y).to_bits());
        }
        ys
    };
    let first = run(&mut inst);
    inst.restore(&saved).unwrap();
    assert_eq!(run(&mut inst), first);
    let decoded = inst.deserialize(&bytes).unwrap();
    inst.restore(&decoded).unwrap();
    assert_eq!(run(&mut inst), first);

    assert!(inst.deserialize(&bytes[..bytes.len() - 3]).is_err());
    assert!(inst.deserialize(b"garbage bytes").err().unwrap().contains("not a serialized FMU state"));
}

#[test]
fn model_description_indices_and_dependencies() {
    let xml = describe::<Integrator>();
    assert!(xml.contains(&format!("guid=\"{}\"", toy_guid())));
    // time is index 1, so y (vr 8) is index 9, gain index 2, u index 8.
    assert!(xml.contains("<Unknown index=\"9\" dependencies=\"\"/>"), "{xml}");
    assert!(xml.contains("<Unknown index=\"9\" dependencies=\"2 8\" dependenciesKind=\"dependent dependent\"/>"));
    assert!(xml.contains("<Unknown index=\"4\" dependencies=\"2\" dependenciesKind=\"dependent\"/>"));
    assert!(xml.contains("<Unit name=\"Hz\">"));
    assert!(xml.contains("name=\"time\" valueReference=\"0\""));
    assert!(xml.contains("<Integer min=\"1\" max=\"3\" start=\"1\"/>"));
    assert_eq!(toy_guid(), toy_guid(), "the GUID is deterministic");
}

#[test]
fn resource_locations_parse_in_all_file_uri_forms() {
    use crate::abi::resource_path;
    use std::path::Path;
    for uri in ["file:///tmp/a%20b/resources", "file:/tmp/a%20b/resources", "file://localhost/tmp/a%20b/resources"] {
        assert_eq!(resource_path(uri).unwrap(), Path::new("/tmp/a b/resources"), "{uri}");
    }
    assert!(resource_path("http://example.org/x").is_err());
}

#[test]
fn a_step_that_computes_an_infinity_is_an_error() {
    let mut inst = new_instance();
    inst.set_real(&[VR_GAIN, VR_LIMIT, VR_U], &[10.0, f64::MAX, 1e308]).unwrap();
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    assert_eq!(step(&mut inst, 0.0, 1.0), Status::Error);
    assert!(inst.logger.last_message.contains("the model computed inf for \"y\""), "{}", inst.logger.last_message);
    assert_eq!(inst.phase(), Phase::Error);
}

#[test]
fn a_state_of_another_layout_is_refused_and_a_refused_state_changes_nothing() {
    let mut inst = initialized();
    let saved = inst.snapshot().unwrap();
    let bytes = inst.serialize(&saved);
    let (frame, model) = crate::state::read(&bytes, &toy_guid(), 1).unwrap();
    let other_layout = crate::state::write(&toy_guid(), 7, &frame, model);
    let refused = inst.deserialize(&other_layout).err().unwrap();
    assert!(refused.contains("has layout 7") && refused.contains("reads layout 1"), "{refused}");

    // A model state that decodes but holds a NaN is refused at the set, and
    // the instance keeps its own state.
    let mut poisoned = Integrator::with_start_values();
    poisoned.y = f64::NAN;
    let mut model_bytes = Vec::new();
    poisoned.save_state(&mut model_bytes).unwrap();
    let bad = inst.deserialize(&crate::state::write(&toy_guid(), 1, &frame, &model_bytes)).unwrap();
    assert!(inst.restore(&bad).unwrap_err().contains("NaN for \"y\""));
    assert_eq!(real(&mut inst, VR_Y), 0.0);
    // Model bytes that claim a huge string are refused without allocating it.
    let mut huge = model_bytes.clone();
    // gain, limit, double_gain (3 × 8 bytes), order (4), enabled (1), then the label's length.
    let label_at = 3 * 8 + 4 + 1;
    huge[label_at..label_at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let bad = inst.deserialize(&crate::state::write(&toy_guid(), 1, &frame, &huge)).unwrap();
    assert!(inst.restore(&bad).unwrap_err().contains("corrupt"));
}

/// `real!` names the very field of its path, through nested structs too.
#[test]
fn a_real_field_is_the_place_its_path_names() {
    #[derive(Default)]
    struct Inner {
        _flag: bool,
        b: f64,
    }
    #[derive(Default)]
    struct Outer {
        _a: u8,
        inner: Inner,
        c: f64,
    }
    let mut model = Outer::default();
    *real!(Outer, inner.b).get(&mut model) = 1.5;
    *real!(Outer, c).get(&mut model) = -2.0;
    assert_eq!((model.inner.b, model.c), (1.5, -2.0));
    assert_eq!(real!(Integrator, y).get(&mut Integrator { y: 7.0, ..Default::default() }), &7.0);
}
