//! `master run`: load, parameterize, initialize, step, and write the CSV
//! as it goes, so that a failure part-way keeps the results so far.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use crate::input::InputTable;
use crate::system::{Ended, Scheme, System};
use crate::Error;

pub struct Options {
    pub system: PathBuf,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    pub params: Vec<String>,
    pub input: Option<PathBuf>,
    pub output: PathBuf,
    pub output_interval: Option<f64>,
    pub plot: Option<PathBuf>,
    pub scheme: Scheme,
    /// Threads for the doSteps of a Jacobi step; 1 is serial.
    pub threads: usize,
    pub logging_on: bool,
    pub progress: bool,
}

/// What a finished run reports.
pub struct Summary {
    pub simulated: f64,
    pub wall: f64,
    pub steps: u64,
    pub instances: usize,
    pub ended: Ended,
}

impl Summary {
    pub fn line(&self) -> String {
        format!(
            "simulated {:.6} s in {:.3} s wall time (real-time factor {:.1}), {} steps of {} instances",
            self.simulated,
            self.wall,
            self.simulated / self.wall.max(1e-9),
            self.steps,
            self.instances
        )
    }
}

pub fn run(options: &Options) -> Result<Summary, Error> {
    let system = System::load(&options.system, options.logging_on, 1)?;
    let overrides = options.params.iter().map(|p| system.check_parameter(p)).collect::<Result<Vec<_>, _>>()?;
    let table = options.input.as_deref().map(InputTable::read).transpose()?;
    let inputs = match &table {
        Some(t) => system.bind_inputs(t)?,
        None => vec![],
    };
    let start = system.default_start.unwrap_or(0.0);
    let stop = options.stop_time.or(system.default_stop).unwrap_or(start + 1.0);
    let h = options
        .step
        .or(system.default_step)
        .ok_or_else(|| Error::new("no communication step: give --step (neither the system nor its FMUs name one)"))?;
    if !(h > 0.0 && h.is_finite()) || !(stop > start) {
        return Err(Error::new(format!("need a positive step and a stop time after {start}; got step {h}, stop {stop}")));
    }
    let whole = ((stop - start) / h + 1e-9).floor();
    let stop = if start + whole * h < stop - 1e-9 * h && !system.variable_steps() {
        let end = start + whole * h;
        eprintln!("warning: an FMU cannot take a shorter last step, so the run ends at {end}, the last full step before {stop}");
        end
    } else {
        stop
    };
    let steps = ((stop - start) / h - 1e-9).ceil().max(0.0) as u64;
    let every = match options.output_interval {
        None => 1,
        Some(dt) if dt >= h => ((dt / h).round() as u64).max(1),
        Some(dt) => return Err(Error::new(format!("--output-interval {dt} is shorter than the step {h}"))),
    };

    system.initialize(start, &overrides, &inputs, table.as_ref())?;
    system.set_threads(options.threads);

    let file = std::fs::File::create(&options.output)
        .map_err(|e| Error::new(format!("cannot create {}: {e}", options.output.display())))?;
    let mut csv = csv::Writer::from_writer(std::io::BufWriter::new(file));
    let columns = system.columns();
    let mut header = vec!["time".to_string()];
    header.extend(columns.iter().cloned());
    csv.write_record(&header).map_err(|e| Error::new(e.to_string()))?;
    // The header may need quoting; numbers never do, so rows go straight to the file.
    let out = csv.into_inner().map_err(|e| Error::new(format!("cannot write {}: {e}", options.output.display())))?;
    let mut rows = RowWriter::start(out, columns.len() + 1, options.threads <= 1);

    let began = Instant::now();
    let bar = indicatif::ProgressBar::hidden();
    let mut shown = false;
    let mut row = Vec::with_capacity(columns.len());
    let mut kept: Vec<Vec<f64>> = Vec::new();
    let mut k: u64 = 0;
    let ended = system.run(start, h, stop, options.scheme, &inputs, table.as_ref(), |t, sys| {
        let due = k.is_multiple_of(every) || k == steps;
        k += 1;
        if options.progress && !shown && k.is_multiple_of(256) && began.elapsed().as_secs_f64() > 1.0 {
            shown = true;
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_length(steps);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% t = {msg} s, {eta} left")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        if shown && k.is_multiple_of(256) {
            bar.set_position(k);
            bar.set_message(format!("{t:.3}"));
        }
        if due {
            sys.sample(&mut row)?;
            rows.push(t, &row);
            if options.plot.is_some() {
                let mut r = vec![t];
                r.extend_from_slice(&row);
                kept.push(r);
            }
        }
        Ok(())
    });
    bar.finish_and_clear();
    rows.finish().map_err(|e| Error::new(format!("cannot write {}: {e}", options.output.display())))?;
    let wall = began.elapsed().as_secs_f64();
    let done = (k.saturating_sub(1)).min(steps);
    let simulated = match &ended {
        Ended::Completed => stop - start,
        Ended::TerminatedBy { time, .. } => time - start,
        Ended::Failed { time, .. } => time - start,
    };
    if let Some(path) = &options.plot {
        crate::plot::draw(path, &system, &header, &kept)?;
    }
    let _ = std::io::stdout().flush();
    Ok(Summary { simulated, wall, steps: done, instances: system.components.len(), ended })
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
            return RowWriter { width, block, sink: Sink::Inline { out: Box::new(out), number: ryu::Buffer::new(), failed: None } };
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
