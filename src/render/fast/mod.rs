//! Stage 7 (fast path) — whole frames at interactive rates, for `whitted view` and
//! `whitted bench frames`: the same image as [`crate::render::render`] at one sample per
//! pixel (within float rounding; `tests/fast.rs` compares them), much faster.
//!
//! How:
//! - **Strips over rayon**: the frame is cut into strips of [`STRIP_ROWS`] rows, each a
//!   disjoint slice of the output; a worker renders a strip tile by tile with its own
//!   thread-local [`kernels::Workspace`], so there is no shared state and, once warm, no
//!   allocation.
//! - **A wavefront in sixteen-wide SIMD** ([`kernels`]): rays are traced sixteen at a time,
//!   depth by depth; shadow rays per light are packets with an early exit once all are
//!   blocked; shading runs in lanes, once per distinct primitive and material of a chunk.
//! - **Brute force for small scenes** ([`compiled`]): up to a few dozen primitives are all
//!   tested against each packet, which needs no coherence; larger scenes go through the
//!   scene's batched queries (`Scene::intersect_packet`, `occluded_packet`): the wide
//!   BVH's coherent packets for camera rays and shadow rays of neighbouring points, its
//!   streams for scattered rays, the kernels `whitted bench rays` measures.
//! - **AVX-512 or AVX2 by runtime detection**, a portable fallback elsewhere: the kernels
//!   are generic over [`crate::simd::Lanes16`] and run through [`crate::simd::Cpu::run`].
//!
//! Ray counts are the reference's: one primary ray per pixel, the same shadow, reflected
//! and refracted rays.

pub mod compiled;
mod film;
pub mod kernels;

use crate::camera::{CameraDesc, CameraError};
use crate::math::{Ray, Vec3};
use crate::render::RayStats;
use crate::sampling::Image;
use crate::scene::Scene;
use crate::simd::{Cpu, Isa, Kernel};
use compiled::Compiled;
use kernels::{Primary, StripJob, Workspace};
use rayon::prelude::*;
use std::cell::RefCell;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Rows per strip (one rayon task).
pub const STRIP_ROWS: u32 = 8;

/// What a frame shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    /// The Whitted image.
    #[default]
    Shaded,
    /// The geometric normal at the primary hit, `n/2 + 1/2` as RGB.
    Normals,
    /// `1 / (1 + t/d)` at the primary hit, `d` the eye's distance to `look_at`.
    Depth,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Shaded => "shaded",
            View::Normals => "normals",
            View::Depth => "depth",
        }
    }

    /// The next view in the cycle shaded → normals → depth.
    pub fn next(self) -> View {
        match self {
            View::Shaded => View::Normals,
            View::Normals => View::Depth,
            View::Depth => View::Shaded,
        }
    }
}

pub use crate::simd::LaneKind;

/// Lanes per packet: sixteen on every kind (AVX-512: one register, AVX2: a pair,
/// portable: an array), so one packet shape and one set of kernels serve them all.
pub const N: usize = 16;

/// `Camera`'s numbers for one frame, computed with `Camera::new`'s arithmetic (so the rays
/// are bit-identical; tested) and public so the kernels can make sixteen rays at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    pub origin: Vec3,
    pub forward: Vec3,
    /// `right · tan(fov/2) · W/H`
    pub right: Vec3,
    /// `up' · tan(fov/2)`
    pub up: Vec3,
    pub inv_width: f32,
    pub inv_height: f32,
    /// `|look_at − position|`, the unit of the depth view.
    pub view_distance: f32,
}

impl CameraFrame {
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Result<Self, CameraError> {
        // The same checks as `Camera::new`, so both accept the same cameras.
        crate::camera::Camera::new(desc, width, height)?;
        let forward = (desc.look_at - desc.position).normalize_or_zero();
        let right = forward.cross(desc.up).normalize_or_zero();
        let up = right.cross(forward);
        let tan_half = (desc.fov_degrees.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        Ok(Self {
            origin: desc.position,
            forward,
            right: right * (tan_half * aspect),
            up: up * tan_half,
            inv_width: 1.0 / width as f32,
            inv_height: 1.0 / height as f32,
            view_distance: (desc.look_at - desc.position).length(),
        })
    }

    /// The frame of a built camera (its pinhole part: a lens is the kernels' business).
    pub fn of(camera: &crate::camera::Camera) -> Self {
        let (origin, [forward, right, up], inv_width, inv_height) = camera.pinhole_frame();
        CameraFrame {
            origin,
            forward,
            right,
            up,
            inv_width,
            inv_height,
            view_distance: camera.focus_distance(),
        }
    }

    /// `Camera::ray`, for checking.
    pub fn ray(&self, i: u32, j: u32, sx: f32, sy: f32) -> Ray {
        let u = 2.0 * (i as f32 + sx) * self.inv_width - 1.0;
        let v = 1.0 - 2.0 * (j as f32 + sy) * self.inv_height;
        Ray::new(
            self.origin,
            (self.forward + self.right * u + self.up * v).normalize(),
        )
    }
}

/// One frame to render.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub camera: CameraDesc,
    pub width: u32,
    pub height: u32,
    /// Where in each pixel the one sample goes; (0.5, 0.5) is what `render` does at 1 spp.
    pub jitter: (f32, f32),
    pub view: View,
}

impl Frame {
    /// A shaded frame through pixel centres.
    pub fn new(camera: CameraDesc, width: u32, height: u32) -> Self {
        Frame {
            camera,
            width,
            height,
            jitter: (0.5, 0.5),
            view: View::Shaded,
        }
    }
}

/// What a frame cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    pub rays: RayStats,
    pub elapsed: Duration,
}

thread_local! {
    /// Each worker's scratch space, kept across frames so a warm frame allocates nothing.
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
}

/// A scene made ready for fast frames.
pub struct FastRenderer {
    scene: Arc<Scene>,
    compiled: Compiled,
    lanes: Cpu,
    pool: Option<rayon::ThreadPool>,
}

impl FastRenderer {
    /// The best lanes this CPU has, on rayon's global pool.
    pub fn new(scene: Arc<Scene>) -> Self {
        let compiled = Compiled::new(&scene);
        FastRenderer {
            scene,
            compiled,
            lanes: Cpu::best(),
            pool: None,
        }
    }

    /// Runs on a pool of `threads` workers (`None`: rayon's global pool, all cores).
    pub fn with_threads(mut self, threads: Option<usize>) -> Self {
        self.pool =
            threads.and_then(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build().ok());
        self
    }

    /// Uses `lanes` if this CPU has them; else the widest narrower kind it has (AVX-512,
    /// then AVX2, then portable).
    pub fn with_lanes(mut self, lanes: LaneKind) -> Self {
        self.lanes = Cpu::at_most(lanes);
        self
    }

    pub fn lanes(&self) -> LaneKind {
        self.lanes.kind()
    }

    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// Whether every primitive is tested in SIMD (a small scene) rather than through the
    /// accelerator.
    pub fn brute_force(&self) -> bool {
        self.compiled.brute_force
    }

    /// Renders `frame` into `image` (resized to the frame if needed). Fails only for a
    /// camera `Scene::build` would refuse.
    pub fn render(&self, frame: &Frame, image: &mut Image) -> Result<FrameStats, CameraError> {
        let start = Instant::now();
        let (w, h) = (frame.width, frame.height);
        let camera = CameraFrame::new(&frame.camera, w, h)?;
        let s = &self.scene.settings;
        // One sample a pixel through its centre or the frame's jitter: the kernels' frames.
        // A lens, a shutter, a filter or adaptive sampling take the scene's own samples.
        if self.compiled.unsupported.is_some()
            || self.scene.camera.has_lens()
            || self.scene.sample_dims().time
            || !s.filter.is_pixel_box()
            || s.adaptive.is_some()
        {
            return self.render_scalar(frame, image, start);
        }
        if image.width != w || image.height != h {
            *image = Image::new(w, h);
        }
        // Per-frame invariants, computed once: the eye's culling cones.
        let mut eye_cones = [None; compiled::BRUTE_FORCE_MAX];
        self.compiled.eye_cones(camera.origin, &mut eye_cones);
        let job = |y0: u32| StripJob {
            eye_cones: &eye_cones,
            scene: &self.scene,
            compiled: &self.compiled,
            camera: &camera,
            x0: 0,
            width: w,
            y0,
            y1: (y0 + STRIP_ROWS).min(h),
            primary: Primary::Jitter(frame.jitter.0, frame.jitter.1),
            view: frame.view,
        };
        let lanes = self.lanes;
        let pixels = &mut image.pixels;
        let mut run = move || {
            pixels
                .par_chunks_mut((w * STRIP_ROWS) as usize)
                .enumerate()
                .map(|(k, rows)| {
                    let job = job(k as u32 * STRIP_ROWS);
                    WORKSPACE.with_borrow_mut(|ws| render_strip(lanes, &job, ws, rows))
                })
                .reduce(RayStats::default, |mut a, b| {
                    a += b;
                    a
                })
        };
        let rays = match &self.pool {
            Some(pool) => pool.install(run),
            None => run(),
        };
        Ok(FrameStats {
            rays,
            elapsed: start.elapsed(),
        })
    }
}

impl FastRenderer {
    /// A frame with the scene's own samples, by `render` (the wavefront where it models the
    /// scene, else the scalar renderer) at the frame's camera and size; the jitter and the
    /// view are not used.
    fn render_scalar(
        &self,
        frame: &Frame,
        image: &mut Image,
        start: Instant,
    ) -> Result<FrameStats, CameraError> {
        let mut scene = (*self.scene).clone();
        scene.camera = crate::camera::Camera::with_optics(
            &frame.camera,
            &self.scene_optics(),
            frame.width,
            frame.height,
        )?;
        scene.settings.width = frame.width;
        scene.settings.height = frame.height;
        let run = || {
            let options = crate::render::RenderOptions {
                threads: Some(rayon::current_num_threads()),
                ..Default::default()
            };
            crate::render::render(&scene, &options)
        };
        let out = match &self.pool {
            Some(pool) => pool.install(run),
            None => run(),
        };
        *image = out.image;
        Ok(FrameStats {
            rays: out.stats,
            elapsed: start.elapsed(),
        })
    }

    fn scene_optics(&self) -> crate::camera::CameraOptics {
        self.scene.camera.optics()
    }
}

/// What [`render_scene`] did.
pub struct SceneRender {
    pub image: Image,
    pub rays: RayStats,
    /// False when cancelled before every strip was rendered.
    pub complete: bool,
    /// With adaptive supersampling: rays traced against a full subdivision.
    pub adaptive: Option<crate::render::adaptive::AdaptiveStats>,
}

/// Renders the pixels `[x0, x1) × [y0, y1)` of `scene` (within the image) with its own
/// settings (size, samples per pixel, sampler, lens) through the kernels, on the current
/// rayon pool, with the best lanes this CPU has, into an image of the region's size; `None`
/// when the kernels do not model the scene (`why_not` says why). Each pixel is bit for bit
/// what the whole image gives it: the region is grown to whole strips and tiles of the
/// image's grid (whose rays are traced together, culled and budgeted together) and cut
/// back. `progress` hears `(pixels done, pixels)` after each strip; once `cancel` is set,
/// strips not yet begun are left black.
pub fn render_scene(
    scene: &Scene,
    region: (u32, u32, u32, u32),
    progress: Option<crate::render::Progress>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Option<SceneRender> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    if why_not(scene).is_some() {
        return None;
    }
    let compiled = Compiled::new(scene);
    let (w, h) = (scene.settings.width, scene.settings.height);
    let (rx0, ry0, rx1, ry1) = region;
    debug_assert!(
        rx0 <= rx1 && rx1 <= w && ry0 <= ry1 && ry1 <= h,
        "region inside the image"
    );
    let grid = |v: u32, step: u32| v - v % step;
    let (x0, y0) = (grid(rx0, kernels::TILE_W), grid(ry0, STRIP_ROWS));
    let x1 = rx1.next_multiple_of(kernels::TILE_W).min(w);
    let y1 = ry1.next_multiple_of(STRIP_ROWS).min(h);
    let camera = CameraFrame::of(&scene.camera);
    let mut eye_cones = [None; compiled::BRUTE_FORCE_MAX];
    compiled.eye_cones(camera.origin, &mut eye_cones);
    let lanes = Cpu::best();
    let (rw, rh) = (x1 - x0, y1 - y0);
    if let Some(a) = &scene.settings.adaptive {
        let job = || StripJob {
            eye_cones: &eye_cones,
            scene,
            compiled: &compiled,
            camera: &camera,
            x0: 0,
            width: 0,
            y0: 0,
            y1: 0,
            primary: Primary::Rays,
            view: View::Shaded,
        };
        return Some(film::render_adaptive(
            scene, region, a, lanes, &job, progress, cancel,
        ));
    }
    if !scene.settings.filter.is_pixel_box() {
        let job = |sy0: u32, sx0: u32, sx1: u32, sy1: u32| StripJob {
            eye_cones: &eye_cones,
            scene,
            compiled: &compiled,
            camera: &camera,
            x0: sx0,
            width: sx1 - sx0,
            y0: sy0,
            y1: (sy0 + STRIP_ROWS).min(sy1),
            primary: Primary::Scene,
            view: View::Shaded,
        };
        return Some(film::render_filtered(
            scene, region, lanes, &job, progress, cancel,
        ));
    }
    let mut image = Image::new(rw, rh);
    let pixels = (rw * rh) as usize;
    let done = AtomicUsize::new(0);
    let stopped = AtomicBool::new(false);
    let rays = image
        .pixels
        .par_chunks_mut(((rw * STRIP_ROWS) as usize).max(1))
        .enumerate()
        .map(|(k, rows)| {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                stopped.store(true, Ordering::Relaxed);
                return RayStats::default();
            }
            let sy0 = y0 + k as u32 * STRIP_ROWS;
            let job = StripJob {
                eye_cones: &eye_cones,
                scene,
                compiled: &compiled,
                camera: &camera,
                x0,
                width: rw,
                y0: sy0,
                y1: (sy0 + STRIP_ROWS).min(y1),
                primary: Primary::Scene,
                view: View::Shaded,
            };
            let rays = WORKSPACE.with_borrow_mut(|ws| render_strip(lanes, &job, ws, rows));
            let n = done.fetch_add(rows.len(), Ordering::Relaxed) + rows.len();
            if let Some(p) = progress {
                p(n, pixels);
            }
            rays
        })
        .reduce(RayStats::default, |mut a, b| {
            a += b;
            a
        });
    if (x0, y0, x1, y1) != region {
        image = crop(&image, (rx0 - x0, ry0 - y0), (rx1 - rx0, ry1 - ry0));
    }
    Some(SceneRender {
        image,
        rays,
        complete: !stopped.load(Ordering::Relaxed),
        adaptive: None,
    })
}

/// The `(w, h)` pixels of `image` from corner `(x, y)`.
fn crop(image: &Image, (x, y): (u32, u32), (w, h): (u32, u32)) -> Image {
    let mut out = Image::new(w, h);
    for row in 0..h {
        let from = ((y + row) * image.width + x) as usize;
        let to = (row * w) as usize;
        out.pixels[to..to + w as usize].copy_from_slice(&image.pixels[from..from + w as usize]);
    }
    out
}

/// Why [`render_scene`] cannot render `scene` (a feature the kernels do not model yet),
/// or `None` when it can.
pub fn why_not(scene: &Scene) -> Option<&'static str> {
    compiled::unsupported(scene)
}

fn render_strip(
    lanes: Cpu,
    job: &StripJob,
    ws: &mut Workspace,
    out: &mut [crate::math::Color],
) -> RayStats {
    lanes.run(Strip { job, ws, out })
}

/// [`kernels::render_strip`] as a [`Kernel`], on the sixteen lanes of each kind.
struct Strip<'a, 'j> {
    job: &'a StripJob<'j>,
    ws: &'a mut Workspace,
    out: &'a mut [crate::math::Color],
}

impl Kernel for Strip<'_, '_> {
    type Output = RayStats;
    #[inline(always)]
    fn run<S: Isa>(self, _: S) -> RayStats {
        kernels::render_strip::<S::F16>(self.job, self.ws, self.out)
    }
}
