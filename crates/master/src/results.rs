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

impl Observer for CsvWriter {
    fn start(&mut self, columns: &[Column]) -> Result<(), Error> {
        let mut header = csv::Writer::from_writer(Vec::new());
        header
            .write_record(std::iter::once("time").chain(columns.iter().map(|c| c.name.as_str())))
            .map_err(|e| self.failed(e))?;
        let header = header.into_inner().map_err(|e| self.failed(e))?;
        let mut file =
            std::fs::File::create(&self.path).map_err(|e| Error::new(format!("cannot create {}: {e}", self.path.display())))?;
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
fn format_rows(text: &mut Vec<u8>, number: &mut ryu::Buffer, block: &[f64], width: usize) {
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
    number: ryu::Buffer,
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
        let mut out = Output { file, number: ryu::Buffer::new(), text: Vec::new(), width, failed: None };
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
