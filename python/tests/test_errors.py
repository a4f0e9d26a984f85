"""Every error class the CLI reports becomes a `whitted.SceneError` with the CLI's
location, message and suggestion (the cases of tests/cli.rs)."""

import pytest

import whitted

GOOD = """
[render]
width = 8
height = 6

[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]

[[lights]]
type = "point"
position = [-3, 3, -3]

[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
"""

CASES = [
    ("unknown key", "radius = 1", "radius = 1\nradus = 2"),
    ("wrong type", "radius = 1", 'radius = "big"'),
    ("missing key", "radius = 1", ""),
    ("non-finite", "radius = 1", "radius = nan"),
    ("negative radius", "radius = 1", "radius = -2"),
    ("bad ior", "radius = 1", "radius = 1\nmaterial = { ior = 0 }"),
    (
        "zero normal",
        'type = "sphere"\ncenter = [0, 0, 0]\nradius = 1',
        'type = "plane"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]',
    ),
    ("degenerate camera", "look_at = [0, 0, 0]", "look_at = [0, 0, -5]"),
    ("zero size", "width = 8", "width = 0"),
    ("zero samples", "width = 8", "width = 8\nsamples = 0"),
    ("too large", "width = 8\nheight = 6", "width = 1000000\nheight = 1000000"),
    ("unknown material", "radius = 1", 'radius = 1\nmaterial = "chrome"'),
    ("syntax", "[camera]", "[camera"),
]


@pytest.mark.parametrize("what,old,new", CASES, ids=[c[0] for c in CASES])
def test_cli_error_classes_are_scene_errors(cli, tmp_path, what, old, new):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.load(path)
    e = caught.value
    assert e.file == str(path)
    assert isinstance(e.line, int) and e.line >= 1, what
    assert isinstance(e.column, int) and e.column >= 1, what
    assert e.message and e.message in str(e)
    assert str(e).startswith(f"{path}:{e.line}:{e.column}: {e.message}")
    # The CLI prints the same text, after "error: ".
    done = cli("render", "scene.toml", "-o", "out.png", cwd=tmp_path)
    assert done.returncode == 2
    cli_text = done.stderr.split("error: ", 1)[1].rstrip("\n")
    assert cli_text == str(e).replace(str(path), "scene.toml")
    # The same text parsed from a string: the same place.
    with pytest.raises(whitted.SceneError) as again:
        whitted.Scene.from_toml(text, path="scene.toml")
    assert (again.value.line, again.value.column) == (e.line, e.column)
    assert again.value.file == "scene.toml"
    assert str(again.value) == cli_text


def test_suggestions_are_the_clis():
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.from_toml(GOOD.replace("radius = 1", "radius = 1\nradus = 2"))
    e = caught.value
    assert (e.file, e.line, e.column) == ("<string>", 18, 1)
    assert e.message == "unknown key `radus` in sphere object"
    assert e.suggestion == "did you mean `radius`?"
    assert str(e).endswith("  = help: did you mean `radius`?")
    assert "18 | radus = 2" in str(e)
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.from_toml(GOOD.replace("radius = 1", 'radius = 1\nmaterial = "chrome"'))
    assert caught.value.suggestion == "define it in a [materials.NAME] table"


def test_an_unreadable_file_has_no_line(cli, tmp_path):
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.load(tmp_path / "nowhere.toml")
    e = caught.value
    assert e.line is None and e.column is None
    assert e.message.startswith("cannot read scene file")
    done = cli("render", tmp_path / "nowhere.toml", "-o", tmp_path / "x.png")
    assert done.returncode == 2
    assert done.stderr.split("error: ", 1)[1].rstrip("\n") == str(e)


def test_a_bad_model_file_is_located(cli, tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.load(path)
    e = caught.value
    assert (e.file, e.line, e.column) == (str(path), 4, None)
    assert str(e).startswith(f"{path}:4: ")
    done = cli("render", path, "-o", tmp_path / "x.png")
    assert done.returncode == 2
    assert done.stderr.split("error: ", 1)[1].rstrip("\n") == str(e)


def test_a_scene_that_does_not_build(cli, tmp_path):
    scene = whitted.Scene.from_toml(GOOD, path="scene.toml")
    scene.camera.look_at = scene.camera.position
    with pytest.raises(whitted.SceneError) as caught:
        scene.render()
    e = caught.value
    assert e.file == "scene.toml" and e.line is None
    assert e.message == "camera position and look_at are the same point"
    assert str(e) == "scene.toml: camera position and look_at are the same point"
    with pytest.raises(whitted.SceneError):
        scene.validate()


def test_dict_errors_point_at_the_key():
    bad = {
        "camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},
        "objects": [{"type": "sphere", "center": [0, 0, 0], "radus": 1}],
    }
    with pytest.raises(whitted.SceneError) as caught:
        whitted.Scene.from_dict(bad)
    e = caught.value
    assert e.file == "<dict>" and e.line is not None
    assert "`radus`" in e.message and e.suggestion.startswith("did you mean `radius`?")
    assert "radus = 1" in str(e)
    with pytest.raises(TypeError, match="None"):
        whitted.Scene.from_dict({"camera": {"position": None}})


def test_scene_error_is_an_exception():
    assert issubclass(whitted.SceneError, Exception)
    assert whitted.SceneError.__doc__
