//! The results writer: an observer that writes a CSV as the run goes, so
//! that a failure part-way keeps the rows so far.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::observer::{Column, Flow, Observer};
use crate::Error;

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
        let file =
            std::fs::File::create(&self.path).map_err(|e| Error::new(format!("cannot create {}: {e}", self.path.display())))?;
        let mut csv = csv::Writer::from_writer(std::io::BufWriter::new(file));
        let header = std::iter::once("time").chain(columns.iter().map(|c| c.name.as_str()));
        csv.write_record(header).map_err(|e| self.failed(e))?;
        // The header may need quoting; numbers never do, so rows go straight to the file.
        let out = csv.into_inner().map_err(|e| self.failed(e))?;
        self.rows = Some(RowWriter::start(out, columns.len() + 1, self.own_thread));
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

    fn finish(&mut self, _: &crate::observer::Ended) -> Result<(), Error> {
        match self.rows.take() {
            Some(rows) => rows.finish().map_err(|e| self.failed(e)),
            None => Ok(()),
        }
    }
}

/// Result rows, formatted (ryu: shortest round-trip text) and written in
/// blocks. Serially stepped runs hand the blocks to a thread of their own,
/// so that the stepping loop only copies numbers; the buffers come back to
/// be reused, so there is no allocation per row. Parallel runs write on the
/// stepping thread: a third busy thread on two cores costs more than it saves.
struct RowWriter {
    width: usize,
    block: Vec<f64>,
    sink: Sink,
}

enum Sink {
    Thread {
        full: std::sync::mpsc::SyncSender<Vec<f64>>,
        spare: std::sync::mpsc::Receiver<Vec<f64>>,
        writer: std::thread::JoinHandle<std::io::Result<()>>,
    },
    Inline {
        out: Box<dyn Write + Send>,
        number: ryu::Buffer,
        failed: Option<std::io::Error>,
    },
}

fn write_rows(out: &mut impl Write, number: &mut ryu::Buffer, block: &[f64], width: usize) -> std::io::Result<()> {
    for row in block.chunks(width) {
        for (k, v) in row.iter().enumerate() {
            out.write_all(number.format(*v).as_bytes())?;
            out.write_all(if k + 1 == width { b"\n" } else { b"," })?;
        }
    }
    Ok(())
}

impl RowWriter {
    const ROWS_PER_BLOCK: usize = 256;
    const BLOCKS: usize = 4;

    fn start(mut out: impl Write + Send + 'static, width: usize, own_thread: bool) -> Self {
        let block = Vec::with_capacity(width * Self::ROWS_PER_BLOCK);
        if !own_thread {
            return RowWriter {
                width,
                block,
                sink: Sink::Inline { out: Box::new(out), number: ryu::Buffer::new(), failed: None },
            };
        }
        let (full, blocks) = std::sync::mpsc::sync_channel::<Vec<f64>>(Self::BLOCKS);
        let (give_back, spare) = std::sync::mpsc::sync_channel(Self::BLOCKS);
        let writer = std::thread::spawn(move || {
            let mut number = ryu::Buffer::new();
            let mut failed = None;
            for mut block in blocks {
                if failed.is_none() {
                    failed = write_rows(&mut out, &mut number, &block, width).err();
                }
                block.clear();
                let _ = give_back.try_send(block);
            }
            match failed {
                Some(e) => Err(e),
                None => out.flush(),
            }
        });
        RowWriter { width, block, sink: Sink::Thread { full, spare, writer } }
    }

    fn push(&mut self, t: f64, row: &[f64]) {
        debug_assert_eq!(row.len() + 1, self.width);
        self.block.push(t);
        self.block.extend_from_slice(row);
        if self.block.len() >= self.width * Self::ROWS_PER_BLOCK {
            self.flush_block();
        }
    }

    fn flush_block(&mut self) {
        match &mut self.sink {
            Sink::Thread { full, spare, .. } => {
                let next = spare.try_recv().unwrap_or_else(|_| Vec::with_capacity(self.width * Self::ROWS_PER_BLOCK));
                let _ = full.send(std::mem::replace(&mut self.block, next));
            }
            Sink::Inline { out, number, failed } => {
                if failed.is_none() {
                    *failed = write_rows(out, number, &self.block, self.width).err();
                }
                self.block.clear();
            }
        }
    }

    /// Writes what is left and waits for the file to be complete.
    fn finish(mut self) -> std::io::Result<()> {
        self.flush_block();
        match self.sink {
            Sink::Thread { full, writer, .. } => {
                // The closed channel ends the writer's loop.
                drop(full);
                writer.join().unwrap_or_else(|_| Err(std::io::Error::other("the results writer panicked")))
            }
            Sink::Inline { mut out, failed, .. } => match failed {
                Some(e) => Err(e),
                None => out.flush(),
            },
        }
    }
}
