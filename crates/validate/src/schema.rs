//! XML Schema checks against the normative FMI 2.0 and SSP 1.0 schemas
//! (shipped in `xml/schema/`), by libxml2, the validator fmpy uses through
//! lxml. Only `validate` uses it: run skips it to keep start-up fast.

use libxml::parser::{Parser, ParserOptions};
use libxml::schemas::{SchemaParserContext, SchemaValidationContext};

use master::Error;

/// The documents a schema is shipped for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Schema {
    Fmi2ModelDescription,
    SspSystemStructure,
    SspParameterValues,
    SspParameterMapping,
    SspSignalDictionary,
}

/// Each schema folder's files, embedded so that the binary needs no data
/// beside it; libxml2 resolves the includes and imports from a folder.
const FMI2: &[(&str, &str)] = &[
    ("fmi2ModelDescription.xsd", include_str!("../../../xml/schema/fmi2/fmi2ModelDescription.xsd")),
    ("fmi2Annotation.xsd", include_str!("../../../xml/schema/fmi2/fmi2Annotation.xsd")),
    ("fmi2AttributeGroups.xsd", include_str!("../../../xml/schema/fmi2/fmi2AttributeGroups.xsd")),
    ("fmi2ScalarVariable.xsd", include_str!("../../../xml/schema/fmi2/fmi2ScalarVariable.xsd")),
    ("fmi2Type.xsd", include_str!("../../../xml/schema/fmi2/fmi2Type.xsd")),
    ("fmi2Unit.xsd", include_str!("../../../xml/schema/fmi2/fmi2Unit.xsd")),
    ("fmi2VariableDependency.xsd", include_str!("../../../xml/schema/fmi2/fmi2VariableDependency.xsd")),
];
const SSP1: &[(&str, &str)] = &[
    ("SystemStructureCommon.xsd", include_str!("../../../xml/schema/ssp1/SystemStructureCommon.xsd")),
    ("SystemStructureDescription.xsd", include_str!("../../../xml/schema/ssp1/SystemStructureDescription.xsd")),
    ("SystemStructureParameterValues.xsd", include_str!("../../../xml/schema/ssp1/SystemStructureParameterValues.xsd")),
    ("SystemStructureParameterMapping.xsd", include_str!("../../../xml/schema/ssp1/SystemStructureParameterMapping.xsd")),
    ("SystemStructureSignalDictionary.xsd", include_str!("../../../xml/schema/ssp1/SystemStructureSignalDictionary.xsd")),
];

type Files = &'static [(&'static str, &'static str)];
const FOLDERS: [(&str, Files); 2] = [("fmi2", FMI2), ("ssp1", SSP1)];

impl Schema {
    /// Its folder (of [`FOLDERS`]) and root file.
    fn root(self) -> (&'static str, &'static str) {
        match self {
            Schema::Fmi2ModelDescription => ("fmi2", "fmi2ModelDescription.xsd"),
            Schema::SspSystemStructure => ("ssp1", "SystemStructureDescription.xsd"),
            Schema::SspParameterValues => ("ssp1", "SystemStructureParameterValues.xsd"),
            Schema::SspParameterMapping => ("ssp1", "SystemStructureParameterMapping.xsd"),
            Schema::SspSignalDictionary => ("ssp1", "SystemStructureSignalDictionary.xsd"),
        }
    }

    /// The schema for an SSP file by its extension, if it has one.
    pub fn for_ssp_file(name: &str) -> Option<Schema> {
        let extension = name.rsplit('.').next()?.to_ascii_lowercase();
        match extension.as_str() {
            "ssd" => Some(Schema::SspSystemStructure),
            "ssv" => Some(Schema::SspParameterValues),
            "ssm" => Some(Schema::SspParameterMapping),
            "ssb" => Some(Schema::SspSignalDictionary),
            _ => None,
        }
    }
}

/// One break of a schema: the line (when libxml2 knows it) and its message.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub line: Option<usize>,
    pub message: String,
}

/// The shipped schemas, written once to a private folder (removed when
/// this is dropped): libxml2 resolves their includes and imports from files.
pub struct Schemas {
    folder: tempfile::TempDir,
}

impl Schemas {
    pub fn new() -> Result<Schemas, Error> {
        let folder = tempfile::tempdir().map_err(|e| Error::new(format!("cannot write the schemas to a folder: {e}")))?;
        for (sub, files) in FOLDERS {
            let dir = folder.path().join(sub);
            std::fs::create_dir(&dir).map_err(|e| Error::new(format!("cannot write the schemas to a folder: {e}")))?;
            for (name, text) in files {
                std::fs::write(dir.join(name), text).map_err(|e| Error::new(format!("cannot write the schema {name}: {e}")))?;
            }
        }
        Ok(Schemas { folder })
    }

    /// Every way `xml` breaks `schema`; a document that is not well-formed
    /// XML gives its parse errors. The document is read without network
    /// access or entity expansion, so it reads nothing beside itself.
    pub fn check(&self, schema: Schema, xml: &[u8]) -> Result<Vec<Violation>, Error> {
        let (sub, root) = schema.root();
        let root = self.folder.path().join(sub).join(root);
        let mut parser = SchemaParserContext::from_file(&root.to_string_lossy());
        let mut validator = SchemaValidationContext::from_parser(&mut parser).map_err(|errors| {
            Error::new(format!("the shipped schema {} does not parse: {}", root.display(), messages(&errors).join("; ")))
        })?;
        let options = ParserOptions { recover: false, no_net: true, ..Default::default() };
        let document = match Parser::default().parse_string_with_diagnostics(xml, options) {
            Ok((document, _warnings)) => document,
            Err(libxml::parser::XmlParseFailure::ParseFailed(errors)) => return Ok(violations(&errors)),
            Err(e) => return Ok(vec![Violation { line: None, message: format!("not readable as XML: {e:?}") }]),
        };
        Ok(match validator.validate_document(&document) {
            Ok(()) => vec![],
            Err(errors) => violations(&errors),
        })
    }
}

fn violations(errors: &[libxml::error::StructuredError]) -> Vec<Violation> {
    errors
        .iter()
        .map(|e| Violation {
            line: e.line.and_then(|l| usize::try_from(l).ok()),
            message: e.message.as_deref().unwrap_or("(no message)").trim().to_string(),
        })
        .collect()
}

fn messages(errors: &[libxml::error::StructuredError]) -> Vec<String> {
    violations(errors).into_iter().map(|v| v.message).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const VALID: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="1" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn a_valid_model_description_passes_and_broken_ones_are_named_by_line() {
        let schemas = Schemas::new().unwrap();
        assert_eq!(schemas.check(Schema::Fmi2ModelDescription, VALID.as_bytes()).unwrap(), vec![]);
        let misspelt = VALID.replace(r#"causality="output""#, r#"causality="ouput""#);
        let found = schemas.check(Schema::Fmi2ModelDescription, misspelt.as_bytes()).unwrap();
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].line, Some(5));
        assert!(found[0].message.contains("'ouput' is not an element of the set"), "{found:?}");
        let no_structure = VALID.replace(r#"<ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>"#, "");
        let found = schemas.check(Schema::Fmi2ModelDescription, no_structure.as_bytes()).unwrap();
        assert!(found.iter().any(|v| v.message.contains("ModelStructure")), "{found:?}");
        let torn = &VALID[..VALID.len() - 30];
        assert!(!schemas.check(Schema::Fmi2ModelDescription, torn.as_bytes()).unwrap().is_empty());
    }

    #[test]
    fn ssp_files_are_checked_by_their_extension() {
        let schemas = Schemas::new().unwrap();
        assert_eq!(Schema::for_ssp_file("a/B.SSV"), Some(Schema::SspParameterValues));
        assert_eq!(Schema::for_ssp_file("x.fmu"), None);
        let ssd = r#"<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="s">
  <ssd:System name="s"/>
</ssd:SystemStructureDescription>"#;
        assert_eq!(schemas.check(Schema::SspSystemStructure, ssd.as_bytes()).unwrap(), vec![]);
        let found = schemas.check(Schema::SspSystemStructure, ssd.replace(r#" name="s">"#, ">").as_bytes()).unwrap();
        assert!(found.iter().any(|v| v.message.contains("name")), "{found:?}");
    }
}
