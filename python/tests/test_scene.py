"""Scenes as data: TOML text, dicts, and reading and changing the camera, settings,
materials and objects."""

import copy

import numpy as np
import pytest

import whitted
from conftest import LECTURE

SMALL = dict(width=48, height=27, samples=1)


def lecture_dict():
    return {
        "render": {"width": 1920, "height": 1080, "samples": 4, "max_depth": 8,
                   "background": [0.53, 0.81, 0.92], "ambient": [1.0, 1.0, 1.0]},
        "camera": {"position": [0.0, 2.2, -7.5], "look_at": [0.0, 0.9, 0.0],
                   "up": [0.0, 1.0, 0.0], "fov": 35.983},
        "materials": {
            "floor": {"pattern": {"type": "checker",
                                  "colors": [[0.9, 0.9, 0.9], [0.15, 0.15, 0.15]], "size": 1.0},
                      "ambient": 0.1, "diffuse": 0.9, "specular": 0.0},
            "mirror": {"color": [0.8, 0.8, 0.8], "ambient": 0.1, "diffuse": 0.2,
                       "specular": 0.8, "shininess": 120, "reflection": 0.8},
            "glass": {"color": [1.0, 1.0, 1.0], "ambient": 0.01, "diffuse": 0.01,
                      "specular": 0.5, "shininess": 60, "transmission": 0.9, "ior": 1.5},
            "red": {"color": [0.8, 0.1, 0.1], "ambient": 0.1, "diffuse": 0.9, "specular": 0.0},
            "blue": {"color": [0.1, 0.2, 0.9], "ambient": 0.1, "diffuse": 0.8,
                     "specular": 0.6, "shininess": 40},
        },
        "lights": [
            {"type": "point", "position": [5.0, 8.0, -4.0], "color": [0.7, 0.7, 0.7]},
            {"type": "point", "position": [-6.0, 7.0, 5.0], "color": [0.5, 0.5, 0.5]},
        ],
        "objects": [
            {"type": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0],
             "material": "floor"},
            {"type": "sphere", "center": [1.2, 1.0, 1.5], "radius": 1.0, "material": "mirror"},
            {"type": "sphere", "center": np.array([-0.6, 0.75, -1.0]), "radius": 0.75,
             "material": "glass", "name": "ball"},
            {"type": "box", "min": (-0.6, 0.0, -0.6), "max": (0.6, 1.2, 0.6),
             "transform": [{"rotate": [0.0, -25.0, 0.0]}, {"translate": [3.2, 0.0, -0.3]}],
             "material": "red"},
            {"type": "cylinder", "base": [-2.6, 0.0, 0.8], "top": [-2.6, 1.8, 0.8],
             "radius": 0.45, "capped": True, "material": "blue"},
        ],
    }


def test_dict_toml_and_file_give_the_same_image():
    from_file = whitted.Scene.load(LECTURE).render(**SMALL).array
    from_text = whitted.Scene.from_toml(LECTURE.read_text()).render(**SMALL).array
    from_dict = whitted.Scene.from_dict(lecture_dict()).render(**SMALL).array
    assert np.array_equal(from_file, from_text)
    assert np.array_equal(from_file, from_dict)


def test_reading_the_lecture_scene():
    scene = whitted.Scene.load(LECTURE)
    assert scene.path == str(LECTURE)
    s = scene.settings
    assert (s.width, s.height, s.samples, s.max_depth) == (1920, 1080, 4, 8)
    assert s.background == pytest.approx((0.53, 0.81, 0.92))
    assert s.accel == "bvh"
    c = scene.camera
    assert c.position == pytest.approx((0.0, 2.2, -7.5))
    assert c.fov == pytest.approx(35.983)
    assert list(scene.materials) == ["floor", "mirror", "glass", "red", "blue"]
    assert len(scene.materials) == 5 and "glass" in scene.materials
    glass = scene.materials["glass"]
    assert (glass.name, glass.index) == ("glass", 2)
    assert (glass.transmission, glass.ior) == pytest.approx((0.9, 1.5))
    assert scene.materials["floor"].color is None  # a checker pattern
    assert scene.materials["red"].color == pytest.approx((0.8, 0.1, 0.1))
    assert [o.type for o in scene.objects] == ["plane", "sphere", "sphere", "box", "cylinder"]
    assert [o.material for o in scene.objects] == ["floor", "mirror", "glass", "red", "blue"]
    assert scene.objects[3].transform is not None and scene.objects[0].transform is None
    assert scene.objects[-1].type == "cylinder"
    assert scene.light_count == 2
    assert "5 objects" in repr(scene)
    with pytest.raises(KeyError, match="chrome"):
        scene.materials["chrome"]
    with pytest.raises(IndexError):
        scene.objects[5]


def test_changing_the_glass_changes_its_pixels_only():
    scene = whitted.Scene.from_dict(lecture_dict())
    before = scene.render(**SMALL).array.copy()
    scene.materials["glass"].ior = 1.0
    assert scene.materials["glass"].ior == 1.0
    after = scene.render(**SMALL).array
    changed = np.any(before != after, axis=2)
    assert changed.any()
    ids = scene.aov("object-id", **SMALL)[..., 0]
    ball = scene.objects["ball"].index
    # Through the glass and in the mirror's reflection of it: but never the open sky.
    assert changed[ids == ball].mean() > 0.5
    assert not changed[ids == -1].any()


def test_objects_by_name_and_transforms():
    scene = whitted.Scene.from_dict(lecture_dict())
    ball = scene.objects["ball"]
    assert ball.index == 2 and "ball" in scene.objects
    ball.material = "mirror"
    assert ball.material == "mirror"
    ball.material = 3
    assert ball.material == "red"
    ball.name = "globe"
    assert scene.objects[2].name == "globe"
    with pytest.raises(KeyError, match="globe"):
        scene.objects["ball"]
    # Move the cylinder out of the picture: its pixels go.
    cyl = scene.objects[4]
    ids = scene.aov("object-id", **SMALL)[..., 0]
    assert (ids == 4).any()
    cyl.transform = np.array([[1, 0, 0, 0], [0, 1, 0, -100], [0, 0, 1, 0], [0, 0, 0, 1]])
    assert cyl.transform[1][3] == -100
    assert not (scene.aov("object-id", **SMALL)[..., 0] == 4).any()
    cyl.transform = None
    assert (scene.aov("object-id", **SMALL)[..., 0] == 4).any()
    with pytest.raises(ValueError, match="invertible"):
        cyl.transform = np.zeros((4, 4)) + np.diag([0, 0, 0, 1])


def test_settings_and_camera_changes():
    scene = whitted.Scene.load(LECTURE)
    scene.settings.width, scene.settings.height = 40, 30
    scene.settings.samples = 1
    assert scene.render().array.shape == (30, 40, 3)
    scene.settings.samples = "adaptive"
    assert scene.settings.samples == "adaptive"
    scene.settings.samples = 2
    assert scene.settings.samples == 2
    a = scene.render().array
    scene.camera.position = (0.0, 2.2, -9.0)
    assert not np.array_equal(a, scene.render().array)
    scene.settings.background = [0, 0, 0]
    scene.settings.accel = "bvh2"
    assert scene.settings.accel == "bvh2"
    for bad in [
        lambda: setattr(scene.settings, "width", 0),
        lambda: setattr(scene.settings, "samples", "many"),
        lambda: setattr(scene.settings, "accel", "kdtree"),
        lambda: setattr(scene.camera, "fov", 180),
        lambda: setattr(scene.camera, "position", (0, 0)),
        lambda: setattr(scene.camera, "position", (0, float("nan"), 0)),
        lambda: setattr(scene.materials["glass"], "ior", 0),
        lambda: setattr(scene.materials["glass"], "reflection", 1.5),
        lambda: setattr(scene.materials["glass"], "diffuse", -1),
    ]:
        with pytest.raises(ValueError):
            bad()
    with pytest.raises(ValueError):
        scene.render(width=0)


def test_copies_are_independent():
    scene = whitted.Scene.load(LECTURE)
    other = scene.copy()
    other.materials["glass"].ior = 1.2
    assert scene.materials["glass"].ior == pytest.approx(1.5)
    deep = copy.deepcopy(scene)
    deep.settings.width = 10
    assert scene.settings.width == 1920


def test_the_default_scene():
    scene = whitted.Scene.from_toml(whitted.default_scene_toml())
    assert len(scene.objects) > 0
    assert scene.render(width=16, height=12, samples=1).array.shape == (12, 16, 3)
