//! `rig-reference [--length L] [--stop S] [--delta D] [--csv FILE]`: runs
//! the monolithic rig (PZ at the documented equal gain, 1 Hz) and prints its
//! wall time and final piston position, for the benchmark; with `--csv`,
//! also writes time and piston position every millisecond.

use std::io::Write;

use controller::Mode;

fn usage() -> ! {
    eprintln!("usage: rig-reference [--length L] [--stop S] [--delta D] [--csv FILE]");
    std::process::exit(2);
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut length, mut stop, mut delta, mut csv) = (0.55, 10.0, 2e-4, None);
    while let Some(a) = args.next() {
        let Some(value) = args.next() else { usage() };
        let number = || value.parse::<f64>().unwrap_or_else(|_| usage());
        match a.as_str() {
            "--length" => length = number(),
            "--stop" => stop = number(),
            "--delta" => delta = number(),
            "--csv" => csv = Some(value),
            _ => usage(),
        }
    }
    let params = rig::RigParams::new(length, Mode::PZ, controller::ControllerParams::DEFAULT.kp, 1.0);
    let began = std::time::Instant::now();
    let states = rig::reference(&params, stop, delta, 1e-3);
    let wall = began.elapsed().as_secs_f64();
    println!("wall {wall:.4} s, final x {:.6} m, {} samples", states.last().map_or(f64::NAN, |s| s.x), states.len());
    if let Some(path) = csv {
        let write = || -> std::io::Result<()> {
            let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
            writeln!(out, "time,cylinder.x")?;
            for s in &states {
                writeln!(out, "{},{}", s.t, s.x)?;
            }
            out.flush()
        };
        if let Err(e) = write() {
            eprintln!("rig-reference: cannot write {path}: {e}");
            std::process::exit(1);
        }
    }
}
