//! Packing only: an FMU archive from a built library, which itself tells
//! its modelDescription (the one symbol besides the FMI functions,
//! [`fmi2_export::DESCRIPTION_SYMBOL`]), and an SSP package from an SSD and
//! the FMUs its components name. It knows no model.

use std::ffi::{c_char, CStr};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use quick_xml::events::Event;
use quick_xml::reader::Reader;

/// What an FMU archive is made of.
pub struct Packed {
    pub identifier: String,
    pub model_description: String,
    pub binary: Vec<u8>,
}

/// Reads a built FMU library and asks it for its modelDescription.
pub fn read_library(library: &Path) -> Result<Packed, String> {
    let what = library.display();
    let binary =
        std::fs::read(library).map_err(|e| format!("cannot read {what}: {e}; build it first with `cargo build --release`"))?;
    // SAFETY: the library is one of this workspace's FMU builds (the
    // packager's caller names it); loading it runs no code but Rust's
    // static initializers, and the symbol has the type the export_fmu!
    // macro gives it.
    let text = unsafe {
        let lib = libloading::Library::new(library).map_err(|e| format!("cannot load {what}: {e}"))?;
        let symbol = format!("{}\0", fmi2_export::DESCRIPTION_SYMBOL);
        let describe: libloading::Symbol<unsafe extern "C" fn() -> *const c_char> = lib.get(symbol.as_bytes()).map_err(|_| {
            format!("{what} does not export {}: is it built with fmi2_export::export_fmu!?", fmi2_export::DESCRIPTION_SYMBOL)
        })?;
        let ptr = describe();
        if ptr.is_null() {
            return Err(format!("{what} has no modelDescription of its own (its variables depend on its resources)"));
        }
        CStr::from_ptr(ptr).to_string_lossy().into_owned()
    };
    let identifier = attribute_of(&text, "CoSimulation", "modelIdentifier")
        .ok_or_else(|| format!("{what}: its modelDescription has no CoSimulation modelIdentifier"))?;
    Ok(Packed { identifier, model_description: text, binary })
}

/// The first value of `attribute` on an element named `element`.
fn attribute_of(xml: &str, element: &str, attribute: &str) -> Option<String> {
    attributes_of(xml, element, attribute).into_iter().next()
}

fn attributes_of(xml: &str, element: &str, attribute: &str) -> Vec<String> {
    let mut reader = Reader::from_str(xml);
    let mut found = Vec::new();
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) if e.local_name().as_ref() == element => {
                for a in e.attributes().flatten() {
                    if a.key.local_name().as_ref() == attribute {
                        if let Ok(v) = a.normalized_value(quick_xml::XmlVersion::Implicit1_0) {
                            found.push(v.into_owned());
                        }
                    }
                }
            }
            Ok(Event::Eof) | Err(_) => return found,
            _ => {}
        }
    }
}

/// A page listing the variables, for the FMU's documentation/.
pub fn documentation_html(model_description: &str) -> String {
    let escape = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let mut reader = Reader::from_str(model_description);
    let mut rows = String::new();
    let mut row: Vec<String> = Vec::new();
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                let get = |k: &str| {
                    e.attributes()
                        .flatten()
                        .find(|a| a.key.as_ref() == k)
                        .and_then(|a| a.normalized_value(quick_xml::XmlVersion::Implicit1_0).ok().map(|v| escape(&v)))
                        .unwrap_or_default()
                };
                match e.local_name().as_ref() {
                    "ScalarVariable" => {
                        row = vec![get("name"), get("valueReference"), String::new(), get("causality"), get("description")];
                    }
                    kind @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration") if !row.is_empty() => {
                        row[2] = kind.to_string();
                        rows.push_str(&format!(
                            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                            row[0],
                            row[1],
                            row[2],
                            row[3],
                            get("unit"),
                            get("start"),
                            row[4]
                        ));
                        row.clear();
                    }
                    _ => {}
                }
            }
            Ok(Event::Eof) | Err(_) => break,
            _ => {}
        }
    }
    let id = escape(&attribute_of(model_description, "CoSimulation", "modelIdentifier").unwrap_or_default());
    let desc = escape(&attribute_of(model_description, "fmiModelDescription", "description").unwrap_or_default());
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{id}</title></head><body>\n\
         <h1>{id}</h1>\n<p>{desc}</p>\n\
         <p>FMI 2.0 Co-Simulation, linux64 binary. Outputs change only in fmi2DoStep (no direct feedthrough); \
         all quantities are SI, pressures absolute.</p>\n\
         <table border=\"1\"><tr><th>name</th><th>value reference</th><th>type</th><th>causality</th>\
         <th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n"
    )
}

/// Writes `out/<identifier>.fmu`.
pub fn write_fmu(packed: &Packed, out: &Path) -> Result<PathBuf, String> {
    let path = out.join(format!("{}.fmu", packed.identifier));
    let file = File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).unix_permissions(0o644);
    let documentation = documentation_html(&packed.model_description);
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), packed.model_description.as_bytes()),
        (format!("binaries/linux64/{}.so", packed.identifier), &packed.binary),
        ("documentation/index.html".into(), documentation.as_bytes()),
    ];
    for (name, data) in entries {
        let options = if name.ends_with(".so") { options.unix_permissions(0o755) } else { options };
        zip.start_file(name.as_str(), options).map_err(|e| e.to_string())?;
        zip.write_all(data).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(path)
}

/// Writes an SSP: `ssd` as SystemStructure.ssd, and each FMU its components
/// name as `resources/<file>.fmu`, taken from `fmus`.
pub fn write_ssp(ssd: &Path, fmus: &Path, out: &Path) -> Result<PathBuf, String> {
    let text = std::fs::read_to_string(ssd).map_err(|e| format!("cannot read {}: {e}", ssd.display()))?;
    let mut sources = attributes_of(&text, "Component", "source");
    sources.sort_unstable();
    sources.dedup();
    let file = File::create(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflated = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("SystemStructure.ssd", deflated).map_err(|e| e.to_string())?;
    zip.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
    for source in sources {
        let name = source
            .strip_prefix("resources/")
            .filter(|n| !n.contains('/') && n.ends_with(".fmu"))
            .ok_or_else(|| format!("{}: component source \"{source}\" is not resources/<name>.fmu", ssd.display()))?;
        let path = fmus.join(name);
        let data = std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        zip.start_file(source.as_str(), stored).map_err(|e| e.to_string())?;
        zip.write_all(&data).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(out.to_path_buf())
}
