//! Isolation (`--isolate`): the engine runs in a forked child process, so
//! that an FMU that crashes, aborts or hangs ends the child, not the
//! master. The child notes every fmi2 call on the system's [`CallClock`]
//! (shared memory) and hands each completed row to the parent through a
//! ring in shared memory; the parent runs the observers (the results
//! writer keeps every row the child completed) and, when the child dies,
//! names the instance, call and time from the clock.
//!
//! A study can run each of its workers as such a child ([`run_cases`]): a
//! crashed case is recorded as failed and a new worker takes the next.
//!
//! Forking is sound only in a process with one thread; both entry points
//! refuse otherwise.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::clock::{Call, CallClock, Running};
use crate::instance::CallError;
use crate::observer::{Column, Ended, Flow, Observer};
use crate::run::{Report, Run};
use crate::shared::SharedMemory;
use crate::system::{run_kept, Kept, System};
use crate::Error;

/// Rows the ring holds at most; the child waits when the parent is this
/// far behind. A wide system gets fewer, so that the ring stays within RING_BYTES.
const RING_ROWS: u64 = 4096;
const RING_BYTES: usize = 16 << 20;
/// Room for the child's encoded report.
const REPORT_BYTES: usize = 1 << 16;
/// How long the parent sleeps when the ring is empty.
const IDLE: Duration = Duration::from_micros(200);

/// Refuses to fork a process that runs other threads: their locks would
/// stay locked in the child.
fn single_threaded(what: &str) -> Result<(), Error> {
    let threads = std::fs::read_dir("/proc/self/task").map(|d| d.count()).unwrap_or(1);
    if threads > 1 {
        return Err(Error::new(format!("{what} forks this process, which needs it to run one thread; {threads} are running")));
    }
    Ok(())
}

/// Forks; the child runs `child` and exits without unwinding into the
/// parent's code or running its destructors.
fn fork(child: impl FnOnce()) -> Result<libc::pid_t, Error> {
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    // SAFETY: the process runs one thread (checked by the callers), so the
    // child's copy holds no lock another thread took.
    let pid = unsafe { libc::fork() };
    if pid < 0 {
        return Err(Error::new(format!("cannot fork: {}", std::io::Error::last_os_error())));
    }
    if pid == 0 {
        // SAFETY: asks the kernel to kill this child when its parent dies.
        unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(child));
        // SAFETY: ends the child at once; the parent's buffers and
        // destructors are the parent's to run.
        unsafe { libc::_exit(0) };
    }
    Ok(pid)
}

/// How a child ended.
enum Exit {
    Code(i32),
    Signal(i32),
}

fn wait(pid: libc::pid_t, block: bool) -> Option<Exit> {
    let mut status = 0;
    // SAFETY: waits for our own child; `status` is a valid slot.
    let got = unsafe { libc::waitpid(pid, &mut status, if block { 0 } else { libc::WNOHANG }) };
    if got != pid {
        return None;
    }
    if libc::WIFSIGNALED(status) {
        Some(Exit::Signal(libc::WTERMSIG(status)))
    } else {
        Some(Exit::Code(libc::WEXITSTATUS(status)))
    }
}

fn kill(pid: libc::pid_t) {
    // SAFETY: signals our own child.
    unsafe { libc::kill(pid, libc::SIGKILL) };
}

fn signal_name(signal: i32) -> String {
    // SAFETY: strsignal returns a static or thread-local NUL-terminated string.
    let name = unsafe { libc::strsignal(signal) };
    if name.is_null() {
        return format!("signal {signal}");
    }
    // SAFETY: not null and NUL-terminated.
    let name = unsafe { std::ffi::CStr::from_ptr(name) }.to_string_lossy();
    format!("signal {signal}, {name}")
}

/// Why a child died, in the words of its clock: which instance ran which call.
fn cause(names: &[String], running: &[Running], exit: &Exit, hung: Option<(Running, Duration)>) -> (Option<f64>, String) {
    let name = |k: usize| names.get(k).cloned().unwrap_or_else(|| format!("instance {k}"));
    if let Some((r, limit)) = hung {
        return (
            Some(r.time),
            format!(
                "{}: fmi2DoStep from t = {} had not returned after {:.1} s (--step-timeout {} s); the isolated process was killed",
                name(r.instance),
                r.time,
                r.for_seconds,
                limit.as_secs_f64()
            ),
        );
    }
    let how = match exit {
        Exit::Signal(s) => format!("killed the isolated process ({})", signal_name(*s)),
        Exit::Code(c) => format!("ended the isolated process with exit status {c}"),
    };
    match running.first() {
        Some(r) => {
            let calls: Vec<String> =
                running.iter().map(|r| format!("{}: {} from t = {}", name(r.instance), r.call.name(), r.time)).collect();
            (Some(r.time), format!("{} {how}", calls.join(" or ")))
        }
        None => (None, format!("the isolated process died outside any FMU call: {how}")),
    }
}

/// Bytes for the reports between the processes.
#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn f64(&mut self, v: f64) -> &mut Self {
        self.u64(v.to_bits())
    }
    fn str(&mut self, s: &str) -> &mut Self {
        // Long FMU messages are cut so that a report fits its room.
        let mut end = s.len().min(8192);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        self.u64(end as u64);
        self.0.extend_from_slice(&s.as_bytes()[..end]);
        self
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn u64(&mut self) -> Option<u64> {
        let (head, rest) = self.0.split_first_chunk::<8>()?;
        self.0 = rest;
        Some(u64::from_le_bytes(*head))
    }
    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    fn str(&mut self) -> Option<String> {
        let n = usize::try_from(self.u64()?).ok()?;
        let text = self.0.get(..n)?;
        self.0 = &self.0[n..];
        Some(String::from_utf8_lossy(text).into_owned())
    }
}

fn encode_report(outcome: &Result<Report, Error>) -> Vec<u8> {
    let mut w = Writer::default();
    match outcome {
        Err(e) => {
            w.u64(0).str(&e.0);
        }
        Ok(r) => {
            w.u64(1).u64(r.steps).f64(r.wall).f64(r.simulated);
            match &r.ended {
                Ended::Completed => {
                    w.u64(0);
                }
                Ended::Stopped { time } => {
                    w.u64(1).f64(*time);
                }
                Ended::TerminatedBy { instance, time } => {
                    w.u64(2).f64(*time).str(instance);
                }
                Ended::Failed { time, error } => {
                    w.u64(3).f64(*time).str(&error.instance).str(error.function).u64(error.status as u32 as u64);
                    match &error.message {
                        Some(m) => w.u64(1).str(m),
                        None => w.u64(0),
                    };
                }
                Ended::Crashed { time, cause } => {
                    w.u64(4).f64(*time).str(cause);
                }
            }
        }
    }
    w.0
}

fn decode_report(bytes: &[u8]) -> Option<Result<Report, Error>> {
    let mut r = Reader(bytes);
    if r.u64()? == 0 {
        return Some(Err(Error::new(r.str()?)));
    }
    let (steps, wall, simulated) = (r.u64()?, r.f64()?, r.f64()?);
    let ended = match r.u64()? {
        0 => Ended::Completed,
        1 => Ended::Stopped { time: r.f64()? },
        2 => {
            let time = r.f64()?;
            Ended::TerminatedBy { instance: r.str()?, time }
        }
        3 => {
            let time = r.f64()?;
            let instance = r.str()?;
            let function = r.str()?;
            let status = r.u64()? as u32 as i32;
            let message = if r.u64()? == 1 { Some(r.str()?) } else { None };
            let function = Call::named(&function).map_or("an fmi2 function", Call::name);
            Ended::Failed { time, error: CallError { instance, function, status, message } }
        }
        _ => {
            let time = r.f64()?;
            Ended::Crashed { time, cause: r.str()? }
        }
    };
    Some(Ok(Report { steps, wall, simulated, ended }))
}

/// The shared memory of an isolated run: a header, the child's report and
/// a ring of rows (step, last, t, then the outputs).
struct Ring {
    memory: SharedMemory,
    width: usize,
    rows: u64,
}

#[repr(C)]
struct Header {
    /// Rows the child has written.
    head: AtomicU64,
    /// Rows the parent has read.
    tail: AtomicU64,
    /// Set by the parent when an observer ends the run.
    stop: AtomicU64,
    /// The report's length plus one, set when it is written; 0 before.
    report: AtomicU64,
}

const REPORT_AT: usize = std::mem::size_of::<Header>();
const ROWS_AT: usize = REPORT_AT + REPORT_BYTES;

impl Ring {
    fn new(columns: usize) -> Result<Ring, Error> {
        let width = columns + 3;
        let rows = (RING_BYTES / (width * 8)).clamp(16, RING_ROWS as usize) as u64;
        let memory = SharedMemory::new(ROWS_AT + rows as usize * width * 8)?;
        Ok(Ring { memory, width, rows })
    }

    fn header(&self) -> &Header {
        // SAFETY: the mapping starts with a Header (atomics, valid when
        // zeroed) and is page-aligned.
        unsafe { &*(self.memory.as_ptr() as *const Header) }
    }

    fn row(&self, n: u64) -> *mut f64 {
        let offset = ROWS_AT + (n % self.rows) as usize * self.width * 8;
        // SAFETY: within the mapping: `rows` rows of `width` f64 after ROWS_AT.
        unsafe { self.memory.as_ptr().add(offset) as *mut f64 }
    }

    /// The child's side: one row, once the parent has room; false when the
    /// parent asks the run to stop.
    fn push(&self, step: u64, last: bool, t: f64, values: &[f64]) -> bool {
        let h = self.header();
        let head = h.head.load(Ordering::Relaxed);
        while head - h.tail.load(Ordering::Acquire) >= self.rows {
            std::thread::sleep(Duration::from_micros(20));
        }
        let row = self.row(head);
        // SAFETY: the slot of row `head` is the child's until `head`
        // advances past it (the parent reads only rows below head), and it
        // holds `width` = values + 3 f64.
        unsafe {
            *row = step as f64;
            *row.add(1) = last as u8 as f64;
            *row.add(2) = t;
            std::ptr::copy_nonoverlapping(values.as_ptr(), row.add(3), values.len().min(self.width - 3));
        }
        h.head.store(head + 1, Ordering::Release);
        h.stop.load(Ordering::Relaxed) == 0
    }

    fn put_report(&self, bytes: &[u8]) {
        let n = bytes.len().min(REPORT_BYTES);
        // SAFETY: REPORT_BYTES of room at REPORT_AT, written only by the child, once.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), self.memory.as_ptr().add(REPORT_AT), n) };
        self.header().report.store(n as u64 + 1, Ordering::Release);
    }

    fn report(&self) -> Option<Result<Report, Error>> {
        let n = self.header().report.load(Ordering::Acquire).checked_sub(1)? as usize;
        // SAFETY: the child wrote these n bytes before publishing n + 1.
        let bytes = unsafe { std::slice::from_raw_parts(self.memory.as_ptr().add(REPORT_AT), n) };
        decode_report(bytes)
    }

    /// The parent's side: every row written so far, in order.
    fn drain(&self, mut each: impl FnMut(u64, bool, f64, &[f64]) -> Result<(), Error>) -> Result<u64, Error> {
        let h = self.header();
        let (tail, head) = (h.tail.load(Ordering::Relaxed), h.head.load(Ordering::Acquire));
        for n in tail..head {
            // SAFETY: rows below head are written and the child does not
            // touch them until tail passes them.
            let row = unsafe { std::slice::from_raw_parts(self.row(n), self.width) };
            each(row[0] as u64, row[1] != 0.0, row[2], &row[3..])?;
            h.tail.store(n + 1, Ordering::Release);
        }
        Ok(head - tail)
    }
}

/// The child's only observer: hands the rows the parent's observers want to the ring.
struct Forward<'a> {
    ring: &'a Ring,
    /// Whether any of the parent's observers wants a step.
    wanted: &'a dyn Fn(u64, bool) -> bool,
    at: Cell<(u64, bool)>,
}

impl Observer for Forward<'_> {
    fn wants(&self, step: u64, last: bool) -> bool {
        self.at.set((step, last));
        (self.wanted)(step, last)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> Result<Flow, Error> {
        let (step, last) = self.at.get();
        Ok(if self.ring.push(step, last, t, values) { Flow::Continue } else { Flow::Stop })
    }
}

/// [`Run::execute`] with the engine in a child process.
pub fn execute(run: &Run, system: &System, observers: &mut [&mut dyn Observer]) -> Result<Report, Error> {
    single_threaded("--isolate")?;
    if run.step_timeout.is_some() {
        system.clock.time_steps();
    }
    let columns: Vec<Column> = system.outputs().into_iter().map(|(name, unit)| Column { name, unit }).collect();
    let ring = Ring::new(columns.len())?;
    let began = Instant::now();
    let pid = {
        let wanted = |step, last| observers.iter().any(|o| o.wants(step, last));
        fork(|| {
            let mut forward = Forward { ring: &ring, wanted: &wanted, at: Cell::new((0, false)) };
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run.execute_with(system, &mut [&mut forward], None)))
                    .unwrap_or_else(|_| Err(Error::new("the isolated run panicked in the master (a bug)")));
            ring.put_report(&encode_report(&outcome));
        })?
    };
    let mut started = false;
    let mut stopped: Option<f64> = None;
    let mut last = (0u64, run.start);
    let mut take = |step: u64, is_last: bool, t: f64, values: &[f64]| -> Result<(), Error> {
        if stopped.is_some() {
            return Ok(());
        }
        if !started {
            observers.iter_mut().try_for_each(|o| o.start(&columns))?;
            started = true;
        }
        last = (step, t);
        for o in observers.iter_mut().filter(|o| o.wants(step, is_last)) {
            if o.sample(t, values)? == Flow::Stop {
                stopped = Some(t);
            }
        }
        if stopped.is_some() {
            ring.header().stop.store(1, Ordering::Relaxed);
        }
        Ok(())
    };
    let mut hung = None;
    let exit = loop {
        match ring.drain(&mut take) {
            Err(e) => {
                kill(pid);
                wait(pid, true);
                return Err(e);
            }
            Ok(0) => {}
            Ok(_) => continue,
        }
        if let Some(exit) = wait(pid, false) {
            break exit;
        }
        if let Some(limit) = run.step_timeout {
            if let Some(r) = system.clock.overdue(limit) {
                hung = Some((r, limit));
                kill(pid);
                break wait(pid, true).unwrap_or(Exit::Signal(libc::SIGKILL));
            }
        }
        std::thread::sleep(IDLE);
    };
    ring.drain(&mut take)?;
    let report = match (&exit, hung, ring.report()) {
        (Exit::Code(0), None, Some(outcome)) => outcome?,
        (_, hung, _) => {
            let names: Vec<String> = system.components.iter().map(|c| c.name.clone()).collect();
            let (time, cause) = cause(&names, &system.clock.running(), &exit, hung);
            let time = time.unwrap_or(last.1);
            Report {
                simulated: last.1 - run.start,
                wall: began.elapsed().as_secs_f64(),
                steps: last.0,
                ended: Ended::Crashed { time, cause },
            }
        }
    };
    let report = match (stopped, report.ended) {
        (Some(time), _) => Report { ended: Ended::Stopped { time }, simulated: time - run.start, ..report },
        (None, ended) => Report { ended, ..report },
    };
    if !started {
        observers.iter_mut().try_for_each(|o| o.start(&columns))?;
    }
    for o in observers.iter_mut() {
        o.finish(&report.ended)?;
    }
    Ok(report)
}

/// One worker process of an isolated study.
struct Worker {
    pid: libc::pid_t,
    /// Case numbers to the worker.
    to: std::fs::File,
    /// Outcomes from it.
    from: std::fs::File,
    clock: Arc<CallClock>,
    case: Option<usize>,
    hung: Option<(Running, Duration)>,
}

fn pipe() -> Result<(OwnedFd, OwnedFd), Error> {
    let mut fds = [0; 2];
    // SAFETY: `fds` has room for the two descriptors.
    if unsafe { libc::pipe(fds.as_mut_ptr()) } != 0 {
        return Err(Error::new(format!("cannot make a pipe: {}", std::io::Error::last_os_error())));
    }
    // SAFETY: both descriptors are fresh and owned by nobody else.
    Ok(unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) })
}

/// Slots in a worker's clock: more instances than this are not named when one crashes.
const WORKER_CLOCK_SLOTS: usize = 1024;

fn encode_outcome(outcome: &Result<Vec<f64>, String>) -> Vec<u8> {
    let mut w = Writer::default();
    match outcome {
        Ok(values) => {
            w.u64(1).u64(values.len() as u64);
            values.iter().for_each(|v| {
                w.f64(*v);
            });
        }
        Err(e) => {
            w.u64(0).str(e);
        }
    }
    let mut framed = (w.0.len() as u64).to_le_bytes().to_vec();
    framed.extend_from_slice(&w.0);
    framed
}

fn read_outcome(from: &mut std::fs::File) -> Option<Result<Vec<f64>, String>> {
    let mut len = [0u8; 8];
    from.read_exact(&mut len).ok()?;
    let mut bytes = vec![0u8; usize::try_from(u64::from_le_bytes(len)).ok()?.min(1 << 24)];
    from.read_exact(&mut bytes).ok()?;
    let mut r = Reader(&bytes);
    if r.u64()? == 0 {
        return Some(Err(r.str()?));
    }
    let n = r.u64()? as usize;
    (0..n).map(|_| r.f64()).collect::<Option<Vec<f64>>>().map(Ok)
}

/// Runs cases `todo` of one system (path and variant) on `jobs` worker
/// processes, each loading the system once and resetting it between its
/// cases, as the study runner does on threads. A worker that
/// crashes, or hangs past `step_timeout`, fails its case with the
/// instance, call and time that killed it; a new worker takes the next
/// case. `done` gets every outcome in case order.
pub fn run_cases(
    todo: std::ops::Range<usize>,
    jobs: usize,
    system_of: impl Fn(usize) -> (PathBuf, Option<String>),
    run: impl Fn(&System, usize) -> Result<Vec<f64>, String>,
    step_timeout: Option<Duration>,
    mut done: impl FnMut(usize, &Result<Vec<f64>, String>) -> Result<(), Error>,
) -> Result<(), Error> {
    single_threaded("an isolated study")?;
    // The instance names of case k's system, to say which one crashed.
    let names = |k: usize| -> Vec<String> {
        let (path, variant) = system_of(k);
        System::load_variant(&path, variant.as_deref(), false, crate::instance::Echo::stderr(3))
            .map(|s| s.components.iter().map(|c| c.name.clone()).collect())
            .unwrap_or_default()
    };
    let spawn = |workers: &[Worker]| -> Result<Worker, Error> {
        let clock = Arc::new(CallClock::new(WORKER_CLOCK_SLOTS)?);
        if step_timeout.is_some() {
            clock.time_steps();
        }
        let (case_in, case_out) = pipe()?;
        let (outcome_in, outcome_out) = pipe()?;
        let others: Vec<i32> = workers.iter().flat_map(|w| [w.to.as_raw_fd(), w.from.as_raw_fd()]).collect();
        let (parent_to, parent_from) = (case_out.as_raw_fd(), outcome_in.as_raw_fd());
        let (run, system_of, watch) = (&run, &system_of, clock.clone());
        // The child's ends move into the closure: the parent's copies close when fork returns.
        let pid = fork(move || {
            for fd in others.iter().copied().chain([parent_to, parent_from]) {
                // SAFETY: the parent's ends of the pipes, which this child must not hold open.
                unsafe { libc::close(fd) };
            }
            let mut cases = std::fs::File::from(case_in);
            let mut outcomes = std::fs::File::from(outcome_out);
            let mut kept = Kept::new();
            let mut k = [0u8; 8];
            while cases.read_exact(&mut k).is_ok() {
                let k = u64::from_le_bytes(k) as usize;
                let watched = |s: &mut System| s.watch_on(watch.clone());
                let outcome = run_kept(&mut kept, system_of(k), watched, |s| run(s, k));
                if outcomes.write_all(&encode_outcome(&outcome)).is_err() {
                    break;
                }
            }
        })?;
        Ok(Worker {
            pid,
            to: std::fs::File::from(case_out),
            from: std::fs::File::from(outcome_in),
            clock,
            case: None,
            hung: None,
        })
    };
    let mut workers: Vec<Worker> = Vec::new();
    let mut next = todo.start;
    let mut finished: BTreeMap<usize, Result<Vec<f64>, String>> = BTreeMap::new();
    let mut next_done = todo.start;
    let result = (|| -> Result<(), Error> {
        while next_done < todo.end {
            // Every idle worker gets a case; workers are started as needed.
            while next < todo.end && workers.iter().filter(|w| w.case.is_some()).count() < jobs.max(1) {
                let idle = match workers.iter().position(|w| w.case.is_none()) {
                    Some(i) => i,
                    None => {
                        let w = spawn(&workers)?;
                        workers.push(w);
                        workers.len() - 1
                    }
                };
                let w = &mut workers[idle];
                w.to.write_all(&(next as u64).to_le_bytes())
                    .map_err(|e| Error::new(format!("cannot hand case {next} to a worker: {e}")))?;
                w.case = Some(next);
                next += 1;
            }
            let mut polled: Vec<libc::pollfd> = workers
                .iter()
                .filter(|w| w.case.is_some())
                .map(|w| libc::pollfd { fd: w.from.as_raw_fd(), events: libc::POLLIN, revents: 0 })
                .collect();
            // SAFETY: `polled` is a valid array of its length.
            unsafe { libc::poll(polled.as_mut_ptr(), polled.len() as libc::nfds_t, 50) };
            let ready: Vec<i32> = polled.iter().filter(|p| p.revents != 0).map(|p| p.fd).collect();
            let mut i = 0;
            while i < workers.len() {
                let w = &mut workers[i];
                if let (Some(limit), Some(_), None) = (step_timeout, w.case, &w.hung) {
                    if let Some(r) = w.clock.overdue(limit) {
                        w.hung = Some((r, limit));
                        kill(w.pid);
                    }
                }
                let Some(k) = w.case.filter(|_| ready.contains(&w.from.as_raw_fd())) else {
                    i += 1;
                    continue;
                };
                match read_outcome(&mut w.from) {
                    Some(outcome) if w.hung.is_none() => {
                        finished.insert(k, outcome);
                        w.case = None;
                        i += 1;
                    }
                    _ => {
                        // The worker died: its case failed with the reason, and it is replaced when needed.
                        kill(w.pid);
                        let exit = wait(w.pid, true).unwrap_or(Exit::Signal(libc::SIGKILL));
                        let (_, why) = cause(&names(k), &w.clock.running(), &exit, w.hung);
                        finished.insert(k, Err(why));
                        workers.swap_remove(i);
                    }
                }
            }
            while let Some(outcome) = finished.remove(&next_done) {
                done(next_done, &outcome)?;
                next_done += 1;
            }
        }
        Ok(())
    })();
    for w in workers {
        if w.case.is_some() {
            kill(w.pid);
        }
        drop(w.to);
        wait(w.pid, true);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_process_running_threads_is_not_forked() {
        // The test harness runs this on a thread of its own.
        let refused = single_threaded("--isolate").unwrap_err();
        assert!(refused.0.contains("needs it to run one thread"), "{refused}");
    }

    #[test]
    fn reports_cross_the_processes_whole() {
        let error = CallError {
            instance: "tube_a".into(),
            function: "fmi2DoStep",
            status: 3,
            message: Some("a message, ünïcode".into()),
        };
        let report = Report { simulated: 0.25, wall: 0.5, steps: 7, ended: Ended::Failed { time: 0.25, error } };
        let back = decode_report(&encode_report(&Ok(report))).unwrap().unwrap();
        assert_eq!((back.simulated, back.wall, back.steps), (0.25, 0.5, 7));
        let Ended::Failed { time, error } = back.ended else { panic!("not a failure") };
        assert_eq!((time, error.instance.as_str(), error.function, error.status), (0.25, "tube_a", "fmi2DoStep", 3));
        assert_eq!(error.message.as_deref(), Some("a message, ünïcode"));
        let refused = decode_report(&encode_report(&Err(Error::new("no step")))).unwrap().unwrap_err();
        assert_eq!(refused.0, "no step");
        assert!(decode_report(&encode_report(&Err(Error::new("cut")))[..10]).is_none(), "a cut report is refused");
        let outcome = encode_outcome(&Ok(vec![1.5, f64::NAN]));
        let mut file = tempfile::tempfile().unwrap();
        file.write_all(&outcome).unwrap();
        file.write_all(&encode_outcome(&Err("failed".into()))).unwrap();
        use std::io::Seek;
        file.rewind().unwrap();
        let first = read_outcome(&mut file).unwrap().unwrap();
        assert!(first[0] == 1.5 && first[1].is_nan());
        assert_eq!(read_outcome(&mut file).unwrap().unwrap_err(), "failed");
        assert!(read_outcome(&mut file).is_none(), "the end of the pipe is no outcome");
    }
}
