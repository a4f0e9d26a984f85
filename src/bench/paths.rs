//! The renderer against the reference on one scene: `whitted bench scenes` runs
//! [`compare_paths`] on every scene it is given and prints a table of the two.

use crate::render::{RenderOptions, RenderPath, render};
use crate::scene::Scene;
use std::time::Duration;

/// What one way of rendering a scene cost: which path ran, its median render time over
/// the rounds, and the rays of one render.
#[derive(Clone, Copy, Debug)]
pub struct PathTiming {
    pub path: RenderPath,
    pub time: Duration,
    pub rays: u64,
}

impl PathTiming {
    /// Millions of rays a second.
    pub fn mrays(&self) -> f64 {
        super::mrays(self.rays as usize, self.time)
    }
}

/// `scene` rendered `rounds` times each by `render` as it chooses (the wavefront where
/// it models the scene) and by the reference (`RenderOptions::reference`), alternately
/// (so that a change in the machine's load falls on both), on `threads` workers (`None`:
/// all cores). Returns (the renderer, the reference).
pub fn compare_paths(
    scene: &Scene,
    rounds: usize,
    threads: Option<usize>,
) -> (PathTiming, PathTiming) {
    let options = |reference| RenderOptions {
        threads,
        reference,
        ..RenderOptions::default()
    };
    let mut times = [Vec::new(), Vec::new()];
    let mut last = [None, None];
    for _ in 0..rounds.max(1) {
        for (k, reference) in [false, true].into_iter().enumerate() {
            let out = render(scene, &options(reference));
            times[k].push(out.elapsed);
            last[k] = Some((out.path, out.stats.total_rays()));
        }
    }
    let mut timing = |k: usize| {
        let (path, rays) = last[k].expect("at least one round");
        PathTiming {
            path,
            time: super::median(&mut times[k]),
            rays,
        }
    };
    (timing(0), timing(1))
}
