//! The rig as an SSP 1.0 system (DESIGN §1, §5): six components, the
//! connection table, and two variants: short tubes (0.55 m) and long tubes
//! (3.0 m), each binding its tube length and the PZ plant poles fitted for
//! it (tuned at its operating point by `rig tune`). The SSD writer and
//! the monolithic reference take a variant's values from the same place,
//! [`Variant::bindings`].
//!
//! Connectors are declared for what is connected and for the parameters the
//! SSD binds, not for unconnected inputs (fmpy's SSP reader mis-wires
//! those). A master should take each component's full interface from its
//! FMU's modelDescription.

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

use fmi2_export::model_description::real_text;

use crate::plant::PlantPoles;
use crate::tuned::TUNED;

/// The variants of the rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variant {
    Short,
    Long,
}

impl Variant {
    pub const ALL: [Variant; 2] = [Variant::Short, Variant::Long];

    /// The variant whose SSD has this name (`rig`, `rig-long`).
    pub fn named(name: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Variant::Short => "rig",
            Variant::Long => "rig-long",
        }
    }

    pub fn tube_length(self) -> f64 {
        match self {
            Variant::Short => 0.55,
            Variant::Long => 3.0,
        }
    }

    /// The PZ design for this variant: the poles `rig tune` found at its
    /// operating point, with the default chamber model.
    pub fn poles(self) -> PlantPoles {
        self.tuned(cylinder::CylinderParams::DEFAULT.thermal_model)
    }

    /// The tuned poles for a chamber model.
    pub fn tuned(self, model: cylinder::ThermalModel) -> PlantPoles {
        let (_, _, omega, zeta) =
            TUNED.iter().find(|t| t.0 == self.name() && t.1 == model).expect("every variant and model is tuned");
        PlantPoles { omega: *omega, zeta: *zeta }
    }

    /// The values the variant's SSD binds: (component, variable, value).
    pub fn bindings(self) -> Vec<(&'static str, &'static str, f64)> {
        let poles = self.poles();
        vec![
            ("controller", "omega_p", poles.omega),
            ("controller", "zeta_p", poles.zeta),
            ("tube_a", "length", self.tube_length()),
            ("tube_b", "length", self.tube_length()),
        ]
    }
}

/// (from component, from variable, to component, to variable).
pub const CONNECTIONS: [(&str, &str, &str, &str); 20] = [
    ("controller", "i_ext", "valve_ext", "i"),
    ("controller", "i_ret", "valve_ret", "i"),
    ("tube_a", "c_a", "valve_ext", "c"),
    ("tube_a", "Zc", "valve_ext", "Zc"),
    ("tube_b", "c_a", "valve_ret", "c"),
    ("tube_b", "Zc", "valve_ret", "Zc"),
    ("valve_ext", "p", "tube_a", "p_a"),
    ("valve_ext", "mdot", "tube_a", "mdot_a"),
    ("valve_ret", "p", "tube_b", "p_a"),
    ("valve_ret", "mdot", "tube_b", "mdot_a"),
    ("tube_a", "c_b", "cylinder", "c_a"),
    ("tube_a", "Zc", "cylinder", "Zc_a"),
    ("tube_b", "c_b", "cylinder", "c_b"),
    ("tube_b", "Zc", "cylinder", "Zc_b"),
    ("cylinder", "p_a", "tube_a", "p_b"),
    ("cylinder", "mdot_a", "tube_a", "mdot_b"),
    ("cylinder", "p_b", "tube_b", "p_b"),
    ("cylinder", "mdot_b", "tube_b", "mdot_b"),
    ("cylinder", "x", "controller", "x"),
    ("cylinder", "v", "controller", "v"),
];

/// Component names and the FMU each instantiates.
pub const COMPONENTS: [(&str, &str); 6] = [
    ("controller", "controller"),
    ("valve_ext", "valve"),
    ("valve_ret", "valve"),
    ("tube_a", "tube"),
    ("tube_b", "tube"),
    ("cylinder", "cylinder"),
];

/// The communication step the rig is meant to run at [s].
pub const STEP: f64 = 2e-4;

/// Parameters the SSD binds on one component.
fn parameters(variant: Variant, component: &str) -> Vec<(&'static str, f64)> {
    variant.bindings().into_iter().filter(|b| b.0 == component).map(|(_, var, value)| (var, value)).collect()
}

fn connectors(component: &str) -> Vec<(&'static str, &'static str)> {
    let mut list = Vec::new();
    for (from, out, to, inp) in CONNECTIONS {
        if from == component && !list.contains(&(out, "output")) {
            list.push((out, "output"));
        }
        if to == component {
            list.push((inp, "input"));
        }
    }
    list
}

/// The SystemStructure.ssd of a variant.
pub fn ssd(variant: Variant) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let ev = |w: &mut Writer<Vec<u8>>, e: Event| w.write_event(e).expect("writing to memory");
    ev(&mut w, Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)));
    let mut root = BytesStart::new("ssd:SystemStructureDescription");
    root.extend_attributes([
        ("xmlns:ssc", "http://ssp-standard.org/SSP1/SystemStructureCommon"),
        ("xmlns:ssd", "http://ssp-standard.org/SSP1/SystemStructureDescription"),
        ("xmlns:ssv", "http://ssp-standard.org/SSP1/SystemStructureParameterValues"),
        ("version", "1.0"),
        ("name", variant.name()),
    ]);
    ev(&mut w, Event::Start(root));
    let mut system = BytesStart::new("ssd:System");
    let description = format!(
        "Servo-pneumatic positioning rig, {} m tubes: controller, two valves, two tubes, cylinder",
        variant.tube_length()
    );
    system.extend_attributes([("name", variant.name()), ("description", description.as_str())]);
    ev(&mut w, Event::Start(system));
    ev(&mut w, Event::Start(BytesStart::new("ssd:Elements")));
    for (name, fmu) in COMPONENTS {
        let source = format!("resources/{fmu}.fmu");
        let mut c = BytesStart::new("ssd:Component");
        c.extend_attributes([("name", name), ("type", "application/x-fmu-sharedlibrary"), ("source", source.as_str())]);
        ev(&mut w, Event::Start(c));
        ev(&mut w, Event::Start(BytesStart::new("ssd:Connectors")));
        let params = parameters(variant, name);
        let mut all: Vec<(&str, &str)> = connectors(name);
        all.extend(params.iter().map(|(n, _)| (*n, "parameter")));
        for (var, kind) in all {
            let mut conn = BytesStart::new("ssd:Connector");
            conn.extend_attributes([("name", var), ("kind", kind)]);
            ev(&mut w, Event::Start(conn));
            ev(&mut w, Event::Empty(BytesStart::new("ssc:Real")));
            ev(&mut w, Event::End(BytesEnd::new("ssd:Connector")));
        }
        ev(&mut w, Event::End(BytesEnd::new("ssd:Connectors")));
        if !params.is_empty() {
            ev(&mut w, Event::Start(BytesStart::new("ssd:ParameterBindings")));
            ev(&mut w, Event::Start(BytesStart::new("ssd:ParameterBinding")));
            ev(&mut w, Event::Start(BytesStart::new("ssd:ParameterValues")));
            let mut set = BytesStart::new("ssv:ParameterSet");
            set.extend_attributes([("version", "1.0"), ("name", name)]);
            ev(&mut w, Event::Start(set));
            ev(&mut w, Event::Start(BytesStart::new("ssv:Parameters")));
            for (var, value) in params {
                let mut p = BytesStart::new("ssv:Parameter");
                p.push_attribute(("name", var));
                ev(&mut w, Event::Start(p));
                let mut real = BytesStart::new("ssv:Real");
                real.push_attribute(("value", real_text(value).as_str()));
                ev(&mut w, Event::Empty(real));
                ev(&mut w, Event::End(BytesEnd::new("ssv:Parameter")));
            }
            for end in
                ["ssv:Parameters", "ssv:ParameterSet", "ssd:ParameterValues", "ssd:ParameterBinding", "ssd:ParameterBindings"]
            {
                ev(&mut w, Event::End(BytesEnd::new(end)));
            }
        }
        ev(&mut w, Event::End(BytesEnd::new("ssd:Component")));
    }
    ev(&mut w, Event::End(BytesEnd::new("ssd:Elements")));
    ev(&mut w, Event::Start(BytesStart::new("ssd:Connections")));
    for (from, out, to, inp) in CONNECTIONS {
        let mut c = BytesStart::new("ssd:Connection");
        c.extend_attributes([("startElement", from), ("startConnector", out), ("endElement", to), ("endConnector", inp)]);
        ev(&mut w, Event::Empty(c));
    }
    ev(&mut w, Event::End(BytesEnd::new("ssd:Connections")));
    ev(&mut w, Event::End(BytesEnd::new("ssd:System")));
    // The step and scheme the rig is meant to run with, in the engine's annotation.
    let mut experiment = BytesStart::new("ssd:DefaultExperiment");
    experiment.extend_attributes([("startTime", "0"), ("stopTime", "3")]);
    ev(&mut w, Event::Start(experiment));
    ev(&mut w, Event::Start(BytesStart::new("ssd:Annotations")));
    let mut annotation = BytesStart::new("ssc:Annotation");
    annotation.push_attribute(("type", master::spec::RUN_ANNOTATION));
    ev(&mut w, Event::Start(annotation));
    let mut run = BytesStart::new("fmimaster:Run");
    let size = real_text(STEP);
    run.extend_attributes([("xmlns:fmimaster", "urn:fmimaster"), ("step", size.as_str()), ("scheme", "jacobi")]);
    ev(&mut w, Event::Empty(run));
    ev(&mut w, Event::End(BytesEnd::new("ssc:Annotation")));
    ev(&mut w, Event::End(BytesEnd::new("ssd:Annotations")));
    ev(&mut w, Event::End(BytesEnd::new("ssd:DefaultExperiment")));
    ev(&mut w, Event::End(BytesEnd::new("ssd:SystemStructureDescription")));
    let mut text = String::from_utf8(w.into_inner()).expect("utf-8");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_export::variables::Causality;
    use fmi2_export::{Model, StaticModel};

    #[test]
    fn the_reviewed_ssds_are_what_the_code_writes() {
        for variant in Variant::ALL {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../xml/{}.ssd", variant.name()));
            let reviewed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(
                reviewed == ssd(variant),
                "{} differs from the SSD the code writes; review and run `target/release/rig ssd --out xml`",
                path.display()
            );
        }
    }

    #[test]
    fn the_rig_connects_every_input_but_the_load_and_the_external_reference() {
        fn inputs<M: StaticModel>() -> Vec<String> {
            M::with_start_values()
                .variables()
                .iter()
                .filter(|v| v.causality == Causality::Input)
                .map(|v| v.name.to_string())
                .collect()
        }
        for (component, fmu) in COMPONENTS {
            let names = match fmu {
                "valve" => inputs::<valve::fmu::ValveFmu>(),
                "tube" => inputs::<tube::fmu::TubeFmu>(),
                "cylinder" => inputs::<cylinder::fmu::CylinderFmu>(),
                _ => inputs::<controller::fmu::ControllerFmu>(),
            };
            for input in names {
                let connected = CONNECTIONS.iter().filter(|c| c.2 == component && c.3 == input).count();
                let free = (component, input.as_str()) == ("cylinder", "F_load")
                    || (component, input.as_str()) == ("controller", "x_ref_in");
                assert_eq!(connected, if free { 0 } else { 1 }, "{component}.{input}");
            }
        }
    }
}
