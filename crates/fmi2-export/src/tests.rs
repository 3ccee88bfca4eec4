//! The framework exercised on a toy model: an integrator y' = gain·u with a
//! calculated parameter and an Integer, a Boolean and a String parameter.

use std::ffi::CString;

use serde::{Deserialize, Serialize};

use crate::instance::Phase;
use crate::model_description::{guid, model_description};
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

static VARIABLES: [Variable<Integrator>; 8] = [
    parameter("gain", |m: &mut Integrator| &mut m.gain, 2.0).range(Range::Positive).unit("Hz"),
    parameter("limit", |m: &mut Integrator| &mut m.limit, 100.0),
    calculated_parameter("double_gain", |m: &mut Integrator| &mut m.double_gain).depends_on(&["gain"]).unit("Hz"),
    integer_parameter("order", |m: &mut Integrator| &mut m.order, 1, 1, 3),
    boolean_parameter("enabled", |m: &mut Integrator| &mut m.enabled, true),
    string_parameter("label", |m: &mut Integrator| &mut m.label, "toy"),
    input("u", |m: &mut Integrator| &mut m.u, 1.0),
    output("y", |m: &mut Integrator| &mut m.y).depends_on(&["u", "gain"]),
];

const VR_GAIN: u32 = 1;
const VR_LIMIT: u32 = 2;
const VR_DOUBLE: u32 = 3;
const VR_ORDER: u32 = 4;
const VR_ENABLED: u32 = 5;
const VR_LABEL: u32 = 6;
const VR_U: u32 = 7;
const VR_Y: u32 = 8;

impl Model for Integrator {
    const INFO: ModelInfo = ModelInfo {
        identifier: "integrator",
        description: "toy integrator",
        version: "1",
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
        state_layout: 1,
    };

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

fn new_instance() -> Instance<Integrator> {
    let logger = Logger::new(None, std::ptr::null_mut(), CString::new("toy").unwrap(), true);
    Instance::new(logger, guid::<Integrator>(), None)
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
fn bad_parameters_are_refused_at_exit_initialization() {
    for (vr, value, name) in [(VR_GAIN, -1.0, "gain"), (VR_LIMIT, 1.0, "limit")] {
        let mut inst = new_instance();
        inst.set_real(&[vr], &[value]).unwrap();
        inst.enter_initialization().unwrap();
        let status = inst.call("fmi2ExitInitializationMode", crate::instance::allowed::INITIALIZATION, |i| {
            i.exit_initialization()
        });
        assert_eq!(status, Status::Error);
        assert!(inst.logger.last_message.contains(&format!("\"{name}\"")), "{}", inst.logger.last_message);
    }
    let mut inst = new_instance();
    inst.set_integer(&[VR_ORDER], &[7]).unwrap();
    inst.enter_initialization().unwrap();
    assert!(inst.exit_initialization().unwrap_err().contains("\"order\" = 7 must lie in [1, 3]"));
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
    let saved = inst.snapshot();
    let bytes = inst.serialize(&saved).unwrap();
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
    inst.restore(&saved);
    assert_eq!(run(&mut inst), first);
    let decoded = inst.deserialize(&bytes).unwrap();
    inst.restore(&decoded);
    assert_eq!(run(&mut inst), first);

    assert!(inst.deserialize(&bytes[..bytes.len() - 3]).is_err());
    assert!(inst.deserialize(b"garbage bytes").err().unwrap().contains("not a serialized FMU state"));
}

#[test]
fn model_description_indices_and_dependencies() {
    let xml = model_description::<Integrator>();
    assert!(xml.contains(&format!("guid=\"{}\"", guid::<Integrator>())));
    // time is index 1, so y (vr 8) is index 9, gain index 2, u index 8.
    assert!(xml.contains("<Unknown index=\"9\" dependencies=\"\"/>"), "{xml}");
    assert!(xml.contains("<Unknown index=\"9\" dependencies=\"2 8\" dependenciesKind=\"dependent dependent\"/>"));
    assert!(xml.contains("<Unknown index=\"4\" dependencies=\"2\" dependenciesKind=\"dependent\"/>"));
    assert!(xml.contains("<Unit name=\"Hz\">"));
    assert!(xml.contains("name=\"time\" valueReference=\"0\""));
    assert!(xml.contains("<Integer min=\"1\" max=\"3\" start=\"1\"/>"));
    assert_eq!(guid::<Integrator>(), guid::<Integrator>(), "the GUID is deterministic");
}

#[test]
fn resource_locations_parse_in_all_file_uri_forms() {
    use crate::ffi::resource_path;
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
fn a_state_of_another_layout_or_format_is_refused() {
    let inst = initialized();
    let bytes = inst.serialize(&inst.snapshot()).unwrap();
    // The header: tag (8), format (4), GUID (8-byte length, then text), layout (4).
    let guid_end = 12 + 8 + guid::<Integrator>().len();
    let mut other_layout = bytes.clone();
    other_layout[guid_end..guid_end + 4].copy_from_slice(&7u32.to_le_bytes());
    let refused = inst.deserialize(&other_layout).err().unwrap();
    assert!(refused.contains("has layout 7") && refused.contains("reads layout 1"), "{refused}");
    let mut other_format = bytes.clone();
    other_format[8..12].copy_from_slice(&1u32.to_le_bytes());
    assert!(inst.deserialize(&other_format).err().unwrap().contains("has format 1"));
    assert!(inst.deserialize(&bytes).is_ok());
}
