//! The results writer: an observer that writes a CSV as the run goes, so
//! that a failure part-way keeps the rows so far, and a crash of the whole
//! process loses few: completed rows reach the operating system in whole
//! rows (one write of whole lines), at most 256 rows ([`ROWS_PER_BLOCK`]
//! pending and one block being written) and [`MAX_DELAY`] of wall time
//! after they are complete. A row is never cut.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::observer::{Column, Ended, Flow, Observer};
use crate::Error;

/// Rows handed to the writer at once, at most. A block is handed over only
/// once the one before is written.
pub const ROWS_PER_BLOCK: usize = 128;
/// Longest a completed row waits before it is handed to the writer.
pub const MAX_DELAY: Duration = Duration::from_millis(100);

/// Writes `time` and every column, a row at the start and every
/// `every`-th communication point after it (and at the last).
pub struct CsvWriter {
    path: PathBuf,
    every: u64,
    own_thread: bool,
    rows: Option<RowWriter>,
}

impl CsvWriter {
    pub fn new(path: &Path, every: u64, own_thread: bool) -> Self {
        CsvWriter { path: path.to_path_buf(), every: every.max(1), own_thread, rows: None }
    }

    fn failed(&self, e: impl std::fmt::Display) -> Error {
        Error::new(format!("cannot write {}: {e}", self.path.display()))
    }
}

/// A results file made anew. An old file at the path is unlinked first,
/// not truncated: ext4 writes back a file that was truncated and rewritten
/// when it is closed, which cost a run of the rig about 0.3 ms of its 4.5 ms
/// start-up when it wrote over its last results. A symbolic link is
/// written through, as before.
fn fresh_file(path: &Path) -> Result<std::fs::File, Error> {
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file()) {
        let _ = std::fs::remove_file(path);
    }
    std::fs::File::create(path).map_err(|e| Error::new(format!("cannot create {}: {e}", path.display())))
}

impl Observer for CsvWriter {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        let mut header = csv::Writer::from_writer(Vec::new());
        header
            .write_record(std::iter::once("time").chain(columns.iter().map(|c| c.name.as_str())))
            .map_err(|e| self.failed(e))?;
        let header = header.into_inner().map_err(|e| self.failed(e))?;
        let mut file = fresh_file(&self.path)?;
        file.write_all(&header).map_err(|e| self.failed(e))?;
        self.rows = Some(RowWriter::start(file, columns.len() + 1, self.own_thread));
        Ok(())
    }

    fn wants(&self, step: u64, last: bool) -> bool {
        last || step.is_multiple_of(self.every)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        if let Some(rows) = &mut self.rows {
            rows.push(t, values);
        }
        Ok(Flow::Continue)
    }

    fn finish(&mut self, _: &Ended) -> Result<(), Error> {
        match self.rows.take() {
            Some(rows) => rows.finish().map_err(|e| self.failed(e)),
            None => Ok(()),
        }
    }

    fn rescue(&self) -> Option<Box<dyn Fn() + Send>> {
        let rows = self.rows.as_ref()?;
        let rescue = Rescue { pending: rows.pending.clone(), sink: rows.sink.handle() };
        Some(Box::new(move || rescue.flush(Duration::from_secs(5))))
    }
}

/// Rows pushed and not yet handed to the writer.
struct Pending {
    rows: Vec<f64>,
    since: Instant,
}

/// What a block of rows becomes: text of whole lines, written at once.
fn format_rows(text: &mut Vec<u8>, number: &mut zmij::Buffer, block: &[f64], width: usize) {
    text.clear();
    for row in block.chunks(width) {
        for (k, v) in row.iter().enumerate() {
            text.extend_from_slice(number.format(*v).as_bytes());
            text.push(if k + 1 == width { b'\n' } else { b',' });
        }
    }
}

/// The file and its formatting scratch.
struct Output {
    file: std::fs::File,
    number: zmij::Buffer,
    text: Vec<u8>,
    width: usize,
    failed: Option<std::io::Error>,
}

impl Output {
    fn write(&mut self, block: &[f64]) {
        if self.failed.is_none() && !block.is_empty() {
            format_rows(&mut self.text, &mut self.number, block, self.width);
            self.failed = self.file.write_all(&self.text).err();
        }
    }
}

enum Job {
    Rows(Vec<f64>),
    /// Answer once every earlier job is written.
    Sync(SyncSender<()>),
}

/// Serially stepped runs hand the blocks to a thread of their own, so that
/// the stepping loop only copies numbers; the buffers come back to be
/// reused, so there is no allocation per row. Parallel runs write on the
/// stepping thread: a third busy thread on two cores costs more than it saves.
enum Sink {
    Thread { jobs: SyncSender<Job>, spare: Receiver<Vec<f64>>, writer: std::thread::JoinHandle<std::io::Result<()>> },
    Inline { out: Arc<Mutex<Output>> },
}

/// A sink as another thread may use it.
#[derive(Clone)]
enum SinkHandle {
    Thread(SyncSender<Job>),
    Inline(Arc<Mutex<Output>>),
}

impl Sink {
    fn handle(&self) -> SinkHandle {
        match self {
            Sink::Thread { jobs, .. } => SinkHandle::Thread(jobs.clone()),
            Sink::Inline { out } => SinkHandle::Inline(out.clone()),
        }
    }
}

impl SinkHandle {
    fn write(&self, block: Vec<f64>) {
        match self {
            SinkHandle::Thread(jobs) => {
                let _ = jobs.send(Job::Rows(block));
            }
            SinkHandle::Inline(out) => out.lock().unwrap_or_else(|e| e.into_inner()).write(&block),
        }
    }
}

/// Hands everything pushed so far to the file, for a watchdog on another
/// thread while the run is stuck.
struct Rescue {
    pending: Arc<Mutex<Pending>>,
    sink: SinkHandle,
}

impl Rescue {
    /// Writes every row pushed so far, waiting at most `patience`.
    fn flush(&self, patience: Duration) {
        let rows = std::mem::take(&mut self.pending.lock().unwrap_or_else(|e| e.into_inner()).rows);
        self.sink.write(rows);
        if let SinkHandle::Thread(jobs) = &self.sink {
            let (ack, done) = sync_channel(1);
            if jobs.send(Job::Sync(ack)).is_ok() {
                let _ = done.recv_timeout(patience);
            }
        }
    }
}

struct RowWriter {
    width: usize,
    pending: Arc<Mutex<Pending>>,
    /// Rows pushed since the clock was last read.
    unchecked: usize,
    /// A block is with the writer thread and not yet given back.
    outstanding: bool,
    sink: Sink,
}

impl RowWriter {
    const BLOCKS: usize = 4;

    fn start(file: std::fs::File, width: usize, own_thread: bool) -> Self {
        let pending = Arc::new(Mutex::new(Pending { rows: Vec::with_capacity(width * ROWS_PER_BLOCK), since: Instant::now() }));
        let mut out = Output { file, number: zmij::Buffer::new(), text: Vec::new(), width, failed: None };
        if !own_thread {
            return RowWriter {
                width,
                pending,
                unchecked: 0,
                outstanding: false,
                sink: Sink::Inline { out: Arc::new(Mutex::new(out)) },
            };
        }
        let (jobs, queue) = sync_channel::<Job>(Self::BLOCKS);
        let (give_back, spare) = sync_channel(Self::BLOCKS);
        let writer = std::thread::spawn(move || {
            for job in queue {
                match job {
                    Job::Rows(mut block) => {
                        out.write(&block);
                        block.clear();
                        let _ = give_back.try_send(block);
                    }
                    Job::Sync(ack) => {
                        let _ = ack.send(());
                    }
                }
            }
            match out.failed {
                Some(e) => Err(e),
                None => out.file.flush(),
            }
        });
        RowWriter { width, pending, unchecked: 0, outstanding: false, sink: Sink::Thread { jobs, spare, writer } }
    }

    fn push(&mut self, t: f64, row: &[f64]) {
        debug_assert_eq!(row.len() + 1, self.width);
        let mut pending = self.pending.lock().unwrap_or_else(|e| e.into_inner());
        pending.rows.push(t);
        pending.rows.extend_from_slice(row);
        self.unchecked += 1;
        let full = pending.rows.len() >= self.width * ROWS_PER_BLOCK;
        // The clock is read every 16 rows: cheap, and well within MAX_DELAY.
        let due = full || (self.unchecked >= 16 && pending.since.elapsed() >= MAX_DELAY);
        if self.unchecked >= 16 {
            self.unchecked = 0;
        }
        if due {
            pending.since = Instant::now();
            match &self.sink {
                Sink::Thread { jobs, spare, .. } => {
                    // The block before must be on disk first: so rows are never
                    // more than two blocks away from the operating system.
                    let returned = if self.outstanding { spare.recv().ok() } else { spare.try_recv().ok() };
                    let next = returned.unwrap_or_else(|| Vec::with_capacity(self.width * ROWS_PER_BLOCK));
                    self.outstanding = true;
                    let block = std::mem::replace(&mut pending.rows, next);
                    drop(pending);
                    let _ = jobs.send(Job::Rows(block));
                }
                Sink::Inline { out } => {
                    out.lock().unwrap_or_else(|e| e.into_inner()).write(&pending.rows);
                    pending.rows.clear();
                }
            }
        }
    }

    /// Writes what is left and waits for the file to be complete.
    fn finish(self) -> std::io::Result<()> {
        let rows = std::mem::take(&mut self.pending.lock().unwrap_or_else(|e| e.into_inner()).rows);
        match self.sink {
            Sink::Thread { jobs, writer, .. } => {
                let _ = jobs.send(Job::Rows(rows));
                // The closed channel ends the writer's loop.
                drop(jobs);
                writer.join().unwrap_or_else(|_| Err(std::io::Error::other("the results writer panicked")))
            }
            Sink::Inline { out } => {
                let mut out = out.lock().unwrap_or_else(|e| e.into_inner());
                out.write(&rows);
                match out.failed.take() {
                    Some(e) => Err(e),
                    None => out.file.flush(),
                }
            }
        }
    }
}

/// Writes a MAT-file (version 4, which scipy.io.loadmat and MATLAB read) at
/// the end of the run: a matrix `data` (a row per sample: time, then the
/// recorded variables) and a char matrix `names` (a row per column of
/// `data`, the first `time`). It keeps every row in memory until then.
pub struct MatWriter {
    path: PathBuf,
    every: u64,
    columns: Vec<String>,
    rows: Vec<f64>,
}

impl MatWriter {
    pub fn new(path: &Path, every: u64) -> Self {
        MatWriter { path: path.to_path_buf(), every: every.max(1), columns: vec![], rows: vec![] }
    }
}

/// One MAT v4 matrix: header (type, rows, columns, imaginary flag, name
/// length), the name with its NUL, then the values column by column.
fn mat4_matrix(out: &mut Vec<u8>, name: &str, text: bool, rows: usize, columns: usize, column_major: &[f64]) {
    // Type MOPT: little-endian IEEE (M = 0), double (P = 0), full (T = 0) or text (T = 1).
    let header = [if text { 1i32 } else { 0 }, rows as i32, columns as i32, 0, name.len() as i32 + 1];
    for h in header {
        out.extend_from_slice(&h.to_le_bytes());
    }
    out.extend_from_slice(name.as_bytes());
    out.push(0);
    for v in column_major {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

impl Observer for MatWriter {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.columns = std::iter::once("time".to_string()).chain(columns.iter().map(|c| c.name.clone())).collect();
        // Fail now, not after the run, if the file cannot be written.
        fresh_file(&self.path)?;
        Ok(())
    }

    fn wants(&self, step: u64, last: bool) -> bool {
        last || step.is_multiple_of(self.every)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        self.rows.push(t);
        self.rows.extend_from_slice(values);
        Ok(Flow::Continue)
    }

    fn finish(&mut self, _: &Ended) -> Result<(), Error> {
        let width = self.columns.len();
        let n = self.rows.len() / width.max(1);
        let mut data = Vec::with_capacity(self.rows.len());
        for c in 0..width {
            data.extend((0..n).map(|r| self.rows[r * width + c]));
        }
        let longest = self.columns.iter().map(|c| c.chars().count()).max().unwrap_or(0);
        let padded: Vec<Vec<char>> =
            self.columns.iter().map(|c| c.chars().chain(std::iter::repeat(' ')).take(longest).collect()).collect();
        let mut names = Vec::with_capacity(width * longest);
        for k in 0..longest {
            names.extend(padded.iter().map(|row| row[k] as u32 as f64));
        }
        let mut out = Vec::new();
        mat4_matrix(&mut out, "data", false, n, width, &data);
        mat4_matrix(&mut out, "names", true, width, longest, &names);
        std::fs::write(&self.path, out).map_err(|e| Error::new(format!("cannot write {}: {e}", self.path.display())))
    }
}

/// The columns `patterns` pick (shell globs on `component.variable`, any
/// of them); every column when there are none. An unmatched pattern is an
/// error that lists what there is.
pub fn select(columns: &[Column], patterns: &[String]) -> Result<Vec<usize>, Error> {
    if patterns.is_empty() {
        return Ok((0..columns.len()).collect());
    }
    let globs = patterns
        .iter()
        .map(|p| glob::Pattern::new(p).map_err(|e| Error::new(format!("--record \"{p}\": {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    for (g, p) in globs.iter().zip(patterns) {
        if !columns.iter().any(|c| g.matches(&c.name)) {
            let names: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
            return Err(Error::new(format!("--record \"{p}\" matches no output; the outputs are {}", names.join(", "))));
        }
    }
    Ok((0..columns.len()).filter(|&k| globs.iter().any(|g| g.matches(&columns[k].name))).collect())
}

/// Every how many steps a row is written for an output interval; the
/// interval must be a whole multiple of the step.
pub fn every(interval: Option<f64>, step: f64) -> Result<u64, Error> {
    let Some(dt) = interval else { return Ok(1) };
    let k = (dt / step).round();
    if !(k >= 1.0 && (k * step - dt).abs() <= 1e-9 * dt.abs()) {
        return Err(Error::new(format!(
            "the output interval {dt} is not a whole multiple of the step {step}; try {}",
            k.max(1.0) * step
        )));
    }
    Ok(k as u64)
}

/// An observer that passes on only some columns to another.
pub struct Recorded<O> {
    pub inner: O,
    patterns: Vec<String>,
    picked: Vec<usize>,
    row: Vec<f64>,
}

impl<O: Observer> Recorded<O> {
    pub fn new(inner: O, patterns: Vec<String>) -> Self {
        Recorded { inner, patterns, picked: vec![], row: vec![] }
    }
}

impl<O: Observer> Observer for Recorded<O> {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        self.picked = select(columns, &self.patterns)?;
        self.row = Vec::with_capacity(self.picked.len());
        let chosen: Vec<Column> = self.picked.iter().map(|&k| columns[k].clone()).collect();
        self.inner.start(&chosen)
    }

    fn wants(&self, step: u64, last: bool) -> bool {
        self.inner.wants(step, last)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        self.row.clear();
        self.row.extend(self.picked.iter().map(|&k| values[k]));
        self.inner.sample(t, &self.row)
    }

    fn finish(&mut self, ended: &Ended) -> Result<(), Error> {
        self.inner.finish(ended)
    }

    fn rescue(&self) -> Option<Box<dyn Fn() + Send>> {
        self.inner.rescue()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mat4_file_has_its_headers_names_and_column_major_data() {
        let dir = std::env::temp_dir().join(format!("mat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.mat");
        let mut w = MatWriter::new(&path, 1);
        w.start(&[Column { name: "a.x".into(), unit: None }]).unwrap();
        w.sample(0.0, &[1.0]).unwrap();
        w.sample(0.5, &[2.0]).unwrap();
        w.finish(&Ended::Completed).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let int = |at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        assert_eq!((int(0), int(4), int(8), int(12), int(16)), (0, 2, 2, 0, 5));
        assert_eq!(&bytes[20..25], b"data\0");
        let f = |k: usize| f64::from_le_bytes(bytes[25 + 8 * k..33 + 8 * k].try_into().unwrap());
        assert_eq!([f(0), f(1), f(2), f(3)], [0.0, 0.5, 1.0, 2.0], "column by column: time, then a.x");
        let _ = std::fs::remove_dir_all(dir);
    }
}
