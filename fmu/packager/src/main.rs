//! `package-fmus [--out DIR] [--update-xml DIR] LIBRARY.so...`: packs each
//! built FMU library into DIR/<modelIdentifier>.fmu (default `fmu/`);
//! `--update-xml` also writes each modelDescription to DIR/<identifier>.xml,
//! the reviewed copies, after an intended interface change.
//!
//! `package-fmus ssp SYSTEM.ssd --fmus DIR --out FILE.ssp`: an SSP package of
//! the SSD and the FMUs (from DIR) its components name.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: package-fmus [--out DIR] [--update-xml DIR] LIBRARY.so...\n       \
                     package-fmus ssp SYSTEM.ssd --fmus DIR --out FILE.ssp";

fn main() -> ExitCode {
    match run(std::env::args().skip(1).collect()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("package-fmus: {e}");
            ExitCode::FAILURE
        }
    }
}

fn value(args: &mut impl Iterator<Item = String>, flag: &str) -> Result<PathBuf, String> {
    args.next().map(PathBuf::from).ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))
}

fn run(args: Vec<String>) -> Result<(), String> {
    let mut args = args.into_iter().peekable();
    if args.peek().map(String::as_str) == Some("ssp") {
        args.next();
        let (mut ssd, mut fmus, mut out) = (None, None, None);
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--fmus" => fmus = Some(value(&mut args, "--fmus")?),
                "--out" => out = Some(value(&mut args, "--out")?),
                _ if ssd.is_none() && !arg.starts_with('-') => ssd = Some(PathBuf::from(arg)),
                other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
            }
        }
        let (Some(ssd), Some(fmus), Some(out)) = (ssd, fmus, out) else { return Err(USAGE.into()) };
        let path = packager::write_ssp(&ssd, &fmus, &out)?;
        println!("packaged {}", path.display());
        return Ok(());
    }
    let (mut out, mut xml, mut libraries) = (PathBuf::from("fmu"), None, Vec::new());
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = value(&mut args, "--out")?,
            "--update-xml" => xml = Some(value(&mut args, "--update-xml")?),
            _ if !arg.starts_with('-') => libraries.push(PathBuf::from(arg)),
            other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
        }
    }
    if libraries.is_empty() {
        return Err(format!("no libraries to pack\n{USAGE}"));
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for library in libraries {
        let packed = packager::read_library(&library)?;
        if let Some(dir) = &xml {
            let path = dir.join(format!("{}.xml", packed.identifier));
            std::fs::write(&path, &packed.model_description).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            println!("updated {}", path.display());
        }
        println!("packaged {}", packager::write_fmu(&packed, &out)?.display());
    }
    Ok(())
}
