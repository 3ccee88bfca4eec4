//! Property tests of what reads untrusted input: the modelDescription
//! parser, the SSD reader and the unpacker. Whatever the bytes, they give a
//! value or an error, never a panic, and what they accept is well formed.
//! CI runs a bounded number of cases; `tests/fuzz.sh` runs long campaigns
//! (PROPTEST_CASES).

use std::io::Write;
use std::path::Path;

use master::archive::{unpack, Budget};
use master::fmu::ModelDescription;
use master::spec::SystemSpec;
use proptest::prelude::*;

const MODEL_DESCRIPTION: &str = include_str!("../../../xml/valve.xml");
const SSD: &str = include_str!("../../../xml/rig.ssd");

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256)
}

/// A text with some of its bytes replaced, cut or duplicated.
fn mutated(text: &'static str) -> impl Strategy<Value = String> {
    let n = text.len();
    prop::collection::vec((0..n, any::<u8>(), 0..3u8), 1..8).prop_map(move |edits| {
        let mut bytes = text.as_bytes().to_vec();
        for (at, byte, kind) in edits {
            if bytes.is_empty() {
                break;
            }
            let at = at.min(bytes.len() - 1);
            match kind {
                0 => bytes[at] = byte,
                1 => bytes.truncate(at),
                _ => {
                    let copy = bytes[at..(at + 40).min(bytes.len())].to_vec();
                    bytes.splice(at..at, copy);
                }
            }
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn model_descriptions_parse_or_fail_cleanly(text in mutated(MODEL_DESCRIPTION)) {
        if let Ok(md) = ModelDescription::parse(&text) {
            for v in &md.model_variables.variables {
                let _ = (v.kind(), v.causality(), v.bounds());
            }
        }
    }

    #[test]
    fn system_descriptions_read_or_fail_cleanly(text in mutated(SSD)) {
        if let Ok(spec) = SystemSpec::from_ssd(&text, Path::new("/nonexistent"), "fuzz") {
            prop_assert!(!spec.components.is_empty());
            for c in &spec.components {
                prop_assert!(c.source.starts_with("/nonexistent"), "{:?} left the package", c.source);
            }
        }
    }

    #[test]
    fn archives_unpack_or_fail_cleanly(edits in prop::collection::vec((0..4096usize, any::<u8>()), 0..16), cut in 0..4096usize) {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("modelDescription.xml", options).unwrap();
        zip.write_all(MODEL_DESCRIPTION.as_bytes()).unwrap();
        zip.start_file("resources/data.bin", options).unwrap();
        zip.write_all(&[7u8; 3000]).unwrap();
        let mut bytes = zip.finish().unwrap().into_inner();
        for (at, byte) in edits {
            let at = at % bytes.len();
            bytes[at] = byte;
        }
        bytes.truncate(bytes.len().min(cut.max(1) * 2));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("fuzz.fmu");
        std::fs::write(&path, &bytes).unwrap();
        std::env::set_var("XDG_CACHE_HOME", dir.path().join("cache"));
        if let Ok(unpacked) = unpack(&path, &Budget::new()) {
            prop_assert!(unpacked.path().starts_with(dir.path().join("cache")));
        }
    }
}
