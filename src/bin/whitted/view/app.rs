//! The viewer's window and event loop (winit + softbuffer): input → camera
//! ([`super::controls`]), the scheduler's next pass → the fast frame path (or the scalar
//! renderer for the heatmap) → [`super::present`] → the window. Everything runs on the
//! event-loop thread except the frame itself (rayon workers) and screenshots (a thread
//! each, joined before exit).

use super::controls::{self, FlyKeys};
use super::overlay::{self, Canvas};
use super::present::{SrgbTable, blit, to_rgb8};
use super::schedule::{SETTLE, Scheduler};
use super::{ViewArgs, no_display};
use crate::{Failure, format_error, input_error, load};
use std::collections::HashSet;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};
use whitted::accel::AccelKind;
use whitted::camera::{Camera, CameraDesc};
use whitted::inspect::aov::viridis;
use whitted::inspect::aov::{AovKind, render_aovs};
use whitted::inspect::explain::{explain_pixel, to_text};
use whitted::io::image_out::write_atomically;
use whitted::io::write_image;
use whitted::math::Color;
use whitted::render::fast::{FastRenderer, Frame, View};
use whitted::render::{RenderOptions, render};
use whitted::sampling::Image;
use whitted::sampling::film::decode_srgb;
use whitted::scene::Scene;
use winit::application::ApplicationHandler;
use winit::dpi::{PhysicalPosition, PhysicalSize};
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// How often the scene file's modification time is checked.
const POLL_INTERVAL: Duration = Duration::from_millis(500);
/// How often the title's statistics are refreshed.
const STATS_INTERVAL: Duration = Duration::from_millis(500);
/// A press and release closer than this (pixels) is a click, not a drag.
const CLICK_SLOP: f64 = 3.0;
/// Refinement target when the scene asks for one sample.
const DEFAULT_REFINE_SAMPLES: u32 = 64;
/// The longest step of a fly key between two frames (a stall must not jump the camera).
const MAX_FLY_STEP: Duration = Duration::from_millis(100);

pub const HELP: &str = "\
whitted view — keys and mouse
  left drag          orbit around look_at
  right drag         pan
  wheel              zoom (towards look_at)
  W A S D            fly forward, left, back, right
  Q E                fly down, up
  Shift              fly 4x faster
  left click         print the ray tree of the pixel under the cursor
  V, or 1 2 3 4      view: shaded, normals, depth, intersection-test heatmap
  B                  next accelerator (none, spheres, sphere-tree, grid, octree, bvh)
  + -                maximum depth up, down
  P                  save a full-quality render of the current view (PNG)
  R                  reload the scene file (it also reloads when the file changes)
  C                  print the camera as a TOML [camera] block
  Home               back to the scene's camera
  H, F1              this help (in the window and on the terminal)
  O                  the status line in the window on, off
  Esc                quit
";

/// What the window shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ViewMode {
    /// One of the fast path's views (shaded, normals, depth).
    Fast(View),
    /// Primitive intersection tests per pixel (the scalar renderer's counts), viridis.
    Heatmap,
}

impl ViewMode {
    fn name(self) -> &'static str {
        match self {
            ViewMode::Fast(v) => v.name(),
            ViewMode::Heatmap => "heatmap",
        }
    }

    fn next(self) -> ViewMode {
        match self {
            ViewMode::Fast(View::Depth) => ViewMode::Heatmap,
            ViewMode::Fast(v) => ViewMode::Fast(v.next()),
            ViewMode::Heatmap => ViewMode::Fast(View::Shaded),
        }
    }
}

/// The scene as loaded from its file, with the settings the viewer overrides applied.
struct Loaded {
    /// The file's own camera (so a reload can tell whether the file moved it).
    file_camera: CameraDesc,
    /// The file's samples per pixel (screenshots render at this).
    file_samples: u32,
    scene: Arc<Scene>,
    fast: FastRenderer,
    stamp: Option<(SystemTime, u64)>,
}

fn stamp(path: &Path) -> Option<(SystemTime, u64)> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.modified().ok()?, m.len()))
}

/// Mouse and keys held.
#[derive(Default)]
struct Input {
    cursor: PhysicalPosition<f64>,
    /// Where the left button went down, and whether it has moved far enough to be a drag.
    left: Option<(PhysicalPosition<f64>, bool)>,
    right: bool,
    keys: FlyKeys,
    shift: bool,
}

/// Counts behind the title.
struct Stats {
    since: Instant,
    frames: u32,
    rays: u64,
    /// Time spent in those frames: rates are per busy second, so a view that converged
    /// half-way through the interval does not read as half the frame rate.
    busy: Duration,
    /// Of which tracing rays (the rest: upscaling, presenting, events).
    rendering: Duration,
    /// Last pass's size.
    size: (u32, u32),
    /// Largest heatmap count of the last heatmap frame.
    heat_max: u64,
    /// The last summary, for `--print-stats`.
    line: String,
}

/// The `--test-dir` hook.
struct TestHook {
    dir: PathBuf,
    /// Still views dumped so far.
    episode: u32,
}

struct Gpu {
    window: Rc<Window>,
    surface: softbuffer::Surface<Rc<Window>, Rc<Window>>,
    // Kept alive for the surface's sake.
    _context: softbuffer::Context<Rc<Window>>,
}

pub struct App {
    args: ViewArgs,
    /// The scene file's name for the title.
    name: String,
    loaded: Loaded,
    camera: CameraDesc,
    /// The last camera a frame rendered with (a camera the renderer refuses reverts to it).
    good_camera: CameraDesc,
    max_depth: Option<u32>,
    accel: Option<AccelKind>,
    view: ViewMode,
    scheduler: Scheduler,
    /// The pass's render target.
    image: Image,
    /// A copy of the scene for the scalar paths (heatmap, clicks, screenshots), whose
    /// camera and size are set per use; made on first need.
    scalar: Option<Scene>,
    gpu: Option<Gpu>,
    input: Input,
    /// Something in the view changed since the last frame.
    moved: bool,
    last_frame: Instant,
    /// When the view last changed (for [`SETTLE`]).
    last_change: Instant,
    next_poll: Instant,
    stats: Stats,
    table: SrgbTable,
    /// What the window shows, as last presented.
    shown: Vec<u32>,
    /// The reduced frame encoded, before upscaling.
    scratch: Vec<u32>,
    test: Option<TestHook>,
    screenshots: Vec<JoinHandle<()>>,
    screenshot_names: HashSet<PathBuf>,
    /// Why the loop ended early (the window could not be opened).
    failure: Option<Failure>,
    /// Draw the status line into the frame (off with `--test-dir`, whose frames are
    /// compared with renders); `O` toggles it.
    status_overlay: bool,
    /// Draw the keys into the frame (`H`).
    help_overlay: bool,
    /// The status line's frame rate, refreshed with the title.
    fps: Option<f64>,
}

impl App {
    pub fn new(args: ViewArgs) -> Result<App, Failure> {
        if let Some(t) = args.threads {
            // The fast path, the heatmap and screenshots all run on rayon's global pool.
            let _ = rayon::ThreadPoolBuilder::new()
                .num_threads(t as usize)
                .build_global();
        }
        let loaded = load_scene(&args.scene, args.max_depth, args.accel)?;
        let name = args.scene.file_name().map_or_else(
            || args.scene.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        let test = args.test_dir.as_ref().map(|dir| TestHook {
            dir: dir.clone(),
            episode: 0,
        });
        let target = Duration::from_secs_f64(1.0 / args.target_fps);
        let now = Instant::now();
        Ok(App {
            name,
            camera: loaded.file_camera.clone(),
            good_camera: loaded.file_camera.clone(),
            max_depth: args.max_depth,
            accel: args.accel,
            view: ViewMode::Fast(View::Shaded),
            scheduler: Scheduler::new(target, test.is_none()),
            image: Image::new(1, 1),
            scalar: None,
            gpu: None,
            input: Input::default(),
            moved: true,
            last_frame: now,
            last_change: now,
            next_poll: now + POLL_INTERVAL,
            stats: Stats {
                since: now,
                frames: 0,
                rays: 0,
                busy: Duration::ZERO,
                rendering: Duration::ZERO,
                size: (0, 0),
                heat_max: 0,
                line: String::new(),
            },
            table: SrgbTable::default(),
            shown: Vec::new(),
            scratch: Vec::new(),
            test,
            screenshots: Vec::new(),
            screenshot_names: HashSet::new(),
            failure: None,
            status_overlay: args.test_dir.is_none(),
            help_overlay: false,
            fps: None,
            loaded,
            args,
        })
    }

    /// Opens the window and runs until it closes.
    pub fn run(mut self) -> Result<u8, Failure> {
        let event_loop = EventLoop::new().map_err(no_display)?;
        event_loop.set_control_flow(ControlFlow::Poll);
        let result = event_loop.run_app(&mut self);
        self.join_screenshots();
        if let Some(f) = self.failure.take() {
            return Err(f);
        }
        result
            .map_err(|e| Failure::from(anyhow::anyhow!("the window's event loop failed: {e}")))?;
        Ok(0)
    }

    /// The window's size in pixels (the scene's image size until the window exists).
    fn full_size(&self) -> (u32, u32) {
        match &self.gpu {
            Some(g) => {
                let s = g.window.inner_size();
                (s.width.max(1), s.height.max(1))
            }
            None => self.initial_size(),
        }
    }

    fn initial_size(&self) -> (u32, u32) {
        self.args.size.unwrap_or((
            self.loaded.scene.settings.width,
            self.loaded.scene.settings.height,
        ))
    }

    fn target_samples(&self) -> u32 {
        match self.view {
            // Test counts are of centre rays: nothing to refine.
            ViewMode::Heatmap => 1,
            ViewMode::Fast(_) => {
                self.args
                    .samples
                    .unwrap_or(match self.loaded.scene.settings.samples {
                        1 => DEFAULT_REFINE_SAMPLES,
                        n => n,
                    })
            }
        }
    }

    fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<(), Failure> {
        let (w, h) = self.initial_size();
        let attributes = Window::default_attributes()
            .with_title(format!("whitted view — {}", self.name))
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Rc::new(event_loop.create_window(attributes).map_err(no_display)?);
        let context = softbuffer::Context::new(window.clone()).map_err(no_display)?;
        let surface = softbuffer::Surface::new(&context, window.clone()).map_err(no_display)?;
        if self.test.is_some() {
            let s = window.inner_size();
            println!(
                "view-test: ready window={} size={}x{}",
                u64::from(window.id()),
                s.width,
                s.height
            );
        }
        self.gpu = Some(Gpu {
            window,
            surface,
            _context: context,
        });
        eprintln!("whitted view: press H for the keys");
        Ok(())
    }

    // --- the scene ---------------------------------------------------------------------

    /// Swaps in a rebuilt scene (new depth or accelerator) keeping the file's data.
    fn replace_scene(&mut self, scene: Scene) {
        let scene = Arc::new(scene);
        self.loaded.fast = FastRenderer::new(scene.clone());
        self.loaded.scene = scene;
        self.scalar = None;
        self.scheduler.invalidate();
        self.scheduler.forget_cost();
        self.moved = true;
    }

    fn reload(&mut self, why: &str) {
        match load_scene(&self.args.scene, self.max_depth, self.accel) {
            Ok(loaded) => {
                // Keep the user's view unless the file's camera itself changed.
                if loaded.file_camera != self.loaded.file_camera {
                    self.camera = loaded.file_camera.clone();
                }
                self.loaded = loaded;
                self.scalar = None;
                self.scheduler.invalidate();
                self.scheduler.forget_cost();
                self.moved = true;
                eprintln!("reloaded {} ({why})", self.args.scene.display());
            }
            Err(f) => {
                // Record the broken file's stamp too, so it is reported once per change.
                self.loaded.stamp = stamp(&self.args.scene);
                eprintln!(
                    "error: {}(still showing the previous scene)",
                    format_error(&f.error)
                );
            }
        }
    }

    fn poll_file(&mut self) {
        let now = stamp(&self.args.scene);
        if now.is_some() && now != self.loaded.stamp {
            self.reload("the file changed");
        }
    }

    fn set_depth(&mut self, depth: u32) {
        let depth = depth.min(1000);
        self.max_depth = Some(depth);
        let mut scene = (*self.loaded.scene).clone();
        scene.settings.max_depth = depth;
        self.replace_scene(scene);
        eprintln!("max depth {depth}");
    }

    fn next_accel(&mut self) {
        let now = self.loaded.scene.settings.accel;
        let i = AccelKind::ALL.iter().position(|&k| k == now).unwrap_or(0);
        let kind = AccelKind::ALL[(i + 1) % AccelKind::ALL.len()];
        self.accel = Some(kind);
        let start = Instant::now();
        let scene = (*self.loaded.scene).clone().with_accel(kind);
        let built = start.elapsed();
        self.replace_scene(scene);
        let note = if self.loaded.fast.brute_force() {
            " (this scene is small enough that shaded frames test every primitive in SIMD; \
             the accelerator serves the heatmap, clicks and screenshots)"
        } else {
            ""
        };
        eprintln!(
            "accelerator {kind}, built in {:.1} ms{note}",
            built.as_secs_f64() * 1e3
        );
    }

    /// The scalar copy of the scene, looking through the current camera at `width ×
    /// height` with `samples` per pixel.
    fn scalar_scene(&mut self, width: u32, height: u32, samples: u32) -> Option<&Scene> {
        let camera = Camera::new(&self.camera, width, height).ok()?;
        let scene = self
            .scalar
            .get_or_insert_with(|| (*self.loaded.scene).clone());
        scene.camera = camera;
        scene.settings.width = width;
        scene.settings.height = height;
        scene.settings.samples = samples;
        Some(scene)
    }

    // --- frames -----------------------------------------------------------------------

    /// Advances the fly keys by the time since the last frame.
    fn fly(&mut self, now: Instant) {
        let dt = (now - self.last_frame).min(MAX_FLY_STEP);
        self.last_frame = now;
        if !self.input.keys.any() {
            return;
        }
        let distance = (self.camera.look_at - self.camera.position).length();
        let speed = controls::fly_speed(
            self.loaded.scene.bounds().extent().length(),
            distance,
            self.input.shift,
        );
        self.camera = controls::fly(
            &self.camera,
            self.input.keys.direction(),
            speed * dt.as_secs_f32(),
        );
        self.moved = true;
    }

    fn redraw(&mut self) {
        let frame_start = Instant::now();
        self.fly(frame_start);
        let full = self.full_size();
        let target = self.target_samples();
        if self.moved {
            self.last_change = frame_start;
        }
        let settling = frame_start < self.last_change + SETTLE;
        let Some(pass) = self.scheduler.plan(self.moved, settling, full, target) else {
            // Converged: only the system asks for a redraw now (the window was uncovered),
            // so show the accumulated image again.
            self.present(full);
            return;
        };
        self.moved = false;
        let render_start = Instant::now();
        let rays = match self.render_pass(pass.width, pass.height, pass.jitter) {
            Ok(rays) => rays,
            Err(why) => {
                // A camera the renderer refuses (degenerate after a wild move): undo it.
                eprintln!("camera refused ({why}); keeping the last one");
                self.camera = self.good_camera.clone();
                self.moved = true;
                return;
            }
        };
        self.good_camera = self.camera.clone();
        let render_time = render_start.elapsed();
        self.scheduler.finish(&pass, &self.image, render_time);
        self.present(full);
        self.scheduler
            .record_overhead(&pass, frame_start.elapsed().saturating_sub(render_time));
        self.stats.frames += 1;
        self.stats.rays += rays;
        self.stats.busy += frame_start.elapsed();
        self.stats.rendering += render_time;
        self.stats.size = (pass.width, pass.height);
        self.test_hook(&pass, full, target);
    }

    /// Renders one pass into `self.image`; the rays it traced.
    fn render_pass(&mut self, width: u32, height: u32, jitter: (f32, f32)) -> Result<u64, String> {
        match self.view {
            ViewMode::Fast(view) => {
                let frame = Frame {
                    camera: self.camera.clone(),
                    width,
                    height,
                    jitter,
                    view,
                };
                let stats = self
                    .loaded
                    .fast
                    .render(&frame, &mut self.image)
                    .map_err(|e| e.to_string())?;
                Ok(stats.rays.total_rays())
            }
            ViewMode::Heatmap => {
                let scene = self
                    .scalar_scene(width, height, 1)
                    .ok_or("the camera is degenerate")?;
                // The `tests` AOV's primitive-test channel, scaled to its maximum.
                let aov = render_aovs(scene, &[AovKind::Tests]).remove(0);
                let counts: Vec<u64> = aov.raw.pixels.iter().map(|c| c.x as u64).collect();
                let top = counts.iter().copied().max().unwrap_or(0);
                let mut image = Image::new(width, height);
                for (p, &n) in image.pixels.iter_mut().zip(&counts) {
                    let [r, g, b] = viridis(n as f32 / top.max(1) as f32);
                    *p = Color::new(decode_srgb(r), decode_srgb(g), decode_srgb(b));
                }
                self.image = image;
                self.stats.heat_max = top;
                Ok(0)
            }
        }
    }

    fn present(&mut self, full: (u32, u32)) {
        let status = self.status_overlay.then(|| {
            let fps = self.fps.map_or("-".to_string(), |f| format!("{f:.1}"));
            format!(
                "{fps} fps · {}x{} · {}/{} spp · {} · H: keys",
                full.0,
                full.1,
                self.scheduler.acc.samples,
                self.target_samples(),
                self.view.name()
            )
        });
        let Some(gpu) = &mut self.gpu else { return };
        let (Some(w), Some(h)) = (NonZeroU32::new(full.0), NonZeroU32::new(full.1)) else {
            return;
        };
        if let Err(e) = gpu.surface.resize(w, h) {
            eprintln!("error: cannot size the window's buffer: {e}");
            return;
        }
        let mut buffer = match gpu.surface.buffer_mut() {
            Ok(b) => b,
            Err(e) => {
                eprintln!("error: cannot draw into the window: {e}");
                return;
            }
        };
        let acc = &self.scheduler.acc;
        blit(
            &self.table,
            acc.sum(),
            (acc.width, acc.height),
            acc.samples,
            &mut buffer,
            full,
            &mut self.scratch,
        );
        let mut canvas = Canvas {
            pixels: &mut buffer,
            width: full.0,
            height: full.1,
        };
        if let Some(line) = &status {
            canvas.block(0, 0, &[line]);
        }
        if self.help_overlay {
            let lines: Vec<&str> = HELP.lines().collect();
            let top = if self.status_overlay {
                overlay::CELL_H + overlay::MARGIN
            } else {
                0
            };
            canvas.block(0, top, &lines);
        }
        if self.test.is_some() {
            self.shown.clear();
            self.shown.extend_from_slice(&buffer);
        }
        if let Err(e) = buffer.present() {
            eprintln!("error: cannot show the frame: {e}");
        }
    }

    fn update_title(&mut self, now: Instant) {
        let secs = (now - self.stats.since).as_secs_f64();
        if secs < STATS_INTERVAL.as_secs_f64() {
            return;
        }
        let full = self.full_size();
        let acc = &self.scheduler.acc;
        let activity = if self.stats.frames == 0 {
            "idle".to_string()
        } else {
            let busy = self.stats.busy.as_secs_f64().max(1e-9);
            let n = self.stats.frames as f64;
            self.fps = Some(n / busy);
            format!(
                "{:.1} fps, {:.1} Mrays/s, {:.1} ms/frame ({:.1} tracing)",
                n / busy,
                self.stats.rays as f64 / busy / 1e6,
                busy / n * 1e3,
                self.stats.rendering.as_secs_f64() / n * 1e3,
            )
        };
        let (w, h) = self.stats.size;
        let heat = if self.view == ViewMode::Heatmap {
            format!(" (max {} tests)", self.stats.heat_max)
        } else {
            String::new()
        };
        let line = format!(
            "{activity} · {}/{} spp · {w}x{h} of {}x{} · {}{heat} · depth {} · {}",
            acc.samples,
            self.target_samples(),
            full.0,
            full.1,
            self.view.name(),
            self.loaded.scene.settings.max_depth,
            self.loaded.scene.settings.accel,
        );
        if let Some(g) = &self.gpu {
            g.window
                .set_title(&format!("whitted view — {} — {line}", self.name));
        }
        if self.args.print_stats && line != self.stats.line {
            println!("stats: {line}");
        }
        self.stats.line = line;
        self.stats.since = now;
        self.stats.frames = 0;
        self.stats.rays = 0;
        self.stats.busy = Duration::ZERO;
        self.stats.rendering = Duration::ZERO;
    }

    // --- actions ----------------------------------------------------------------------

    fn explain_click(&mut self, at: PhysicalPosition<f64>) {
        let (w, h) = self.full_size();
        if at.x < 0.0 || at.y < 0.0 || at.x >= w as f64 || at.y >= h as f64 {
            return;
        }
        let (x, y) = (at.x as u32, at.y as u32);
        let Some(scene) = self.scalar_scene(w, h, 1) else {
            return;
        };
        match explain_pixel(scene, x, y) {
            Ok(e) => print!("{}", to_text(&e)),
            Err(e) => eprintln!("error: cannot explain pixel {x},{y}: {e}"),
        }
    }

    fn screenshot(&mut self) {
        let (w, h) = self.full_size();
        let samples = self.loaded.file_samples.max(1);
        let path = self.screenshot_path();
        let Some(scene) = self.scalar_scene(w, h, samples) else {
            return;
        };
        let scene = scene.clone();
        eprintln!("rendering {w}x{h} at {samples} spp to {} …", path.display());
        self.screenshots.push(std::thread::spawn(move || {
            let out = render(&scene, &RenderOptions::default());
            match write_image(&path, &out.image) {
                Ok(()) => println!(
                    "wrote {} ({w}x{h}, {samples} spp, {:.2} s)",
                    path.display(),
                    out.elapsed.as_secs_f64()
                ),
                Err(e) => eprintln!("error: the screenshot was not saved: {e}"),
            }
        }));
    }

    /// `SCENE-view-N.png` beside the working directory (the test directory in tests),
    /// the first N neither on disk nor already given out.
    fn screenshot_path(&mut self) -> PathBuf {
        let stem = self
            .args
            .scene
            .file_stem()
            .map_or("whitted".into(), |s| s.to_string_lossy().into_owned());
        let dir = self
            .test
            .as_ref()
            .map_or_else(|| PathBuf::from("."), |t| t.dir.clone());
        let mut n = 1;
        loop {
            let p = dir.join(format!("{stem}-view-{n}.png"));
            if !p.exists() && self.screenshot_names.insert(p.clone()) {
                return p;
            }
            n += 1;
        }
    }

    fn join_screenshots(&mut self) {
        if !self.screenshots.is_empty() {
            eprintln!("waiting for screenshots to finish…");
        }
        for t in self.screenshots.drain(..) {
            let _ = t.join();
        }
    }

    fn test_hook(&mut self, pass: &super::schedule::Pass, full: (u32, u32), target: u32) {
        let Some(test) = &mut self.test else { return };
        let at_full = (pass.width, pass.height) == full;
        let first = pass.fresh && at_full;
        let converged = self.scheduler.converged(full, target);
        if !first && !converged {
            return;
        }
        // What the window shows: read back from it where the platform can, else the
        // buffer that was presented.
        let (pixels, source) = match self.gpu.as_mut().map(|g| g.surface.fetch()) {
            Some(Ok(p)) if p.len() == self.shown.len() => (p, "window"),
            _ => (self.shown.clone(), "buffer"),
        };
        let dump = |name: &str| {
            let path = test.dir.join(format!("{name}-{}.png", test.episode));
            match save_png(&path, &pixels, full) {
                Ok(()) => path.display().to_string(),
                Err(e) => format!("(not saved: {e})"),
            }
        };
        let c = &self.camera;
        let v = |v: whitted::math::Vec3| format!("{},{},{}", v.x, v.y, v.z);
        if first {
            let path = dump("first");
            println!(
                "view-test: first {} file={path} source={source}",
                test.episode
            );
        }
        if converged {
            let path = dump("converged");
            println!(
                "view-test: converged {} samples={} file={path} source={source} position={} look_at={} view={} depth={}",
                test.episode,
                self.scheduler.acc.samples,
                v(c.position),
                v(c.look_at),
                self.view.name(),
                self.loaded.scene.settings.max_depth,
            );
            test.episode += 1;
        }
    }

    // --- input ------------------------------------------------------------------------

    fn key(&mut self, event_loop: &ActiveEventLoop, event: &KeyEvent) {
        let pressed = event.state == ElementState::Pressed;
        let PhysicalKey::Code(code) = event.physical_key else {
            return;
        };
        let keys = &mut self.input.keys;
        let held = match code {
            KeyCode::KeyW => Some(&mut keys.forward),
            KeyCode::KeyS => Some(&mut keys.back),
            KeyCode::KeyA => Some(&mut keys.left),
            KeyCode::KeyD => Some(&mut keys.right),
            KeyCode::KeyQ => Some(&mut keys.down),
            KeyCode::KeyE => Some(&mut keys.up),
            _ => None,
        };
        if let Some(k) = held {
            if pressed && !*k {
                // Motion starts now, not at the last (possibly long ago) frame.
                self.last_frame = Instant::now();
            }
            *k = pressed;
            return;
        }
        if !pressed {
            return;
        }
        let plus = matches!(code, KeyCode::Equal | KeyCode::NumpadAdd)
            || event.logical_key == Key::Character("+".into());
        let minus = matches!(code, KeyCode::Minus | KeyCode::NumpadSubtract);
        if plus || minus {
            let d = self.loaded.scene.settings.max_depth;
            self.set_depth(if plus { d + 1 } else { d.saturating_sub(1) });
            return;
        }
        if event.repeat {
            return;
        }
        let view = |v| Some(ViewMode::Fast(v));
        let new_view = match code {
            KeyCode::KeyV => Some(self.view.next()),
            KeyCode::Digit1 => view(View::Shaded),
            KeyCode::Digit2 => view(View::Normals),
            KeyCode::Digit3 => view(View::Depth),
            KeyCode::Digit4 => Some(ViewMode::Heatmap),
            _ => None,
        };
        if let Some(v) = new_view {
            if v != self.view {
                self.view = v;
                self.scheduler.invalidate();
                self.scheduler.forget_cost();
                self.moved = true;
                eprintln!("view {}", v.name());
            }
            return;
        }
        match code {
            KeyCode::Escape => event_loop.exit(),
            KeyCode::KeyH | KeyCode::F1 => {
                self.help_overlay = !self.help_overlay;
                if self.help_overlay {
                    print!("{HELP}");
                }
                self.present(self.full_size());
            }
            KeyCode::KeyO => {
                self.status_overlay = !self.status_overlay;
                self.present(self.full_size());
            }
            KeyCode::KeyC => print!("{}", controls::camera_toml(&self.camera)),
            KeyCode::KeyP => self.screenshot(),
            KeyCode::KeyR => self.reload("R pressed"),
            KeyCode::KeyB => self.next_accel(),
            KeyCode::Home => {
                self.camera = self.loaded.file_camera.clone();
                self.moved = true;
            }
            _ => {}
        }
    }

    fn cursor_moved(&mut self, to: PhysicalPosition<f64>) {
        let (dx, dy) = (to.x - self.input.cursor.x, to.y - self.input.cursor.y);
        self.input.cursor = to;
        if let Some((start, dragging)) = &mut self.input.left {
            if !*dragging && ((to.x - start.x).hypot(to.y - start.y) > CLICK_SLOP) {
                *dragging = true;
                // The motion so far counts too.
                let (dx, dy) = (to.x - start.x, to.y - start.y);
                let width = self.full_size().0;
                self.camera = controls::orbit_drag(&self.camera, dx as f32, dy as f32, width);
                self.moved = true;
            } else if *dragging {
                let width = self.full_size().0;
                self.camera = controls::orbit_drag(&self.camera, dx as f32, dy as f32, width);
                self.moved = true;
            }
        } else if self.input.right {
            let h = self.full_size().1;
            self.camera = controls::pan(&self.camera, dx as f32, dy as f32, h);
            self.moved = true;
        }
    }

    fn mouse_button(&mut self, button: MouseButton, state: ElementState) {
        let pressed = state == ElementState::Pressed;
        match button {
            MouseButton::Left if pressed => self.input.left = Some((self.input.cursor, false)),
            MouseButton::Left => {
                if let Some((start, false)) = self.input.left.take() {
                    self.explain_click(start);
                }
            }
            MouseButton::Right => self.input.right = pressed,
            _ => {}
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gpu.is_some() {
            return;
        }
        if let Err(f) = self.open_window(event_loop) {
            self.failure = Some(f);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::RedrawRequested => self.redraw(),
            WindowEvent::Resized(_) => self.moved = true,
            WindowEvent::Focused(false) => {
                // Keys released while unfocused never arrive: stop flying and dragging.
                self.input.keys = FlyKeys::default();
                self.input.left = None;
                self.input.right = false;
            }
            WindowEvent::ModifiersChanged(m) => self.input.shift = m.state().shift_key(),
            WindowEvent::KeyboardInput { event, .. } => self.key(event_loop, &event),
            WindowEvent::CursorMoved { position, .. } => self.cursor_moved(position),
            WindowEvent::MouseInput { state, button, .. } => self.mouse_button(button, state),
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                if steps != 0.0 {
                    self.camera = controls::zoom(&self.camera, steps);
                    self.moved = true;
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        if now >= self.next_poll {
            self.next_poll = now + POLL_INTERVAL;
            self.poll_file();
        }
        self.update_title(now);
        let Some(gpu) = &self.gpu else { return };
        let full = self.full_size();
        let moving = self.moved || self.input.keys.any();
        let settle_end = self.last_change + SETTLE;
        if !moving && now < settle_end && self.scheduler.waiting(true, full) {
            // A pause in a drag: keep the reduced frame, look again when settled.
            event_loop.set_control_flow(ControlFlow::WaitUntil(settle_end));
        } else if moving || !self.scheduler.converged(full, self.target_samples()) {
            gpu.window.request_redraw();
            event_loop.set_control_flow(ControlFlow::Poll);
        } else {
            // Idle: wake for the next file check and title refresh only.
            let wake = self.next_poll.min(self.stats.since + STATS_INTERVAL);
            event_loop.set_control_flow(ControlFlow::WaitUntil(wake.max(now)));
        }
    }
}

/// Loads and builds the scene file, with the viewer's overrides.
fn load_scene(
    path: &Path,
    max_depth: Option<u32>,
    accel: Option<AccelKind>,
) -> Result<Loaded, Failure> {
    let stamp = stamp(path);
    let mut desc = load(Some(path))?;
    let file_camera = desc.camera.clone();
    let file_samples = desc.render.samples;
    desc.render.max_depth = max_depth.unwrap_or(desc.render.max_depth);
    desc.render.accel = accel.unwrap_or(desc.render.accel);
    let scene =
        Scene::build(desc).map_err(|e| input_error(anyhow::anyhow!("{}: {e}", path.display())))?;
    let scene = Arc::new(scene);
    Ok(Loaded {
        file_camera,
        file_samples,
        fast: FastRenderer::new(scene.clone()),
        scene,
        stamp,
    })
}

/// Writes `0x00RRGGBB` pixels as an 8-bit PNG, atomically.
fn save_png(path: &Path, pixels: &[u32], (w, h): (u32, u32)) -> Result<(), String> {
    let img = image::RgbImage::from_raw(w, h, to_rgb8(pixels)).ok_or("wrong pixel count")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    write_atomically(path, bytes.get_ref()).map_err(|e| e.to_string())
}
