//! The viewer's frame scheduler: what to render next. While the camera moves, one sample
//! per pixel at a resolution chosen to hold the target frame time; once it stops, the full
//! resolution again, then jittered samples accumulated until the target count. No window
//! here: the app asks [`Scheduler::plan`] for a [`Pass`], renders it, and hands the image
//! back to [`Scheduler::finish`].
//!
//! Resolution: the frame's cost is modelled as `overhead + cost_per_pixel · pixels`, both
//! measured (exponential moving averages: the cost per pixel of tracing over every frame,
//! the overhead over moving frames only, since still frames pay for accumulating and
//! encoding at full size what moving frames do not); a moving frame gets
//! the largest scale `s` (pixels `∝ s²`) whose predicted time fits the target, in steps of
//! 1/16 and with hysteresis so the size does not flicker between two neighbours.

use std::time::Duration;
use whitted::math::Color;
use whitted::sampling::Image;

/// The smallest scale a moving frame drops to (1/8 of each side).
pub const MIN_SCALE: f32 = 0.125;
/// Scale steps: sizes are multiples of 1/16 of the window.
const SCALE_STEP: f32 = 1.0 / 16.0;
/// How long the view must be still before refinement starts at full size.
pub const SETTLE: Duration = Duration::from_millis(200);
/// Weight of the newest measurement in the moving averages.
const SMOOTHING: f64 = 0.3;

/// Where in the pixel sample `k` goes: the centre first (so a 1-sample frame is exactly
/// `whitted render --samples 1`), then the Halton (2, 3) points, which fill the pixel
/// evenly however many are taken.
pub fn jitter(k: u32) -> (f32, f32) {
    if k == 0 {
        (0.5, 0.5)
    } else {
        (halton(k, 2), halton(k, 3))
    }
}

/// The radical inverse of `i` in `base`: in [0, 1).
fn halton(mut i: u32, base: u32) -> f32 {
    let mut f = 1.0f64;
    let mut r = 0.0f64;
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r as f32
}

/// Measured frame cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CostModel {
    /// Seconds per rendered pixel.
    per_pixel: Option<f64>,
    /// Seconds per frame that do not depend on the render size (upscaling and presenting
    /// to the window, the event loop).
    overhead: Option<f64>,
}

fn smooth(old: Option<f64>, new: f64) -> Option<f64> {
    Some(match old {
        Some(o) => o + SMOOTHING * (new - o),
        None => new,
    })
}

impl CostModel {
    /// Records that rendering `pixels` took `render`.
    pub fn record_render(&mut self, pixels: u64, render: Duration) {
        if pixels > 0 {
            self.per_pixel = smooth(self.per_pixel, render.as_secs_f64() / pixels as f64);
        }
    }

    /// Records the size-independent part of a frame.
    pub fn record_overhead(&mut self, overhead: Duration) {
        self.overhead = smooth(self.overhead, overhead.as_secs_f64());
    }

    /// Predicted seconds for a frame of `pixels`.
    #[cfg(test)]
    pub fn predict(&self, pixels: u64) -> Option<f64> {
        Some(self.per_pixel? * pixels as f64 + self.overhead.unwrap_or(0.0))
    }

    /// The scale (of each side, in [`MIN_SCALE`], 1]) whose frame of `full_pixels · s²`
    /// pixels fits `target`; 1 while nothing has been measured.
    pub fn scale_for(&self, full_pixels: u64, target: Duration) -> f32 {
        let Some(per_pixel) = self.per_pixel else {
            return 1.0;
        };
        let budget = target.as_secs_f64() - self.overhead.unwrap_or(0.0);
        let full = per_pixel * full_pixels as f64;
        if full <= budget {
            return 1.0;
        }
        let s = (budget.max(0.0) / full).sqrt() as f32;
        // Round down to a step, so the prediction stays within the budget.
        ((s / SCALE_STEP).floor() * SCALE_STEP).clamp(MIN_SCALE, 1.0)
    }
}

/// One frame to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    pub width: u32,
    pub height: u32,
    pub jitter: (f32, f32),
    /// Starts a new accumulation (the first sample of a view); otherwise adds to it.
    pub fresh: bool,
    /// A frame of a moving camera (its size was chosen to hold the frame rate).
    pub moving: bool,
}

/// Samples of one view summed per pixel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Accumulator {
    pub width: u32,
    pub height: u32,
    sum: Vec<Color>,
    /// How many images the sum holds.
    pub samples: u32,
}

impl Accumulator {
    /// Empties the sum and sizes it for `width × height`.
    pub fn reset(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.sum.clear();
        self.sum
            .resize(width as usize * height as usize, Color::ZERO);
        self.samples = 0;
    }

    /// Adds one image of this size.
    pub fn add(&mut self, image: &Image) {
        debug_assert_eq!((image.width, image.height), (self.width, self.height));
        for (s, c) in self.sum.iter_mut().zip(&image.pixels) {
            *s += *c;
        }
        self.samples += 1;
    }

    /// The per-pixel sums; divide by [`Accumulator::samples`] for the mean.
    pub fn sum(&self) -> &[Color] {
        &self.sum
    }

    /// The mean image.
    #[cfg(test)]
    pub fn mean(&self) -> Image {
        let mut image = Image::new(self.width, self.height);
        let k = 1.0 / self.samples.max(1) as f32;
        for (p, s) in image.pixels.iter_mut().zip(&self.sum) {
            *p = *s * k;
        }
        image
    }
}

/// What to render next, and the accumulated result.
#[derive(Clone, Debug)]
pub struct Scheduler {
    /// The frame time to hold while moving.
    pub target: Duration,
    /// Lower the resolution while moving (off in tests, which want the window's size).
    pub adaptive: bool,
    pub cost: CostModel,
    pub acc: Accumulator,
    /// The scale of the last moving frame, for hysteresis.
    scale: f32,
}

impl Scheduler {
    pub fn new(target: Duration, adaptive: bool) -> Self {
        Scheduler {
            target,
            adaptive,
            cost: CostModel::default(),
            acc: Accumulator::default(),
            scale: 1.0,
        }
    }

    /// The size of a moving frame for a `full` window.
    pub fn moving_size(&mut self, full: (u32, u32)) -> (u32, u32) {
        if !self.adaptive {
            return full;
        }
        let pixels = full.0 as u64 * full.1 as u64;
        let s = self.cost.scale_for(pixels, self.target);
        // Hysteresis: grow only when a step larger fits with room to spare, so noise in
        // the timings does not make the size jump back and forth.
        if s < self.scale || s >= self.scale + 2.0 * SCALE_STEP || s == 1.0 {
            self.scale = s;
        }
        scaled(full, self.scale)
    }

    /// The next frame: `moved` says the camera (or anything else in the view) changed
    /// since the last one; `settling`, that it changed less than [`SETTLE`] ago (a drag
    /// paused between two mouse events); `full` is the window's size; `target_samples`
    /// when to stop. `None` when there is nothing to do: converged, or settling on a
    /// reduced frame (a full-size frame then would stall the next move by many frame
    /// times).
    pub fn plan(
        &mut self,
        moved: bool,
        settling: bool,
        full: (u32, u32),
        target_samples: u32,
    ) -> Option<Pass> {
        let fresh = |(width, height): (u32, u32)| Pass {
            width,
            height,
            jitter: jitter(0),
            fresh: true,
            moving: false,
        };
        if moved {
            return Some(Pass {
                moving: true,
                ..fresh(self.moving_size(full))
            });
        }
        if self.waiting(settling, full) {
            return None;
        }
        if (self.acc.width, self.acc.height) != full || self.acc.samples == 0 {
            return Some(fresh(full));
        }
        if self.acc.samples < target_samples.max(1) {
            return Some(Pass {
                width: full.0,
                height: full.1,
                jitter: jitter(self.acc.samples),
                fresh: false,
                moving: false,
            });
        }
        None
    }

    /// Whether [`Scheduler::plan`] holds back while `settling`: the last frame was a
    /// reduced moving frame.
    pub fn waiting(&self, settling: bool, full: (u32, u32)) -> bool {
        settling && self.acc.samples > 0 && (self.acc.width, self.acc.height) != full
    }

    /// Adds the rendered `image` of `pass`, which took `render` to trace.
    pub fn finish(&mut self, pass: &Pass, image: &Image, render: Duration) {
        self.cost
            .record_render(pass.width as u64 * pass.height as u64, render);
        if pass.fresh {
            self.acc.reset(pass.width, pass.height);
        }
        self.acc.add(image);
    }

    /// Records the part of `pass`'s frame that did not depend on its size (upscaling,
    /// presenting). Only moving frames count: a still frame's accumulation and full-size
    /// encoding are not what a moving frame pays, and would shrink the next move's frames.
    pub fn record_overhead(&mut self, pass: &Pass, overhead: Duration) {
        if pass.moving {
            self.cost.record_overhead(overhead);
        }
    }

    /// Forgets the accumulated samples (the scene or the view changed): the next plan
    /// starts over at full resolution.
    pub fn invalidate(&mut self) {
        self.acc.samples = 0;
    }

    /// Forgets the measured cost too (a new scene, view or accelerator costs differently).
    pub fn forget_cost(&mut self) {
        self.cost = CostModel::default();
        self.scale = 1.0;
    }

    /// Whether the accumulation is at full resolution with `target_samples`.
    pub fn converged(&self, full: (u32, u32), target_samples: u32) -> bool {
        (self.acc.width, self.acc.height) == full && self.acc.samples >= target_samples.max(1)
    }
}

/// `full` scaled by `s`, each side at least 1.
pub fn scaled(full: (u32, u32), s: f32) -> (u32, u32) {
    let side = |n: u32| ((n as f32 * s).round() as u32).clamp(1, n.max(1));
    (side(full.0), side(full.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TARGET: Duration = Duration::from_millis(33);

    fn image(w: u32, h: u32, c: f32) -> Image {
        let mut i = Image::new(w, h);
        i.pixels.fill(Color::splat(c));
        i
    }

    #[test]
    fn halton_by_hand() {
        assert_eq!(jitter(0), (0.5, 0.5));
        assert_eq!(jitter(1), (0.5, 1.0 / 3.0));
        assert_eq!(jitter(2), (0.25, 2.0 / 3.0));
        assert_eq!(jitter(3), (0.75, 1.0 / 9.0));
        // The first 36 points of the sequence put exactly one point in each cell of a
        // 4 × 9 grid (2² × 3²): the samples fill the pixel evenly.
        let mut cells = [0; 36];
        for i in 0..36 {
            let (x, y) = (halton(i, 2), halton(i, 3));
            if i > 0 {
                assert_eq!(jitter(i), (x, y));
            }
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            cells[(y * 9.0) as usize * 4 + (x * 4.0) as usize] += 1;
        }
        assert!(cells.iter().all(|&n| n == 1), "{cells:?}");
    }

    #[test]
    fn scale_is_one_when_fast_enough_or_unmeasured() {
        let mut m = CostModel::default();
        assert_eq!(m.scale_for(1920 * 1080, TARGET), 1.0);
        // 10 ns a pixel: 20.7 ms for 1080p, within 33 ms.
        m.record_render(1000, Duration::from_nanos(10_000));
        assert_eq!(m.scale_for(1920 * 1080, TARGET), 1.0);
    }

    #[test]
    fn scale_holds_the_target_by_hand() {
        // 100 ns a pixel: a 1080p frame would take 207 ms; 33 ms allows s = sqrt(33/207.36)
        // = 0.399, rounded down to 6/16 = 0.375 (720x405: 29.2 ms).
        let mut m = CostModel::default();
        m.record_render(1_000_000, Duration::from_millis(100));
        let s = m.scale_for(1920 * 1080, TARGET);
        assert_eq!(s, 0.375);
        let (w, h) = scaled((1920, 1080), s);
        assert_eq!((w, h), (720, 405));
        assert!(m.predict(w as u64 * h as u64).unwrap() <= TARGET.as_secs_f64());
        // An overhead of 13 ms leaves 20 ms: sqrt(20/207.36) = 0.311 → 4/16.
        m.record_overhead(Duration::from_millis(13));
        assert_eq!(m.scale_for(1920 * 1080, TARGET), 0.25);
        // Hopelessly slow: the floor.
        m.record_render(1, Duration::from_secs(1));
        assert_eq!(m.scale_for(1920 * 1080, TARGET), MIN_SCALE);
    }

    #[test]
    fn moving_frames_converge_to_the_target_time_on_a_simulated_renderer() {
        // A renderer costing 60 ns a pixel plus 4 ms: after a few frames every moving frame
        // fits in the target, and is not far below it (not needlessly blurry).
        let mut s = Scheduler::new(TARGET, true);
        let full = (1920, 1080);
        let mut times = Vec::new();
        for _ in 0..20 {
            let pass = s.plan(true, false, full, 64).unwrap();
            assert!(pass.fresh);
            assert_eq!(pass.jitter, (0.5, 0.5));
            let px = pass.width as u64 * pass.height as u64;
            let render = Duration::from_nanos(60 * px);
            s.finish(&pass, &image(pass.width, pass.height, 0.5), render);
            s.record_overhead(&pass, Duration::from_millis(4));
            times.push((render + Duration::from_millis(4)).as_secs_f64());
        }
        for t in &times[3..] {
            assert!(*t <= TARGET.as_secs_f64() * 1.05, "{times:?}");
            assert!(*t >= TARGET.as_secs_f64() * 0.6, "{times:?}");
        }
    }

    #[test]
    fn not_adaptive_always_renders_the_window_size() {
        let mut s = Scheduler::new(TARGET, false);
        s.cost.record_render(1, Duration::from_secs(1));
        let pass = s.plan(true, false, (64, 48), 4).unwrap();
        assert_eq!((pass.width, pass.height), (64, 48));
    }

    #[test]
    fn a_still_camera_refines_to_the_target_then_stops() {
        let mut s = Scheduler::new(TARGET, true);
        s.cost.record_render(1, Duration::from_millis(1)); // slow: moving frames shrink
        let full = (64, 32);
        let moving = s.plan(true, false, full, 4).unwrap();
        assert!(moving.width < 64);
        s.finish(
            &moving,
            &image(moving.width, moving.height, 9.0),
            Duration::ZERO,
        );
        // Stopped: the full size from scratch, then three jittered samples, then nothing.
        let mut jitters = Vec::new();
        for k in 0..4 {
            let p = s.plan(false, false, full, 4).unwrap();
            assert_eq!((p.width, p.height), full);
            assert_eq!(p.fresh, k == 0);
            jitters.push(p.jitter);
            s.finish(&p, &image(64, 32, k as f32), Duration::ZERO);
        }
        assert_eq!(jitters, (0..4).map(jitter).collect::<Vec<_>>());
        // Still frames' overhead is not a moving frame's: ignored.
        let before = s.cost;
        let still = s.plan(false, false, full, 8).unwrap();
        s.record_overhead(&still, Duration::from_secs(1));
        assert_eq!(s.cost, before);
        assert_eq!(s.plan(false, false, full, 4), None);
        assert!(s.converged(full, 4));
        // The mean of 0, 1, 2, 3 (the moving frame's 9 is gone).
        assert_eq!(s.acc.samples, 4);
        assert!(s.acc.mean().pixels.iter().all(|&c| c == Color::splat(1.5)));
        // A larger target resumes where it stopped; moving starts over.
        assert!(!s.plan(false, false, full, 8).unwrap().fresh);
        assert!(s.plan(true, false, full, 8).unwrap().fresh);
    }

    #[test]
    fn a_pause_in_a_drag_keeps_the_reduced_frame_until_settled() {
        let mut s = Scheduler::new(TARGET, true);
        s.cost.record_render(1, Duration::from_millis(1));
        let full = (64, 32);
        let moving = s.plan(true, false, full, 4).unwrap();
        assert!(moving.width < 64);
        s.finish(
            &moving,
            &image(moving.width, moving.height, 1.0),
            Duration::ZERO,
        );
        // Still for less than SETTLE: nothing; moving again: a reduced frame at once.
        assert!(s.waiting(true, full));
        assert_eq!(s.plan(false, true, full, 4), None);
        assert!(s.plan(true, true, full, 4).unwrap().width < 64);
        s.finish(
            &moving,
            &image(moving.width, moving.height, 1.0),
            Duration::ZERO,
        );
        // Settled: the full size.
        assert!(!s.waiting(false, full));
        let p = s.plan(false, false, full, 4).unwrap();
        assert!(p.fresh && p.width == 64);
        s.finish(&p, &image(64, 32, 1.0), Duration::ZERO);
        // A full-size accumulation goes on refining even while settling.
        assert!(!s.waiting(true, full));
        assert!(!s.plan(false, true, full, 4).unwrap().fresh);
    }

    #[test]
    fn invalidate_and_resize_start_over() {
        let mut s = Scheduler::new(TARGET, true);
        let p = s.plan(false, false, (8, 8), 2).unwrap();
        s.finish(&p, &image(8, 8, 1.0), Duration::ZERO);
        assert!(!s.plan(false, false, (8, 8), 2).unwrap().fresh);
        s.invalidate();
        assert!(s.plan(false, false, (8, 8), 2).unwrap().fresh);
        let r = s.plan(false, false, (16, 8), 2).unwrap();
        assert!(r.fresh && r.width == 16);
    }

    #[test]
    fn scaled_sides_stay_in_range() {
        assert_eq!(scaled((1920, 1080), 0.5), (960, 540));
        assert_eq!(scaled((3, 1), 0.125), (1, 1));
        assert_eq!(scaled((100, 50), 1.0), (100, 50));
    }
}
