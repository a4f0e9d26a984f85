//! Animated scenes: a sequence builds its scene once, each frame matches the still scene
//! with the frame's placements, and `motion_blur` moves objects and the camera by their
//! keys within a shutter centred on the frame.

use std::path::Path;
use whitted::prelude::*;
use whitted::scene::animation::Sequence;

/// A floor, a ball (no transform of its own), a turned cube and a cylinder under one
/// light; `animation` is appended.
fn scene(animation: &str, samples: u32) -> SceneDesc {
    let text = format!(
        r#"
[render]
width = 48
height = 27
samples = {samples}
max_depth = 3

[camera]
position = [0, 2, -6]
look_at = [0, 0.8, 0]
fov = 40

[[lights]]
type = "point"
position = [3, 6, -4]

[materials.floor]
pattern = {{ type = "checker", colors = [[0.9, 0.9, 0.9], [0.2, 0.2, 0.2]], size = 1.0 }}
[materials.red]
color = [0.8, 0.1, 0.1]
specular = 0.5
[materials.mirror]
color = [0.8, 0.8, 0.8]
reflection = 0.6

[[objects]]
type = "plane"
name = "floor"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"

[[objects]]
type = "sphere"
name = "ball"
center = [-1, 0.6, 0]
radius = 0.6
material = "mirror"

[[objects]]
type = "box"
name = "cube"
min = [-0.4, 0, -0.4]
max = [0.4, 0.8, 0.4]
transform = [{{ rotate = [0, 30, 0] }}, {{ translate = [1.2, 0, 0.5] }}]
material = "red"

[[objects]]
type = "cylinder"
name = "post"
base = [0.2, 0, 1.5]
top = [0.2, 1.4, 1.5]
radius = 0.3
material = "red"

{animation}
"#
    );
    parse_scene(&text, Path::new("animated.toml")).unwrap()
}

const KEYS: &str = r#"
[animation]
frames = [1, 9]

[[animation.objects]]
name = "ball"
interpolation = "smooth"
keys = [
  { frame = 1, translate = [0, 0, 0] },
  { frame = 5, translate = [0.8, 0.5, 0] },
  { frame = 9, translate = [1.5, 0, -0.5] },
]

[[animation.objects]]
name = "cube"
keys = [
  { frame = 1, rotate = [0, 0, 0] },
  { frame = 9, rotate = [0, 120, 0], scale = 1.3 },
]
"#;

fn image(scene: &Scene) -> Image {
    let out = render(scene, &RenderOptions::default());
    assert!(out.complete);
    out.image
}

/// Pixels further apart than 1e-3 in any channel.
fn differing(a: &Image, b: &Image) -> usize {
    assert_eq!((a.width, a.height), (b.width, b.height));
    a.pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| (**p - **q).abs().max_element() > 1e-3)
        .count()
}

#[test]
fn a_sequence_builds_once_and_each_frame_is_the_still_scene_placed_for_it() {
    let desc = scene(KEYS, 1);
    let animation = desc.animation.clone().unwrap();
    let mut seq = Sequence::new(desc.clone());
    let mut previous: Option<Image> = None;
    for frame in [1, 3, 5, 9, 12] {
        let animated = image(seq.scene(frame).unwrap());
        // The still scene with the frame's placements applied, built on its own.
        let mut still = animation.objects_at(&desc, frame).unwrap();
        still.camera = animation.camera_at(&desc.camera, frame);
        let expected = image(&Scene::build(still).unwrap());
        // The animated objects are moving items there (their rays go to object space
        // by the frame's placement), and the scene's offset scale follows the whole
        // sequence's boxes: rounding may move a silhouette's pixel, no more.
        let off = differing(&animated, &expected);
        assert!(off <= 3, "frame {frame}: {off} pixels differ");
        if let Some(p) = &previous
            && frame <= 9
        {
            assert!(differing(p, &animated) > 20, "frame {frame} did not move");
        }
        previous = Some(animated);
    }
    // Frame 12 is past the last key: the placements hold, so it is frame 9 again.
    let last = image(seq.scene(9).unwrap());
    assert_eq!(last.pixels, image(seq.scene(12).unwrap()).pixels);
    assert_eq!(seq.builds(), 1, "the scene was built again");
    // A frame does not depend on the frames rendered before it.
    let mut fresh = Sequence::new(desc);
    assert_eq!(image(fresh.scene(5).unwrap()).pixels, {
        let mut again = Sequence::new(scene(KEYS, 1));
        again.scene(1).unwrap();
        image(again.scene(5).unwrap()).pixels
    });
}

#[test]
fn an_animated_plane_is_built_each_frame() {
    let keys = r#"
[animation]
[[animation.objects]]
name = "floor"
keys = [{ frame = 0, translate = [0, 0, 0] }, { frame = 4, translate = [0, -0.5, 0] }]
"#;
    let desc = scene(keys, 1);
    let mut seq = Sequence::new(desc);
    let a = image(seq.scene(0).unwrap());
    let b = image(seq.scene(4).unwrap());
    assert!(differing(&a, &b) > 20, "the floor did not move");
    assert_eq!(seq.builds(), 2);
}

#[test]
fn keyed_motion_blur_is_the_keys_over_a_shutter_centred_on_the_frame() {
    // The ball slides linearly from x = 0 (frame 0) to x = 2 (frame 10). With the
    // default shutter [0, 1], frame 5 spans frames 4.5 to 5.5: the ball goes from
    // 0.9 to 1.1, as the same ball with `motion` keyframes over the shutter.
    let keys = r#"
[animation]
motion_blur = true
[[animation.objects]]
name = "ball"
keys = [{ frame = 0, translate = [0, 0, 0] }, { frame = 10, translate = [2, 0, 0] }]
"#;
    let blurred = image(Sequence::new(scene(keys, 16)).scene(5).unwrap());
    let mut still = scene("", 16);
    let i = still
        .objects
        .iter()
        .position(|o| o.name.as_deref() == Some("ball"));
    let ball = still.objects.remove(i.unwrap());
    still.moving.push(whitted::scene::MovingObjectDesc {
        object: ball,
        motion: whitted::math::Motion::keyframes(vec![
            key(0.0, Vec3::new(0.9, 0.0, 0.0)),
            key(1.0, Vec3::new(1.1, 0.0, 0.0)),
        ])
        .unwrap(),
    });
    let expected = image(&Scene::build(still).unwrap());
    let off = differing(&blurred, &expected);
    assert!(off <= 3, "{off} pixels differ");
    // And it is blurred: not the sharp frame.
    let sharp = image(
        Sequence::new(scene(&keys.replace("motion_blur = true", ""), 16))
            .scene(5)
            .unwrap(),
    );
    assert!(differing(&blurred, &sharp) > 10);
}

fn key(time: f32, translate: Vec3) -> whitted::math::Keyframe {
    whitted::math::Keyframe {
        time,
        translate,
        rotate: glam::Quat::IDENTITY,
        scale: Vec3::ONE,
    }
}

#[test]
fn keyed_motion_blur_moves_the_camera_from_shutter_open_to_close() {
    // Position and look-at keyed to slide together along x by 1 a frame: over the
    // shutter [0, 0.5] centred on frame 3 the camera goes from x = 2.75 to 3.25 without
    // turning.
    let keys = r#"
[animation]
motion_blur = true
[animation.camera]
keys = [
  { frame = 0, position = [0, 2, -6], look_at = [0, 0.8, 0] },
  { frame = 10, position = [10, 2, -6], look_at = [10, 0.8, 0] },
]
"#;
    let mut desc = scene(keys, 1);
    desc.optics.shutter = [0.0, 0.5];
    let seq = Sequence::new(desc.clone());
    let optics = seq.camera(3).unwrap().optics();
    let motion = optics.motion.expect("the camera moves within the frame");
    assert!(
        (motion - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-5,
        "{motion}"
    );
    let turn = optics
        .rotation
        .map_or(0.0, |q| q.angle_between(glam::Quat::IDENTITY));
    assert!(turn < 1e-3, "turned by {turn}");
    // Shutter open (fraction 0) sees the camera of frame 2.75.
    let cam = seq.camera(3).unwrap();
    let s = whitted::sampling::sampler::CameraSample {
        film: (0.5, 0.5),
        lens: (0.5, 0.5),
        time: 0.0,
    };
    let ray = cam.generate(24, 13, &s, true);
    assert!(
        (ray.origin - Vec3::new(2.75, 2.0, -6.0)).length() < 1e-5,
        "{}",
        ray.origin
    );
    // Without motion_blur the frame's camera is still.
    desc.animation.as_mut().unwrap().motion_blur = false;
    assert!(!Sequence::new(desc).camera(3).unwrap().is_moving());
}
