//! How a batch query walks its incoherent chunks, one ray after another or as a stream,
//! decided by timing them: [`Planner`].
//!
//! Which of the two pays depends on the CPU and on how much of the tree its caches hold,
//! and neither wins everywhere. The stream overlaps the cache misses of its rays but
//! costs bookkeeping at every step; it pays when the walk waits on memory. Measured with
//! `whitted bench rays --tracing single|stream`, closest hits, 2 threads:
//!
//! | mesh, rays | Xeon (2 MB L2) | EPYC Zen 1 (512 KB L2, 8 MB L3) |
//! |---|---|---|
//! | bunny_sub2 (2.7 MB tree), incoherent | stream 1.12x | single 1.10x |
//! | bunny_sub4 (43 MB), incoherent | stream | stream 1.21x |
//! | bunny_sub4, shadow | stream | stream 1.29x |
//!
//! So the batch tries both on its first chunks and then keeps to the faster, trying the
//! other again now and then in case the machine's load changed. The hits are the same
//! either way; only the time depends on the choice.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Duration;

use super::rays::Tracing;

/// Chunks each way at the start, before the first choice.
const TRIAL: u64 = 4;
/// After the trial, one chunk in this many goes the other way, so that a change in
/// which way is faster (the machine's load, a noisy trial) is seen.
const EXPLORE: u64 = 32;

/// The two ways an incoherent chunk can go.
const WAYS: [Tracing; 2] = [Tracing::Single, Tracing::Stream];

/// Time and rays each way so far, for one batch query; shared by its threads.
#[derive(Debug, Default)]
pub(super) struct Planner {
    chunks: AtomicU64,
    nanos: [AtomicU64; 2],
    rays: [AtomicU64; 2],
}

impl Planner {
    /// Which way the next incoherent chunk goes: [`Tracing::Single`] or
    /// [`Tracing::Stream`].
    pub fn next(&self) -> Tracing {
        let k = self.chunks.fetch_add(1, Relaxed);
        if k < 2 * TRIAL {
            return WAYS[(k % 2) as usize];
        }
        let best = self.best();
        if k.is_multiple_of(EXPLORE) {
            WAYS[1 - best]
        } else {
            WAYS[best]
        }
    }

    /// Records that a chunk of `rays` rays went `way` in `time`.
    pub fn record(&self, way: Tracing, rays: usize, time: Duration) {
        let i = (way == Tracing::Stream) as usize;
        debug_assert_eq!(WAYS[i], way, "one of the two ways");
        self.nanos[i].fetch_add(time.as_nanos() as u64, Relaxed);
        self.rays[i].fetch_add(rays as u64, Relaxed);
    }

    /// The index in [`WAYS`] of the way with the least time a ray so far (the stream
    /// while a way has no rays yet: it was the only way before).
    fn best(&self) -> usize {
        let per_ray = |i: usize| {
            let rays = self.rays[i].load(Relaxed);
            (rays > 0).then(|| self.nanos[i].load(Relaxed) as f64 / rays as f64)
        };
        match (per_ray(0), per_ray(1)) {
            (Some(single), Some(stream)) if single < stream => 0,
            _ => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `chunks` chunks of 1,000 rays through `p`, single rays taking `single` ns a
    /// ray and streams `stream`, and counts the chunks each way after the trial.
    fn run(p: &Planner, chunks: usize, single: u64, stream: u64) -> [usize; 2] {
        let mut after = [0, 0];
        for k in 0..chunks {
            let way = p.next();
            let ns = if way == Tracing::Single {
                single
            } else {
                stream
            };
            p.record(way, 1000, Duration::from_nanos(1000 * ns));
            if k as u64 >= 2 * TRIAL {
                after[(way == Tracing::Stream) as usize] += 1;
            }
        }
        after
    }

    #[test]
    fn the_trial_tries_both_ways_in_turn() {
        let p = Planner::default();
        let ways: Vec<Tracing> = (0..2 * TRIAL).map(|_| p.next()).collect();
        assert_eq!(
            ways.iter().filter(|&&w| w == Tracing::Single).count(),
            TRIAL as usize
        );
        assert_eq!(
            ways.iter().filter(|&&w| w == Tracing::Stream).count(),
            TRIAL as usize
        );
    }

    #[test]
    fn the_faster_way_takes_all_but_the_exploring_chunks() {
        // Single rays faster: after the trial, single but one chunk in EXPLORE.
        let trial = 2 * TRIAL as usize;
        let [single, stream] = run(&Planner::default(), trial + 640, 200, 250);
        assert_eq!(single + stream, 640);
        assert_eq!(stream, 640 / EXPLORE as usize);
        // The stream faster.
        let [single, stream] = run(&Planner::default(), trial + 640, 300, 250);
        assert_eq!(single, 640 / EXPLORE as usize);
        assert_eq!(stream, 640 - single);
    }

    #[test]
    fn a_change_in_speed_changes_the_choice() {
        let p = Planner::default();
        // Streams faster for a while, then single rays become much faster (the averages
        // follow, through the exploring chunks).
        run(&p, 2 * TRIAL as usize + 64, 300, 250);
        let [single, stream] = run(&p, 3200, 100, 250);
        assert!(single > 3 * stream, "single {single}, stream {stream}");
    }

    #[test]
    fn without_timings_the_stream_is_kept() {
        assert_eq!(Planner::default().best(), 1);
    }
}
