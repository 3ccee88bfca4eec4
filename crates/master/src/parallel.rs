//! Opt-in parallel stepping for the Jacobi scheme. In a Jacobi step every
//! instance depends only on inputs set before the step, so the instances
//! may step on separate threads and give bitwise the serial results. FMI
//! 2.0 lets different instances be called from different threads, one
//! thread per instance at a time, which is what this keeps.
//!
//! Now and then a few steps run on the calling thread and are timed; the
//! instances are then spread over the threads by their median step,
//! longest first. That happens early (after a few untimed steps, since an
//! FMU's first step may set itself up) and again every few thousand steps,
//! as an instance's cost changes with its state (a closed valve needs no
//! solve). Threads wait for a step by spinning, then yielding: waking a
//! sleeping thread costs more than a doStep of a few µs.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::thread::{Scope, ScopedJoinHandle};
use std::time::Instant;

use crate::instance::{CallError, Instance, Step};

/// Untimed steps, then the first timed window; later windows of
/// `WINDOW` steps start every `PERIOD` steps.
const WARM_UP_STEPS: u64 = 10;
const FIRST_WINDOW_END: u64 = 40;
const WINDOW: u64 = 16;
const PERIOD: u64 = 4096;
const QUIT: u64 = u64::MAX;

/// The instances, shared with the workers. An [`Instance`] is not `Sync`:
/// it holds the FMU's raw component pointer.
struct Instances<'a>(Vec<&'a Instance>);

// SAFETY: the workers only call `Instance::do_step`, which calls the FMU
// through its component pointer and logs into the instance's own
// environment (a Mutex). An instance is called from one thread at a time:
// a worker calls only the instances of its group, and only between the
// start of a step (`epoch`, release/acquire) and its report (`done`,
// release/acquire); the calling thread touches them only outside that
// window, or its own group. FMI 2.0 allows different instances of one FMU
// on different threads.
unsafe impl Sync for Instances<'_> {}

pub struct Board<'a> {
    instances: Instances<'a>,
    /// Bumped to start a step; QUIT ends the workers.
    epoch: AtomicU64,
    time: AtomicU64,
    step: AtomicU64,
    /// Workers that finished the current step.
    done: AtomicUsize,
    /// Group k runs on thread k; group 0 on the calling thread. Each is
    /// locked only by its thread, and changed only between parallel steps.
    groups: Vec<Mutex<Vec<usize>>>,
    results: Vec<Mutex<Result<Step, CallError>>>,
}

pub struct Team<'scope, 'a> {
    board: &'scope Board<'a>,
    threads: usize,
    steps: u64,
    /// Per instance: its step times in this window, and their median.
    samples: Vec<Vec<f64>>,
    cost: Vec<f64>,
    /// Scratch for [`Team::spread`]: instances by cost, work per thread,
    /// and each instance's thread.
    order: Vec<usize>,
    load: Vec<f64>,
    thread_of: Vec<usize>,
    workers: Vec<ScopedJoinHandle<'scope, ()>>,
}

/// Spins, then yields, until `ready` gives a value.
fn wait<T>(mut ready: impl FnMut() -> Option<T>) -> T {
    let mut spins = 0u32;
    loop {
        if let Some(v) = ready() {
            return v;
        }
        if spins < 4096 {
            spins += 1;
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

impl<'scope, 'a: 'scope> Team<'scope, 'a> {
    /// Starts `threads − 1` workers in `scope`, on a board from [`Team::board`].
    pub fn start<'env>(scope: &'scope Scope<'scope, 'env>, board: &'scope Board<'a>, threads: usize) -> Self {
        let threads = threads.clamp(1, board.instances.0.len().max(1));
        let workers = (1..threads)
            .map(|w| {
                scope.spawn(move || {
                    let mut seen = 0;
                    loop {
                        let epoch = wait(|| Some(board.epoch.load(Ordering::Acquire)).filter(|&e| e != seen));
                        if epoch == QUIT {
                            return;
                        }
                        seen = epoch;
                        let (t, h) = (
                            f64::from_bits(board.time.load(Ordering::Relaxed)),
                            f64::from_bits(board.step.load(Ordering::Relaxed)),
                        );
                        for &c in board.groups[w].lock().unwrap_or_else(|e| e.into_inner()).iter() {
                            let result = board.instances.0[c].do_step(t, h);
                            *board.results[c].lock().unwrap_or_else(|e| e.into_inner()) = result;
                        }
                        board.done.fetch_add(1, Ordering::Release);
                    }
                })
            })
            .collect();
        let n = board.instances.0.len();
        Team {
            board,
            threads,
            steps: 0,
            samples: vec![Vec::with_capacity(FIRST_WINDOW_END as usize); n],
            cost: vec![0.0; n],
            order: Vec::with_capacity(n),
            load: vec![0.0; threads],
            thread_of: vec![0; n],
            workers,
        }
    }

    /// The shared state of a team over these instances.
    pub fn board(instances: Vec<&'a Instance>) -> Board<'a> {
        let n = instances.len();
        Board {
            instances: Instances(instances),
            epoch: AtomicU64::new(0),
            time: AtomicU64::new(0),
            step: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            groups: (0..n).map(|_| Mutex::new(Vec::with_capacity(n))).collect(),
            results: (0..n).map(|_| Mutex::new(Ok(Step::Done))).collect(),
        }
    }

    /// Every instance's doStep from t over h; the results in component order.
    pub fn step(
        &mut self,
        t: f64,
        h: f64,
        mut each: impl FnMut(usize, Result<Step, CallError>) -> Result<(), CallError>,
    ) -> Result<(), CallError> {
        let board = self.board;
        let instances = &board.instances.0;
        let k = self.steps;
        self.steps += 1;
        let timed = (WARM_UP_STEPS..FIRST_WINDOW_END).contains(&k) || (k >= PERIOD && k % PERIOD < WINDOW);
        if k < FIRST_WINDOW_END || timed || self.threads == 1 {
            for (c, instance) in instances.iter().enumerate() {
                let began = Instant::now();
                let result = instance.do_step(t, h);
                if timed {
                    self.samples[c].push(began.elapsed().as_secs_f64());
                }
                each(c, result)?;
            }
            if k + 1 == FIRST_WINDOW_END || (k >= PERIOD && k % PERIOD == WINDOW - 1) {
                self.spread();
            }
            return Ok(());
        }
        board.time.store(t.to_bits(), Ordering::Relaxed);
        board.step.store(h.to_bits(), Ordering::Relaxed);
        board.done.store(0, Ordering::Relaxed);
        let next = board.epoch.load(Ordering::Relaxed) + 1;
        board.epoch.store(next, Ordering::Release);
        for &c in board.groups[0].lock().unwrap_or_else(|e| e.into_inner()).iter() {
            *board.results[c].lock().unwrap_or_else(|e| e.into_inner()) = instances[c].do_step(t, h);
        }
        let workers = self.threads - 1;
        wait(|| (board.done.load(Ordering::Acquire) == workers).then_some(()));
        for (c, result) in board.results.iter().enumerate() {
            let result = std::mem::replace(&mut *result.lock().unwrap_or_else(|e| e.into_inner()), Ok(Step::Done));
            each(c, result)?;
        }
        Ok(())
    }

    /// Longest processing time first: each instance, costliest by its
    /// median timed step (a preempted step says nothing), to the thread
    /// with the least work so far. Reuses every buffer: no allocation.
    fn spread(&mut self) {
        for (cost, samples) in self.cost.iter_mut().zip(&mut self.samples) {
            let middle = samples.len() / 2;
            *cost = if samples.is_empty() { 0.0 } else { *samples.select_nth_unstable_by(middle, f64::total_cmp).1 };
            samples.clear();
        }
        self.order.clear();
        self.order.extend(0..self.cost.len());
        let cost = &self.cost;
        self.order.sort_unstable_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
        self.load.iter_mut().for_each(|l| *l = 0.0);
        for &c in &self.order {
            let k = (0..self.threads).min_by(|&a, &b| self.load[a].total_cmp(&self.load[b])).unwrap();
            self.load[k] += cost[c];
            self.thread_of[c] = k;
        }
        for (k, group) in self.board.groups[..self.threads].iter().enumerate() {
            let mut group = group.lock().unwrap_or_else(|e| e.into_inner());
            group.clear();
            group.extend((0..cost.len()).filter(|&c| self.thread_of[c] == k));
        }
    }
}

impl Drop for Team<'_, '_> {
    fn drop(&mut self) {
        self.board.epoch.store(QUIT, Ordering::Release);
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}
