//! `whitted view` in a real window: under Xvfb, driven by xdotool (real X input events),
//! observed through the viewer's hidden `--test-dir` hook, which writes what the window
//! shows at each still view and prints `view-test:` lines. The window test skips (passes
//! with a note) where Xvfb or xdotool is not on PATH; `.ci/run` installs both.
//!
//! Checked: the window opens and draws a non-blank frame that matches `render` of the same
//! view (at one sample, within the sRGB table's rounding); the refined frame matches a
//! supersampled render; a drag orbits (distance to `look_at` kept), W flies forward (eye and
//! `look_at` together); C prints the camera that the frame was drawn from; a click prints
//! the pixel's ray tree whose total is the rendered pixel; editing the file reloads it, and a
//! broken edit keeps the old scene; P writes the full-quality render of the current view;
//! Esc closes with status 0. Without a display the viewer exits 2 with a message.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};
use whitted::prelude::*;

const BIN: &str = env!("CARGO_BIN_EXE_whitted");
/// The window: small, so debug-build frames are quick.
const W: u32 = 96;
const H: u32 = 54;
/// Samples the viewer refines to (`--samples`) and the scene's own (for screenshots).
const REFINE: u32 = 4;
/// Generous: a debug build on two busy cores.
const WAIT: Duration = Duration::from_secs(90);

fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

fn lecture() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/lecture.toml"))
        .expect("scenes/lecture.toml")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-viewer-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills and reaps a child on drop (a failed assertion must not leave Xvfb running).
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts Xvfb on a free display it picks itself (`-displayfd`); its number.
fn start_xvfb() -> (Reaped, String) {
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "320x240x24",
            "-nolisten",
            "tcp",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let mut out = child.stdout.take().unwrap();
    let mut number = String::new();
    let mut byte = [0u8; 1];
    while out.read(&mut byte).unwrap_or(0) == 1 && byte[0] != b'\n' {
        number.push(byte[0] as char);
    }
    assert!(!number.is_empty(), "Xvfb printed no display number");
    (Reaped(child), format!(":{}", number.trim()))
}

/// The viewer's standard output, line by line, with everything seen kept for messages.
struct Lines {
    rx: Receiver<String>,
    seen: Vec<String>,
}

impl Lines {
    /// The next line starting with `prefix` (earlier lines are skipped).
    fn wait(&mut self, prefix: &str) -> String {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.starts_with(prefix) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "no `{prefix}` line in time; stdout so far:\n{}",
                        self.seen.join("\n")
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!(
                        "viewer exited before `{prefix}`; stdout:\n{}",
                        self.seen.join("\n")
                    )
                }
            }
        }
    }
}

impl Lines {
    /// Presses C and reads the `[camera]` block it prints.
    fn camera_now(&mut self, display: &str, base: &CameraDesc) -> CameraDesc {
        xdotool(display, &["key", "c"]);
        self.wait("[camera]");
        let position = vec3(self.wait("position = ").trim_start_matches("position = "));
        let look_at = vec3(self.wait("look_at = ").trim_start_matches("look_at = "));
        CameraDesc {
            position,
            look_at,
            ..base.clone()
        }
    }

    /// The `first` and `converged` lines of the still view drawn from `camera`, seen
    /// already or still to come.
    fn converged_at(&mut self, camera: &CameraDesc) -> (String, String) {
        let matches = |l: &String| {
            l.starts_with("view-test: converged")
                && camera_of(l, camera).position == camera.position
                && camera_of(l, camera).look_at == camera.look_at
        };
        let at = match self.seen.iter().rposition(matches) {
            Some(i) => i,
            None => loop {
                self.wait("view-test: converged");
                if matches(self.seen.last().unwrap()) {
                    break self.seen.len() - 1;
                }
            },
        };
        let converged = self.seen[at].clone();
        let episode = converged.split_whitespace().nth(2).unwrap().to_string();
        let prefix = format!("view-test: first {episode} ");
        let first = self.seen[..at]
            .iter()
            .rev()
            .find(|l| l.starts_with(&prefix))
            .cloned()
            .unwrap_or_else(|| panic!("no first frame before `{converged}`"));
        (first, converged)
    }
}

/// `key=value` from a `view-test:` line.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|t| t.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
        .unwrap_or_else(|| panic!("no {key}= in `{line}`"))
}

fn vec3(s: &str) -> Vec3 {
    let v: Vec<f32> = s
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    Vec3::new(v[0], v[1], v[2])
}

fn xdotool(display: &str, args: &[&str]) {
    let status = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .status()
        .expect("xdotool runs");
    assert!(status.success(), "xdotool {args:?} failed");
}

fn load_png(path: &str) -> image::RgbImage {
    image::open(path).expect("dumped frame reads").to_rgb8()
}

/// The library's own render of `scene` with `camera` at the window's size.
fn offline(scene: &Path, camera: &CameraDesc, samples: u32) -> Vec<u8> {
    let mut desc = load_scene_file(scene).expect("scene loads");
    desc.camera = camera.clone();
    desc.render.width = W;
    desc.render.height = H;
    desc.render.samples = samples;
    let scene = Scene::build(desc).expect("scene builds");
    render(&scene, &RenderOptions::default()).image.to_srgb8()
}

/// Fraction of pixels whose channels all lie within `levels` of the reference, and the
/// mean absolute difference per channel.
fn agreement(shown: &image::RgbImage, reference: &[u8], levels: i32) -> (f64, f64) {
    assert_eq!((shown.width(), shown.height()), (W, H));
    let a = shown.as_raw();
    let mut close = 0;
    let mut total = 0i64;
    for (p, q) in a.chunks(3).zip(reference.chunks(3)) {
        let d: Vec<i32> = p
            .iter()
            .zip(q)
            .map(|(&x, &y)| x as i32 - y as i32)
            .collect();
        total += d.iter().map(|v| v.abs() as i64).sum::<i64>();
        if d.iter().all(|v| v.abs() <= levels) {
            close += 1;
        }
    }
    let n = (W * H) as f64;
    (close as f64 / n, total as f64 / (3.0 * n))
}

/// The viewer's refined frame computed independently, with the scalar integrator: the
/// mean of `samples` rays per pixel at the viewer's documented offsets (the centre, then
/// Halton (2, 3) points k = 1, 2, …), sRGB-encoded.
fn accumulated(scene: &Path, camera: &CameraDesc, samples: u32) -> Vec<u8> {
    fn halton(mut i: u32, base: u32) -> f32 {
        let (mut f, mut r) = (1.0f64, 0.0f64);
        while i > 0 {
            f /= base as f64;
            r += f * (i % base) as f64;
            i /= base;
        }
        r as f32
    }
    let mut desc = load_scene_file(scene).expect("scene loads");
    desc.camera = camera.clone();
    desc.render.width = W;
    desc.render.height = H;
    let scene = Scene::build(desc).expect("scene builds");
    let integrator = whitted::render::Whitted::new(&scene);
    let mut image = Image::new(W, H);
    let mut stats = whitted::render::RayStats::default();
    for y in 0..H {
        for x in 0..W {
            let mut sum = Color::ZERO;
            for k in 0..samples {
                let (sx, sy) = if k == 0 {
                    (0.5, 0.5)
                } else {
                    (halton(k, 2), halton(k, 3))
                };
                let ray = scene.camera.ray(x, y, sx, sy);
                sum += integrator.trace(&ray, 0, &Default::default(), &mut stats);
            }
            image.set(x, y, sum / samples as f32);
        }
    }
    image.to_srgb8()
}

fn camera_of(line: &str, base: &CameraDesc) -> CameraDesc {
    CameraDesc {
        position: vec3(field(line, "position")),
        look_at: vec3(field(line, "look_at")),
        ..base.clone()
    }
}

#[test]
fn viewer_opens_draws_the_render_reacts_to_input_and_closes() {
    let (Some(_), Some(_)) = (on_path("Xvfb"), on_path("xdotool")) else {
        println!("note: Xvfb or xdotool is not on PATH; skipping the window test");
        return;
    };
    let (_xvfb, display) = start_xvfb();
    let dir = temp_dir("window");
    let scene = dir.join("scene.toml");
    let text = lecture();
    std::fs::write(&scene, &text).unwrap();
    let file_camera = load_scene_file(&scene).unwrap().camera;

    let mut child = Command::new(BIN)
        .arg("view")
        .arg(&scene)
        .args([
            "--size",
            &format!("{W}x{H}"),
            "--samples",
            &REFINE.to_string(),
        ])
        .arg("--test-dir")
        .arg(&dir)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("whitted view starts");
    let stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let child = Reaped(child);
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let err_log = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let mut out = Lines {
        rx,
        seen: Vec::new(),
    };

    let ready = out.wait("view-test: ready");
    let window = field(&ready, "window").to_string();
    assert_eq!(field(&ready, "size"), format!("{W}x{H}"));

    // 1. The first frame is `render` at one sample; the refined one a supersampled render.
    let first = out.wait("view-test: first 0");
    let shown = load_png(field(&first, "file"));
    let mut colours: Vec<_> = shown.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 50,
        "a blank frame: {} colours",
        colours.len()
    );
    let (close, mean) = agreement(&shown, &offline(&scene, &file_camera, 1), 2);
    assert!(
        close > 0.995 && mean < 0.5,
        "first frame vs render: {close} within 2, mean {mean}"
    );
    let converged = out.wait("view-test: converged 0");
    assert_eq!(field(&converged, "samples"), REFINE.to_string());
    let shown = load_png(field(&converged, "file"));
    let (close, _) = agreement(&shown, &accumulated(&scene, &file_camera, REFINE), 2);
    assert!(
        close > 0.99,
        "refined frame vs the scalar path: {close} within 2 levels"
    );
    let cam0 = camera_of(&converged, &file_camera);
    assert!((cam0.position - file_camera.position).length() < 1e-6);

    // 2. A left drag orbits around look_at. (The viewer may converge between two xdotool
    // calls, so still views are matched by camera, not counted.)
    xdotool(&display, &["mousemove", "--window", &window, "30", "27"]);
    xdotool(&display, &["mousedown", "1"]);
    for x in [36, 44, 52, 60] {
        xdotool(
            &display,
            &["mousemove", "--window", &window, &x.to_string(), "27"],
        );
    }
    xdotool(&display, &["mouseup", "1"]);
    xdotool(&display, &["windowfocus", "--sync", &window]);
    // 4 (first here). C prints the camera as a [camera] block: the camera after all input
    // sent before it, which the next still view must have been drawn from.
    let cam1 = out.camera_now(&display, &file_camera);
    let (_, converged) = out.converged_at(&cam1);
    assert_eq!(field(&converged, "samples"), REFINE.to_string());
    assert!((cam1.look_at - cam0.look_at).length() < 1e-5);
    let (d0, d1) = (
        (cam0.position - cam0.look_at).length(),
        (cam1.position - cam1.look_at).length(),
    );
    assert!(
        (d0 - d1).abs() < 1e-3 * d0,
        "orbit keeps the distance: {d0} → {d1}"
    );
    // 30 pixels of a window 96 wide, 180° for the width: a 56.25° turn about `up`, a
    // chord of 2·h·sin(28.125°) with h the eye's distance from the `up` axis through
    // look_at.
    let chord = (cam1.position - cam0.position).length();
    let off = cam0.position - cam0.look_at;
    let h = (off - cam0.up * off.dot(cam0.up)).length();
    let expected = 2.0 * h * 28.125f32.to_radians().sin();
    assert!(
        (chord / expected - 1.0).abs() < 0.01,
        "the drag turned the eye by 56.25°: chord {chord}, expected {expected}"
    );

    // 3. W flies forward: eye and look_at move together, along the view direction.
    xdotool(&display, &["keydown", "w"]);
    std::thread::sleep(Duration::from_millis(400));
    xdotool(&display, &["keyup", "w"]);
    let cam2 = out.camera_now(&display, &file_camera);
    let (first, _) = out.converged_at(&cam2);
    let step = cam2.position - cam1.position;
    assert!(step.length() > 1e-3, "W moved the camera");
    assert!((cam2.look_at - cam1.look_at - step).length() < 1e-4);
    let forward = (cam1.look_at - cam1.position).normalize();
    assert!(
        step.normalize().dot(forward) > 0.999,
        "{step:?} is not forward"
    );
    // That view is `render`'s too.
    let (close, _) = agreement(
        &load_png(field(&first, "file")),
        &offline(&scene, &cam2, 1),
        2,
    );
    assert!(close > 0.995, "moved frame vs render: {close}");

    // 5. A click prints the pixel's ray tree; its total is the rendered pixel.
    xdotool(
        &display,
        &["mousemove", "--window", &window, "48", "40", "click", "1"],
    );
    let tree = out.wait("pixel (48, 40) of 96x54");
    let total = tree.rsplit_once(": ").unwrap().1;
    let total = vec3(total.trim_matches(|c| c == '(' || c == ')'));
    let mut desc = load_scene_file(&scene).unwrap();
    desc.camera = cam2.clone();
    desc.render.width = W;
    desc.render.height = H;
    desc.render.samples = 1;
    let pixel = render(&Scene::build(desc).unwrap(), &RenderOptions::default())
        .image
        .get(48, 40);
    assert!(
        (total - pixel).abs().max_element() < 1e-3,
        "{total:?} vs {pixel:?}"
    );
    let next = out.wait("");
    assert!(next.contains("primary"), "the tree's root: {next}");

    // 6. A broken edit is reported and the scene kept; a good edit reloads.
    std::thread::sleep(Duration::from_millis(1100)); // a new mtime even on coarse clocks
    std::fs::write(&scene, text.replace("[render]", "[render]\nwidht = 3")).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let red = text.replace(
        "background = [0.53, 0.81, 0.92]",
        "background = [1.0, 0.0, 0.0]",
    );
    assert_ne!(red, text);
    std::fs::write(&scene, &red).unwrap();
    // Nothing else moves now: the next still view is the reloaded scene's.
    let converged = out.wait("view-test: converged");
    let cam3 = camera_of(&converged, &file_camera);
    assert_eq!(
        cam3, cam2,
        "a reload keeps the user's camera when the file's did not change"
    );
    let shown = load_png(field(&converged, "file"));
    let (close, _) = agreement(&shown, &accumulated(&scene, &cam3, REFINE), 2);
    assert!(close > 0.99, "reloaded scene vs the scalar path: {close}");
    assert_eq!(shown.get_pixel(0, 0).0, [255, 0, 0], "the new background");

    // 7. P writes the full-quality render of the current view: `render` exactly.
    xdotool(&display, &["key", "p"]);
    let wrote = out.wait("wrote ");
    let path = wrote.split_whitespace().nth(1).unwrap();
    let saved = load_png(path);
    let desc = load_scene_file(&scene).unwrap();
    // (Within one level: the viewer's copy of the scene keeps the file camera's ray-spawn
    // scale, a fresh build takes the moved camera's.)
    let (close, _) = agreement(&saved, &offline(&scene, &cam3, desc.render.samples), 1);
    assert!(close > 0.998, "the screenshot is the render: {close}");

    // 8. Esc closes with status 0.
    xdotool(&display, &["key", "Escape"]);
    let mut child = child;
    let deadline = Instant::now() + WAIT;
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "the viewer did not close");
        std::thread::sleep(Duration::from_millis(50));
    };
    let log = err_log.join().unwrap();
    assert!(status.success(), "exit {status:?}; stderr:\n{log}");
    assert!(
        log.contains("unknown key `widht`"),
        "the broken edit was reported:\n{log}"
    );
    assert!(log.contains("still showing the previous scene"), "{log}");
    assert!(log.contains("reloaded"), "{log}");
    assert!(!log.contains("panicked"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(target_os = "linux")]
#[test]
fn viewer_without_a_display_exits_2_with_a_message() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let out = Command::new(BIN)
        .arg("view")
        .arg(&scene)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no display"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn viewer_with_a_broken_scene_exits_2_naming_the_place() {
    let dir = temp_dir("broken");
    let scene = dir.join("broken.toml");
    std::fs::write(&scene, "[render]\nwidth = -3\n").unwrap();
    let out = Command::new(BIN).arg("view").arg(&scene).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("broken.toml:2:"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
