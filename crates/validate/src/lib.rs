//! `master validate`: every problem of an FMU or an SSP system against
//! FMI 2.0 and SSP 1.0. Each XML file is checked against its normative
//! schema ([`schema`], libxml2), then a modelDescription against the rules
//! fmpy.validation checks ([`model`]), and a system by reading it as the
//! engine does and, when all its parts are valid, by loading it.

pub mod model;
pub mod names;
pub mod schema;

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use master::archive::{unpack, Budget};
use master::spec::SystemSpec;
use master::system::System;
use master::Error;

use schema::{Schema, Schemas};

/// What `validate` found.
#[derive(Debug, Default)]
pub struct Report {
    /// What was checked, one line each.
    pub checked: Vec<String>,
    /// Every problem, each naming its file (and line, where known).
    pub problems: Vec<String>,
    /// What is valid but worth knowing (such as an FMU that cannot run here).
    pub notes: Vec<String>,
}

impl Report {
    pub fn is_valid(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Validates an `.fmu`, `.ssp` or `.ssd`; `variant` picks one SSD of an
/// `.ssp` (by default all are checked).
pub fn validate(path: &Path, variant: Option<&str>) -> Result<Report, Error> {
    if !path.is_file() {
        return Err(Error::new(format!("{} is not a file", path.display())));
    }
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if variant.is_some() && extension != "ssp" {
        return Err(Error::new(format!("{}: a variant names one of the SSDs of an .ssp; this is not one", path.display())));
    }
    let mut cx = Checker { schemas: Schemas::new()?, report: Report::default() };
    match extension.as_str() {
        "fmu" => fmu(path, &path.display().to_string(), &mut cx),
        "ssp" => ssp(path, variant, &mut cx)?,
        "ssd" => {
            let base = path.parent().unwrap_or(Path::new("."));
            ssd(path, base, path, None, &mut HashSet::new(), &mut cx);
        }
        _ => return Err(Error::new(format!("{}: expected a .fmu, .ssp or .ssd file", path.display()))),
    }
    Ok(cx.report)
}

/// What a validation carries: the schemas, written out once, and the report.
struct Checker {
    schemas: Schemas,
    report: Report,
}

fn schema_problems(schema: Schema, xml: &[u8], file: &str, cx: &mut Checker) -> bool {
    match cx.schemas.check(schema, xml) {
        Ok(violations) => {
            let clean = violations.is_empty();
            cx.report.problems.extend(violations.into_iter().map(|v| match v.line {
                Some(line) => format!("{file}, line {line}: {}", v.message),
                None => format!("{file}: {}", v.message),
            }));
            clean
        }
        Err(e) => {
            cx.report.problems.push(format!("{file}: the schema check could not run: {e}"));
            false
        }
    }
}

/// fmpy's archive rule: entry names use forward slashes.
fn archive_problems(path: &Path, what: &str, cx: &mut Checker) {
    let names = std::fs::File::open(path)
        .map_err(|e| e.to_string())
        .and_then(|f| zip::ZipArchive::new(f).map_err(|e| e.to_string()))
        .and_then(|z| z.file_names().map(|n| n.map(|n| n.to_string())).collect::<Result<Vec<_>, _>>().map_err(|e| e.to_string()));
    match names {
        Ok(names) => cx.report.problems.extend(
            names.iter().filter(|n| n.contains('\\')).map(|n| format!("{what}: the entry \"{n}\" has a backslash in its path")),
        ),
        Err(e) => cx.report.problems.push(format!("{what}: not a ZIP archive: {e}")),
    }
}

fn fmu(path: &Path, what: &str, cx: &mut Checker) {
    cx.report.checked.push(format!("{what}: FMI 2.0 schema and rules"));
    let before = cx.report.problems.len();
    archive_problems(path, what, cx);
    if cx.report.problems.len() > before {
        return;
    }
    let unpacked = match unpack(path, &Budget::new()) {
        Ok(u) => u,
        Err(e) => return cx.report.problems.push(e.to_string()),
    };
    let file = format!("{what}: modelDescription.xml");
    let Ok(xml) = std::fs::read(unpacked.path().join("modelDescription.xml")) else {
        return cx.report.problems.push(format!("{what} has no modelDescription.xml"));
    };
    if !schema_problems(Schema::Fmi2ModelDescription, &xml, &file, cx) {
        cx.report.notes.push(format!("{what}: the FMI rules were not checked, since the schema check failed"));
        return;
    }
    let Ok(text) = String::from_utf8(xml) else {
        return cx.report.problems.push(format!("{file}: not UTF-8"));
    };
    let (description, rules) = model::problems(&text);
    let valid = rules.is_empty();
    cx.report.problems.extend(rules.into_iter().map(|p| format!("{file}: {p}")));
    if let Some(description) = description.filter(|_| valid) {
        runnable_here(&description, unpacked.path(), what, cx);
    }
}

/// Whether this master can run the FMU: a valid FMU may lack the linux64 binary.
fn runnable_here(description: &master::fmu::ModelDescription, dir: &Path, what: &str, cx: &mut Checker) {
    let Some(cs) = &description.co_simulation else { return };
    let binary = dir.join("binaries/linux64").join(format!("{}.so", cs.model_identifier));
    if !binary.is_file() {
        cx.report
            .notes
            .push(format!("{what}: binaries/linux64/{}.so is missing, so this master cannot run it here", cs.model_identifier));
    } else if let Err(e) = master::fmu::check_elf(&binary) {
        cx.report.problems.push(e.to_string());
    }
}

fn ssp(path: &Path, variant: Option<&str>, cx: &mut Checker) -> Result<(), Error> {
    let what = path.display().to_string();
    let before = cx.report.problems.len();
    archive_problems(path, &what, cx);
    if cx.report.problems.len() > before {
        return Ok(());
    }
    let unpacked = unpack(path, &Budget::new())?;
    let variants = System::variants(path)?;
    let chosen: Vec<String> = match variant {
        Some(v) if variants.iter().any(|n| n == v) => vec![v.to_string()],
        Some(v) => return Err(Error::new(format!("{what} has no {v}.ssd; its system structures are {}", variants.join(", ")))),
        None if variants.is_empty() => {
            cx.report.problems.push(format!("{what}: there is no .ssd at its top level (SSP 1.0 needs SystemStructure.ssd)"));
            return Ok(());
        }
        None => variants,
    };
    if !chosen.iter().any(|v| v == "SystemStructure") && variant.is_none() {
        cx.report.problems.push(format!("{what}: SSP 1.0 needs a SystemStructure.ssd at its top level"));
    }
    let mut seen = HashSet::new();
    for name in chosen {
        let file = unpacked.path().join(format!("{name}.ssd"));
        let what = format!("{what}: {name}.ssd");
        ssd(&file, unpacked.path(), path, Some((&name, &what)), &mut seen, cx);
    }
    Ok(())
}

/// One SSD: its schema, then the engine's reading of it, then its files
/// (each FMU once over all variants), then a load when all that is clean.
fn ssd(file: &Path, base: &Path, system: &Path, variant: Option<(&str, &str)>, seen: &mut HashSet<PathBuf>, cx: &mut Checker) {
    let what = variant.map_or_else(|| file.display().to_string(), |(_, w)| w.to_string());
    cx.report.checked.push(format!("{what}: SSP 1.0 schema and the system it describes"));
    let before = cx.report.problems.len();
    let Ok(xml) = std::fs::read(file) else {
        return cx.report.problems.push(format!("{what}: cannot be read"));
    };
    if !schema_problems(Schema::SspSystemStructure, &xml, &what, cx) {
        return;
    }
    let text = String::from_utf8_lossy(&xml);
    let spec = match SystemSpec::from_ssd(&text, base, &what) {
        Ok(spec) => spec,
        Err(e) => return cx.report.problems.push(e.to_string()),
    };
    for f in &spec.files {
        let name = f.to_string_lossy();
        let at = base.join(f);
        let label = match variant {
            Some(_) => format!("{}: {name}", system.display()),
            None => at.display().to_string(),
        };
        if name.to_ascii_lowercase().ends_with(".fmu") {
            if seen.insert(at.clone()) {
                fmu(&at, &label, cx);
            }
        } else if let Some(schema) = Schema::for_ssp_file(&name) {
            match std::fs::read(&at) {
                Ok(bytes) => {
                    schema_problems(schema, &bytes, &label, cx);
                }
                Err(e) => cx.report.problems.push(format!("{label}: cannot be read: {e}")),
            }
        }
    }
    if cx.report.problems.len() > before {
        return;
    }
    let loaded = System::load_variant(system, variant.map(|(n, _)| n), false, master::instance::Echo::stderr(5));
    if let Err(e) = loaded {
        cx.report.problems.push(e.to_string());
    }
}
