//! `master study`: runs a study file's cases and writes `DIR/results.csv`
//! in case order, a row as soon as it and the rows before it are done, so
//! that a killed study keeps its rows and `--resume` goes on after them.

use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use master::study::{run_study, Isolation, Study};
use master::Error;

#[derive(clap::Args)]
pub struct StudyArgs {
    /// The study file (TOML).
    file: PathBuf,
    /// The folder for results.csv (and cases/ with --series).
    #[arg(long)]
    out: PathBuf,
    /// Cases run at a time, each thread loading the system once [default: the cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Go on after the rows an earlier, interrupted run of the same study wrote.
    #[arg(long)]
    resume: bool,
    /// Also write each case's time series to cases/<case>.csv.
    #[arg(long)]
    series: bool,
    /// Run the cases in worker processes: a case whose FMU crashes, aborts
    /// or (with --step-timeout) hangs fails with the reason, and the study goes on.
    #[arg(long)]
    isolate: bool,
    /// With --isolate: a case whose doStep takes longer than this [s] fails.
    #[arg(long, value_name = "SECONDS", requires = "isolate")]
    step_timeout: Option<f64>,
}

/// How many rows of this study `path` already holds; a torn last row is cut off.
fn rows_written(path: &Path, header: &[String]) -> Result<usize, Error> {
    let fail = |e: &dyn std::fmt::Display| Error::new(format!("--resume: {}: {e}", path.display()));
    let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_path(path).map_err(|e| fail(&e))?;
    let found: Vec<String> = reader.headers().map_err(|e| fail(&e))?.iter().map(String::from).collect();
    if found != header {
        return Err(fail(&"its columns are not this study's; not resuming"));
    }
    let (mut rows, mut end) = (0, reader.position().byte());
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).unwrap_or(false) {
        let complete = record.len() == header.len() && reader.position().byte() > end;
        if !complete || record.get(0) != Some(rows.to_string().as_str()) {
            break;
        }
        rows += 1;
        end = reader.position().byte();
    }
    let file = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| fail(&e))?;
    file.set_len(end).map_err(|e| fail(&e))?;
    Ok(rows)
}

/// Runs the study; Ok(true) when every case ran.
pub fn study(args: StudyArgs) -> Result<bool, Error> {
    let study = Study::from_file(&args.file)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::new(format!("cannot create {}: {e}", args.out.display())))?;
    let series = args.series.then(|| args.out.join("cases"));
    if let Some(dir) = &series {
        std::fs::create_dir_all(dir).map_err(|e| Error::new(format!("cannot create {}: {e}", dir.display())))?;
    }
    let path = args.out.join("results.csv");
    let header = study.header();
    let first = if args.resume && path.exists() { rows_written(&path, &header)? } else { 0 };
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(first > 0)
        .write(true)
        .truncate(first == 0)
        .open(&path)
        .map_err(|e| Error::new(format!("cannot write {}: {e}", path.display())))?;
    file.seek(std::io::SeekFrom::End(0)).map_err(|e| Error::new(format!("cannot write {}: {e}", path.display())))?;
    let mut writer = csv::WriterBuilder::new().has_headers(false).from_writer(file);
    let write_error = |e: &dyn std::fmt::Display| Error::new(format!("cannot write {}: {e}", path.display()));
    if first == 0 {
        writer.write_record(&header).map_err(|e| write_error(&e))?;
    }
    let total = study.cases.len();
    let bar = indicatif::ProgressBar::new((total - first) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {per_sec}, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut failed = 0;
    let began = std::time::Instant::now();
    let step_timeout = match args.step_timeout {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
        Some(s) => return Err(Error::new(format!("--step-timeout {s}: expected a positive number of seconds"))),
    };
    let isolation = args.isolate.then_some(Isolation { step_timeout });
    run_study(&study, first..total, jobs, series.as_deref(), isolation, |k, outcome| {
        let row = study.row(k, outcome);
        failed += outcome.is_err() as usize;
        writer.write_record(&row).and_then(|()| writer.flush().map_err(csv::Error::from)).map_err(|e| write_error(&e))?;
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    writer.into_inner().map_err(|e| write_error(&e.error()))?.flush().map_err(|e| write_error(&e))?;
    let ran = total - first;
    let resumed = if first > 0 { format!(" after the {first} already written") } else { String::new() };
    eprintln!(
        "ran {ran} case{}{resumed} in {:.2} s, {failed} failed; wrote {}",
        if ran == 1 { "" } else { "s" },
        began.elapsed().as_secs_f64(),
        path.display()
    );
    Ok(failed == 0)
}
