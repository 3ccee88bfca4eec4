//! Opt-in parallel stepping for the Jacobi scheme. In a Jacobi step every
//! instance depends only on inputs set before the step, so the instances
//! may step on separate threads and give bitwise the serial results. FMI
//! 2.0 lets different instances be called from different threads, one
//! thread per instance at a time, which is what this keeps.
//!
//! The first steps run on the calling thread and are timed (after a few
//! untimed ones); the instances are then spread over the threads by their
//! fastest step (longest first). Threads
//! wait for a step by spinning, then yielding: waking a sleeping thread
//! costs more than a doStep of a few µs.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::thread::{Scope, ScopedJoinHandle};
use std::time::Instant;

use crate::instance::{CallError, Step};
use crate::system::Component;

/// Steps run on the calling thread before the work is spread: the first
/// ones untimed (an FMU's first step may set itself up), then timed ones.
const WARM_UP_STEPS: u32 = 10;
const CALIBRATION_STEPS: u32 = 60;
const QUIT: u64 = u64::MAX;

/// The components, shared with the workers.
struct Components<'a>(&'a [Component]);

// SAFETY: an instance is called from one thread at a time: a worker calls
// only the instances of its group, and only between the start of a step
// (`epoch`, release/acquire) and its report (`done`, release/acquire);
// the calling thread touches them only outside that window, or its own
// group. While the team runs nothing clones or drops the instances' `Rc`s.
unsafe impl Sync for Components<'_> {}

pub struct Board<'a> {
    components: Components<'a>,
    /// Bumped to start a step; QUIT ends the workers.
    epoch: AtomicU64,
    time: AtomicU64,
    step: AtomicU64,
    /// Workers that finished the current step.
    done: AtomicUsize,
    /// Group k runs on thread k; group 0 on the calling thread.
    groups: OnceLock<Vec<Vec<usize>>>,
    results: Vec<Mutex<Result<Step, CallError>>>,
}

pub struct Team<'scope, 'a> {
    board: &'scope Board<'a>,
    threads: usize,
    calibrated: u32,
    cost: Vec<f64>,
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
        let threads = threads.clamp(1, board.components.0.len().max(1));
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
                        let (t, h) = (f64::from_bits(board.time.load(Ordering::Relaxed)), f64::from_bits(board.step.load(Ordering::Relaxed)));
                        for &c in &board.groups.get().expect("groups are set before a parallel step")[w] {
                            let result = board.components.0[c].instance.do_step(t, h);
                            *board.results[c].lock().unwrap_or_else(|e| e.into_inner()) = result;
                        }
                        board.done.fetch_add(1, Ordering::Release);
                    }
                })
            })
            .collect();
        Team { board, threads, calibrated: 0, cost: vec![f64::INFINITY; board.components.0.len()], workers }
    }

    /// The shared state of a team over these components.
    pub fn board(components: &'a [Component]) -> Board<'a> {
        Board {
            components: Components(components),
            epoch: AtomicU64::new(0),
            time: AtomicU64::new(0),
            step: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            groups: OnceLock::new(),
            results: components.iter().map(|_| Mutex::new(Ok(Step::Done))).collect(),
        }
    }

    /// Every instance's doStep from t over h; the results in component order.
    pub fn step(&mut self, t: f64, h: f64, mut each: impl FnMut(usize, Result<Step, CallError>) -> Result<(), CallError>) -> Result<(), CallError> {
        let board = self.board;
        let components = board.components.0;
        if self.calibrated < CALIBRATION_STEPS || self.threads == 1 {
            for (c, component) in components.iter().enumerate() {
                let began = Instant::now();
                let result = component.instance.do_step(t, h);
                if self.calibrated >= WARM_UP_STEPS {
                    // The fastest step: a preempted one says nothing of the cost.
                    self.cost[c] = self.cost[c].min(began.elapsed().as_secs_f64());
                }
                each(c, result)?;
            }
            self.calibrated += 1;
            if self.calibrated == CALIBRATION_STEPS {
                let _ = board.groups.set(self.spread());
            }
            return Ok(());
        }
        board.time.store(t.to_bits(), Ordering::Relaxed);
        board.step.store(h.to_bits(), Ordering::Relaxed);
        board.done.store(0, Ordering::Relaxed);
        let next = board.epoch.load(Ordering::Relaxed) + 1;
        board.epoch.store(next, Ordering::Release);
        let groups = board.groups.get().expect("set after calibration");
        for &c in &groups[0] {
            *board.results[c].lock().unwrap_or_else(|e| e.into_inner()) = components[c].instance.do_step(t, h);
        }
        let workers = self.threads - 1;
        wait(|| (board.done.load(Ordering::Acquire) == workers).then_some(()));
        for (c, result) in board.results.iter().enumerate() {
            let result = std::mem::replace(&mut *result.lock().unwrap_or_else(|e| e.into_inner()), Ok(Step::Done));
            each(c, result)?;
        }
        Ok(())
    }

    /// Longest processing time first: each instance, costliest first, to
    /// the thread with the least work so far.
    fn spread(&self) -> Vec<Vec<usize>> {
        let mut order: Vec<usize> = (0..self.cost.len()).collect();
        order.sort_by(|&a, &b| self.cost[b].total_cmp(&self.cost[a]));
        let mut groups = vec![Vec::new(); self.threads];
        let mut load = vec![0.0f64; self.threads];
        for c in order {
            let k = (0..self.threads).min_by(|&a, &b| load[a].total_cmp(&load[b])).unwrap();
            load[k] += self.cost[c];
            groups[k].push(c);
        }
        for g in &mut groups {
            g.sort_unstable();
        }
        groups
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
