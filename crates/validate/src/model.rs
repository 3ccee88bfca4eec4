//! The modelDescription rules beyond the schema that fmpy.validation
//! checks, and the few more FMI 2.0 states plainly: units and display
//! units defined, declared types defined, the ModelStructure complete and
//! consistent, names legal under their convention, and
//! a modelIdentifier that is a C name. The variable rules the master checks
//! on every load (`ModelDescription::problems`, aliases included) come first.

use std::collections::{BTreeSet, HashMap};

use master::fmu::ModelDescription;
use serde::Deserialize;

use crate::names;

#[derive(Deserialize)]
struct Detail {
    #[serde(rename = "@variableNamingConvention")]
    naming: Option<String>,
    #[serde(rename = "UnitDefinitions")]
    units: Option<Units>,
    #[serde(rename = "TypeDefinitions")]
    types: Option<Types>,
    #[serde(rename = "ModelVariables")]
    variables: Variables,
    #[serde(rename = "ModelStructure")]
    structure: Option<Structure>,
}

#[derive(Deserialize)]
struct Units {
    #[serde(rename = "Unit", default)]
    units: Vec<Unit>,
}

#[derive(Deserialize)]
struct Unit {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "DisplayUnit", default)]
    display: Vec<Named>,
}

#[derive(Deserialize)]
struct Named {
    #[serde(rename = "@name")]
    name: String,
}

#[derive(Deserialize)]
struct Types {
    #[serde(rename = "SimpleType", default)]
    types: Vec<SimpleType>,
}

#[derive(Deserialize)]
struct SimpleType {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "$value")]
    kind: Vec<Typed>,
}

/// A type element of a variable or a SimpleType, by its name.
#[derive(Deserialize)]
enum Typed {
    Real(Attributes),
    Integer(Attributes),
    Boolean(Attributes),
    String(Attributes),
    Enumeration(Attributes),
    #[serde(other)]
    Other,
}

impl Typed {
    fn parts(&self) -> Option<(&'static str, &Attributes)> {
        match self {
            Typed::Real(a) => Some(("Real", a)),
            Typed::Integer(a) => Some(("Integer", a)),
            Typed::Boolean(a) => Some(("Boolean", a)),
            Typed::String(a) => Some(("String", a)),
            Typed::Enumeration(a) => Some(("Enumeration", a)),
            Typed::Other => None,
        }
    }
}

#[derive(Deserialize, Default)]
struct Attributes {
    #[serde(rename = "@declaredType")]
    declared_type: Option<String>,
    #[serde(rename = "@unit")]
    unit: Option<String>,
    #[serde(rename = "@displayUnit")]
    display_unit: Option<String>,
    #[serde(rename = "@derivative")]
    derivative: Option<String>,
}

#[derive(Deserialize)]
struct Variables {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<Variable>,
}

#[derive(Deserialize)]
struct Variable {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "$value", default)]
    kind: Vec<Typed>,
}

impl Variable {
    fn typed(&self) -> Option<(&'static str, &Attributes)> {
        self.kind.iter().find_map(Typed::parts)
    }
}

#[derive(Deserialize)]
struct Structure {
    #[serde(rename = "Outputs")]
    outputs: Option<Unknowns>,
    #[serde(rename = "Derivatives")]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Option<Unknowns>,
}

#[derive(Deserialize, Default)]
struct Unknowns {
    #[serde(rename = "Unknown", default)]
    unknowns: Vec<Unknown>,
}

#[derive(Deserialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: String,
    #[serde(rename = "@dependencies")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind")]
    dependencies_kind: Option<String>,
}

/// The modelDescription `xml` (already valid against the schema) as the
/// master reads it, and every rule it breaks.
pub fn problems(xml: &str) -> (Option<ModelDescription>, Vec<String>) {
    let description = match ModelDescription::parse(xml) {
        Ok(d) => d,
        Err(e) => return (None, vec![format!("the modelDescription cannot be read: {e}")]),
    };
    let detail: Detail = match quick_xml::de::from_str(xml) {
        Ok(d) => d,
        Err(e) => return (Some(description), vec![format!("the modelDescription cannot be read: {e}")]),
    };
    let mut problems = description.problems();
    problems.extend(identifier_problems(&description));
    problems.extend(name_problems(&detail));
    problems.extend(unit_and_type_problems(&detail));
    problems.extend(structure_problems(&description, &detail));
    (Some(description), problems)
}

fn identifier_problems(description: &ModelDescription) -> Vec<String> {
    let Some(cs) = &description.co_simulation else {
        return vec!["there is no CoSimulation element: this is not a Co-Simulation FMU".to_string()];
    };
    let id = &cs.model_identifier;
    let c_name = id.chars().next().is_some_and(|c| c == '_' || c.is_ascii_alphabetic())
        && id.chars().all(|c| c == '_' || c.is_ascii_alphanumeric());
    if c_name {
        vec![]
    } else {
        vec![format!("modelIdentifier \"{id}\" is not a C name (FMI 2.0 §2.2.1: letters, digits and _, not first a digit)")]
    }
}

fn name_problems(detail: &Detail) -> Vec<String> {
    let structured = detail.naming.as_deref() == Some("structured");
    detail
        .variables
        .variables
        .iter()
        .filter_map(|v| {
            let problem = if structured { names::structured_problem(&v.name) } else { names::flat_problem(&v.name) };
            problem.map(|why| {
                format!(
                    "variable {:?} is not a legal name under the {} naming convention: {why}",
                    v.name,
                    if structured { "structured" } else { "flat" }
                )
            })
        })
        .collect()
}

fn unit_and_type_problems(detail: &Detail) -> Vec<String> {
    let units: HashMap<&str, Vec<&str>> = detail
        .units
        .iter()
        .flat_map(|u| &u.units)
        .map(|u| (u.name.as_str(), u.display.iter().map(|d| d.name.as_str()).collect()))
        .collect();
    let types: HashMap<&str, (&str, &Attributes)> = detail
        .types
        .iter()
        .flat_map(|t| &t.types)
        .filter_map(|t| Some((t.name.as_str(), t.kind.iter().find_map(Typed::parts)?)))
        .collect();
    let mut problems = Vec::new();
    let check_units = |problems: &mut Vec<String>, owner: String, unit: Option<&str>, display: Option<&str>| {
        if let Some(unit) = unit {
            match units.get(unit) {
                None => problems.push(format!("{owner}: its unit \"{unit}\" is not among the UnitDefinitions")),
                Some(displays) => {
                    if let Some(display) = display.filter(|d| !displays.contains(d)) {
                        problems.push(format!("{owner}: its display unit \"{display}\" is not defined for unit \"{unit}\""));
                    }
                }
            }
        } else if let Some(display) = display {
            problems.push(format!("{owner}: it has a display unit \"{display}\" but no unit"));
        }
    };
    for (name, (_, a)) in &types {
        check_units(&mut problems, format!("type \"{name}\""), a.unit.as_deref(), a.display_unit.as_deref());
    }
    for v in &detail.variables.variables {
        let Some((kind, a)) = v.typed() else { continue };
        let owner = format!("variable \"{}\"", v.name);
        let declared = match a.declared_type.as_deref() {
            None => None,
            Some(name) => match types.get(name) {
                None => {
                    problems.push(format!("{owner}: its declaredType \"{name}\" is not among the TypeDefinitions"));
                    None
                }
                Some((declared_kind, _)) if *declared_kind != kind => {
                    problems.push(format!("{owner}: it is {kind} but its declaredType \"{name}\" is {declared_kind}"));
                    None
                }
                Some((_, declared)) => Some(*declared),
            },
        };
        let unit = a.unit.as_deref().or(declared.and_then(|d| d.unit.as_deref()));
        let display = a.display_unit.as_deref().or(declared.and_then(|d| d.display_unit.as_deref()));
        check_units(&mut problems, owner, unit, display);
    }
    problems
}

/// fmpy's ModelStructure checks (FMI 2.0 §2.2.8): indices in range, one
/// Output per output variable, Derivatives that point at derivatives, the
/// InitialUnknowns the variables imply and in their order, and as many
/// dependency kinds as dependencies.
fn structure_problems(description: &ModelDescription, detail: &Detail) -> Vec<String> {
    let variables = &description.model_variables.variables;
    let n = variables.len();
    let Some(structure) = &detail.structure else {
        return vec!["there is no ModelStructure element".to_string()];
    };
    let mut problems = Vec::new();
    let index_of = |text: &str, owner: &str, problems: &mut Vec<String>| -> Option<usize> {
        match text.trim().parse::<usize>() {
            Ok(i) if (1..=n).contains(&i) => Some(i),
            _ => {
                problems.push(format!("{owner}: index \"{text}\" is not the index of a ScalarVariable (1 to {n})"));
                None
            }
        }
    };
    let empty = Unknowns::default();
    let lists = [
        ("Outputs", structure.outputs.as_ref().unwrap_or(&empty)),
        ("Derivatives", structure.derivatives.as_ref().unwrap_or(&empty)),
        ("InitialUnknowns", structure.initial_unknowns.as_ref().unwrap_or(&empty)),
    ];
    let mut indices: HashMap<&str, Vec<usize>> = HashMap::new();
    for (list, unknowns) in lists {
        for (k, u) in unknowns.unknowns.iter().enumerate() {
            let owner = format!("ModelStructure/{list} Unknown {}", k + 1);
            let Some(index) = index_of(&u.index, &owner, &mut problems) else { continue };
            indices.entry(list).or_default().push(index);
            let dependencies: Option<Vec<&str>> = u.dependencies.as_deref().map(|d| d.split_whitespace().collect());
            let kinds: Option<Vec<&str>> = u.dependencies_kind.as_deref().map(|d| d.split_whitespace().collect());
            for d in dependencies.iter().flatten() {
                index_of(d, &format!("{owner} (variable \"{}\"), its dependencies", variables[index - 1].name), &mut problems);
            }
            match (&dependencies, &kinds) {
                (None, Some(_)) => problems.push(format!("{owner}: dependenciesKind needs dependencies")),
                (Some(d), Some(k)) if d.len() != k.len() => {
                    problems.push(format!("{owner}: {} dependencies but {} dependenciesKind entries", d.len(), k.len()))
                }
                _ => {}
            }
        }
    }
    let name = |i: &usize| variables[i - 1].name.clone();
    let set = |list: &str| indices.get(list).map(|v| v.iter().copied().collect::<BTreeSet<usize>>()).unwrap_or_default();
    let expected_outputs: BTreeSet<usize> =
        variables.iter().enumerate().filter(|(_, v)| v.causality() == "output").map(|(i, _)| i + 1).collect();
    let outputs = indices.get("Outputs").cloned().unwrap_or_default();
    if set("Outputs") != expected_outputs || outputs.len() != expected_outputs.len() {
        problems.push(format!(
            "ModelStructure/Outputs must list each output once: the outputs are {{{}}} but it lists {{{}}}",
            expected_outputs.iter().map(name).collect::<Vec<_>>().join(", "),
            outputs.iter().map(name).collect::<Vec<_>>().join(", ")
        ));
    }
    let derivative_of = |i: usize| -> Option<usize> {
        let text = detail.variables.variables.get(i - 1)?.typed()?.1.derivative.as_deref()?;
        text.trim().parse::<usize>().ok()
    };
    for (i, v) in detail.variables.variables.iter().enumerate() {
        if let Some(text) = v.typed().and_then(|(_, a)| a.derivative.as_deref()) {
            if !text.trim().parse::<usize>().is_ok_and(|k| (1..=n).contains(&k)) {
                problems.push(format!(
                    "variable \"{}\": its derivative attribute \"{text}\" is not the index of a ScalarVariable (1 to {n})",
                    variables[i].name
                ));
            }
        }
    }
    let mut expected_initial: BTreeSet<usize> = BTreeSet::new();
    for (i, v) in variables.iter().enumerate() {
        let initial = v.initial.as_deref().or(master::fmu::default_initial(v.causality(), v.variability()));
        if (v.causality() == "output" && matches!(initial, Some("approx" | "calculated")))
            || v.causality() == "calculatedParameter"
        {
            expected_initial.insert(i + 1);
        }
    }
    for &d in indices.get("Derivatives").into_iter().flatten() {
        let Some(state) = derivative_of(d).filter(|k| (1..=n).contains(k)) else {
            problems.push(format!(
                "ModelStructure/Derivatives lists \"{}\", which has no derivative attribute naming its state",
                name(&d)
            ));
            continue;
        };
        for k in [state, d] {
            let v = &variables[k - 1];
            let initial = v.initial.as_deref().or(master::fmu::default_initial(v.causality(), v.variability()));
            if matches!(initial, Some("approx" | "calculated")) {
                expected_initial.insert(k);
            }
        }
    }
    let initial = indices.get("InitialUnknowns").cloned().unwrap_or_default();
    if set("InitialUnknowns") != expected_initial {
        problems.push(format!(
            "ModelStructure/InitialUnknowns must list {{{}}} but lists {{{}}}",
            expected_initial.iter().map(name).collect::<Vec<_>>().join(", "),
            initial.iter().map(name).collect::<Vec<_>>().join(", ")
        ));
    } else if initial.windows(2).any(|w| w[0] >= w[1]) {
        problems.push("ModelStructure/InitialUnknowns must be in the order of the ScalarVariables, each once".to_string());
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(xml: &str) -> Vec<String> {
        problems(xml).1
    }

    fn description(variables: &str, structure: &str) -> String {
        format!(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">
  <CoSimulation modelIdentifier="m"/>
  <UnitDefinitions><Unit name="m"><DisplayUnit name="mm" factor="1000"/></Unit></UnitDefinitions>
  <TypeDefinitions><SimpleType name="Length"><Real unit="m"/></SimpleType></TypeDefinitions>
  <ModelVariables>{variables}</ModelVariables>
  <ModelStructure>{structure}</ModelStructure>
</fmiModelDescription>"#
        )
    }

    const FINE_VARIABLES: &str = r#"
    <ScalarVariable name="x" valueReference="1" causality="output"><Real declaredType="Length" displayUnit="mm"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed"><Real start="1" unit="m"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input"><Real start="0"/></ScalarVariable>"#;
    const FINE_STRUCTURE: &str = r#"<Outputs><Unknown index="1" dependencies="3" dependenciesKind="dependent"/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>"#;

    #[test]
    fn a_consistent_description_has_no_problems() {
        assert_eq!(rules(&description(FINE_VARIABLES, FINE_STRUCTURE)), Vec::<String>::new());
        let annotated = FINE_VARIABLES
            .replace(r#"<Real start="0"/>"#, r#"<Real start="0"/><Annotations><Tool name="t"><x/></Tool></Annotations>"#);
        assert_eq!(rules(&description(&annotated, FINE_STRUCTURE)), Vec::<String>::new());
    }

    #[test]
    fn each_rule_names_what_breaks_it() {
        let cases = [
            (
                FINE_VARIABLES.replace(r#"unit="m""#, r#"unit="ft""#),
                FINE_STRUCTURE.to_string(),
                "\"ft\" is not among the UnitDefinitions",
            ),
            (
                FINE_VARIABLES.replace(r#"displayUnit="mm""#, r#"displayUnit="km""#),
                FINE_STRUCTURE.to_string(),
                "display unit \"km\"",
            ),
            (FINE_VARIABLES.replace("Length", "Mass"), FINE_STRUCTURE.to_string(), "declaredType \"Mass\""),
            (FINE_VARIABLES.replace(r#"name="u""#, r#"name="u&#9;tab""#), FINE_STRUCTURE.to_string(), "tab character"),
            (
                FINE_VARIABLES.replace(r#"valueReference="2""#, r#"valueReference="3""#),
                FINE_STRUCTURE.to_string(),
                "start values differ",
            ),
            (
                FINE_VARIABLES.to_string(),
                FINE_STRUCTURE
                    .replace("<Outputs><Unknown index=\"1\" dependencies=\"3\" dependenciesKind=\"dependent\"/></Outputs>", ""),
                "Outputs must list each output once",
            ),
            (
                FINE_VARIABLES.to_string(),
                FINE_STRUCTURE.replace("dependencies=\"3\"", "dependencies=\"3 9\""),
                "index \"9\" is not the index",
            ),
            (
                FINE_VARIABLES.to_string(),
                FINE_STRUCTURE.replace("dependencies=\"3\"", "dependencies=\"2 3\""),
                "2 dependencies but 1 dependenciesKind",
            ),
            (
                FINE_VARIABLES.to_string(),
                FINE_STRUCTURE.replace("<InitialUnknowns><Unknown index=\"1\"/></InitialUnknowns>", ""),
                "InitialUnknowns must list {x}",
            ),
            (
                FINE_VARIABLES.to_string(),
                FINE_STRUCTURE.replace("<Outputs>", "<Derivatives><Unknown index=\"2\"/></Derivatives><Outputs>"),
                "has no derivative attribute",
            ),
        ];
        for (variables, structure, words) in cases {
            let found = rules(&description(&variables, &structure));
            assert!(found.iter().any(|p| p.contains(words)), "{words}: {found:?}");
        }
        let structured = description(FINE_VARIABLES, FINE_STRUCTURE)
            .replace(r#"guid="g""#, r#"guid="g" variableNamingConvention="structured""#)
            .replace(r#"name="u""#, r#"name="u-1""#);
        assert!(rules(&structured).iter().any(|p| p.contains("\"u-1\" is not a legal name under the structured")));
        let identifier = description(FINE_VARIABLES, FINE_STRUCTURE).replace(r#"modelIdentifier="m""#, r#"modelIdentifier="1m""#);
        assert!(rules(&identifier).iter().any(|p| p.contains("not a C name")));
    }

    #[test]
    fn the_load_rules_come_first() {
        let misspelt = description(&FINE_VARIABLES.replace(r#"causality="input""#, r#"causality="inptu""#), FINE_STRUCTURE);
        assert!(rules(&misspelt).iter().any(|p| p.contains("causality \"inptu\" is not one of")));
    }
}
