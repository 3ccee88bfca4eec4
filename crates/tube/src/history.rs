//! Waves received at communication points, read back at any earlier time by
//! linear interpolation (higher orders can break passivity).

use serde::{Deserialize, Serialize};

use crate::End;

/// A fixed-capacity ring of (time, value) samples in increasing time.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct History {
    times: Vec<f64>,
    values: Vec<f64>,
    /// Index of the oldest sample.
    head: usize,
    len: usize,
}

impl History {
    pub fn with_capacity(capacity: usize) -> Self {
        let capacity = capacity.max(2);
        History { times: vec![0.0; capacity], values: vec![0.0; capacity], head: 0, len: 0 }
    }

    /// The slot of the k-th oldest sample (k < capacity): a subtraction,
    /// not a modulo, which costs a division on every read.
    fn slot(&self, k: usize) -> usize {
        let s = self.head + k;
        if s >= self.times.len() {
            s - self.times.len()
        } else {
            s
        }
    }

    /// Appends a sample; the oldest one goes when the ring is full.
    pub fn push(&mut self, t: f64, value: f64) {
        if self.len == self.times.len() {
            self.head = self.slot(1);
            self.len -= 1;
        }
        let s = self.slot(self.len);
        self.times[s] = t;
        self.values[s] = value;
        self.len += 1;
    }

    /// The value at `t`, held constant outside the stored span.
    pub fn at(&self, t: f64) -> f64 {
        debug_assert!(self.len > 0);
        let newest = self.slot(self.len - 1);
        if t >= self.times[newest] {
            return self.values[newest];
        }
        // Search back from the newest sample: reads are near the end.
        for k in (0..self.len - 1).rev() {
            let (i0, i1) = (self.slot(k), self.slot(k + 1));
            if t >= self.times[i0] {
                let w = (t - self.times[i0]) / (self.times[i1] - self.times[i0]);
                return self.values[i0] + w * (self.values[i1] - self.values[i0]);
            }
        }
        self.values[self.head]
    }
}

/// What each end sent into the line, read back after a lag: one that
/// keeps every read to something already received (and, with lag
/// compensation, a step shorter for a connected end).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct EndHistories {
    histories: [History; 2],
    lag_connected: f64,
    lag_closed: f64,
    lags: [f64; 2],
}

impl EndHistories {
    /// At rest at p0 before t; a connected end is read back `lag_connected`
    /// later, a closed one `lag_closed` later.
    pub fn new(t: f64, h: f64, p0: f64, lag_connected: f64, lag_closed: f64) -> Self {
        let capacity = (lag_connected.max(lag_closed) / h).ceil() as usize + 4;
        let mut histories = [History::with_capacity(capacity), History::with_capacity(capacity)];
        for history in &mut histories {
            history.push(t - 1e-6 * h, p0);
        }
        EndHistories { histories, lag_connected, lag_closed, lags: [lag_connected; 2] }
    }

    /// Records what each end sends at t: W = p + Zc·mdot from a connected
    /// end, the wave arriving there from a closed one. Returns the mass the
    /// components deliver over the step h.
    pub fn record(&mut self, t: f64, h: f64, ends: [End; 2], arrivals: [f64; 2], zc: f64) -> f64 {
        let mut delivered = 0.0;
        for k in 0..2 {
            let w = if ends[k].is_connected() {
                delivered += ends[k].mdot * h;
                self.lags[k] = self.lag_connected;
                ends[k].p + zc * ends[k].mdot
            } else {
                self.lags[k] = self.lag_closed;
                arrivals[k]
            };
            self.histories[k].push(t, w);
        }
        delivered
    }

    /// The wave that enters the line at end k at time s.
    pub fn entering(&self, k: usize, s: f64) -> f64 {
        self.histories[k].at(s - self.lags[k])
    }
}

#[cfg(test)]
mod tests {
    use super::History;

    #[test]
    fn interpolates_linearly_and_holds_at_the_ends() {
        let mut h = History::with_capacity(3);
        for k in 0..5 {
            h.push(k as f64, 10.0 * k as f64);
        }
        // Only t = 2, 3, 4 remain.
        assert_eq!(h.at(3.25), 32.5);
        assert_eq!(h.at(9.0), 40.0);
        assert_eq!(h.at(0.0), 20.0);
    }
}
