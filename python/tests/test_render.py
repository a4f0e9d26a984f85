"""Rendering from Python: the CLI's pixels bit for bit, the ray tree against the pixels,
AOVs against the render's counters, progress, the GIL and Ctrl-C."""

import os
import signal
import struct
import threading
import time

import numpy as np
import pytest

import whitted
from conftest import LECTURE, SCENES

# Small enough for a debug CLI, large enough for every object of the lecture scene.
W, H = 160, 90


def read_pfm(path):
    """A little-endian colour PFM as an (H, W, 3) float32 array, row 0 at the top."""
    data = path.read_bytes()
    magic, size, scale, pixels = data.split(b"\n", 3)
    assert magic == b"PF"
    w, h = map(int, size.split())
    assert float(scale) < 0, "little-endian PFM"
    a = np.frombuffer(pixels, dtype="<f4").reshape(h, w, 3)
    return a[::-1]


def test_render_is_the_clis_pfm_bit_for_bit(cli, tmp_path):
    out = tmp_path / "cli.pfm"
    done = cli("render", LECTURE, "--width", W, "--height", H, "-o", out)
    assert done.returncode == 0, done.stderr
    image = whitted.Scene.load(LECTURE).render(width=W, height=H)
    a = image.array
    assert a.dtype == np.float32 and a.shape == (H, W, 3)
    assert (image.width, image.height) == (W, H)
    cli_pixels = read_pfm(out)
    # Bit for bit, not approximately: compare the raw words.
    assert np.array_equal(a.view(np.uint32), cli_pixels.view(np.uint32))
    # And the file Image.save writes is the CLI's file, byte for byte.
    mine = tmp_path / "py.pfm"
    image.save(mine)
    assert mine.read_bytes() == out.read_bytes()
    # The scene has glass and mirror: the picture is not flat.
    assert a.max() > 0.5 and a.min() < 0.2


def test_summary_counts_match_the_cli(cli, tmp_path):
    out = tmp_path / "cli.png"
    done = cli("render", LECTURE, "--width", W, "--height", H, "-o", out)
    assert done.returncode == 0, done.stderr
    s = whitted.Scene.load(LECTURE).render(width=W, height=H).stats
    # "rays: 0.06M primary, ..." as the CLI rounds them.
    m = lambda n: f"{n / 1e6:.2f}M"
    line = (
        f"rays: {m(s['primary'])} primary, {m(s['shadow'])} shadow, "
        f"{m(s['reflected'])} reflected, {m(s['refracted'])} refracted ({m(s['total'])} total)"
    )
    assert line in done.stderr, done.stderr
    assert s["primary"] == W * H * 4
    assert s["total"] == s["primary"] + s["shadow"] + s["reflected"] + s["refracted"]


def test_explain_totals_are_the_pixels():
    scene = whitted.Scene.load(LECTURE)
    w, h = 48, 27
    a = scene.render(width=w, height=h, samples=1, reference=True).array
    # The wavefront sums the same light in another order (weights multiplied down the
    # tree, against nested I + k·I): equal within float rounding, 1e-4 here.
    fast = scene.render(width=w, height=h, samples=1).array
    assert np.abs(fast - a).max() < 1e-4
    kinds = set()
    for y in range(h):
        for x in range(w):
            tree = scene.explain(x, y, width=w, height=h)
            assert tree["pixel"] == [x, y] and tree["image"] == [w, h]
            assert tree["color"] == tree["tree"]["total"]
            assert np.array_equal(np.float32(tree["color"]), a[y, x]), (x, y)
            kinds.update(c["kind"] for c in tree["tree"]["children"])
    # The lecture scene spawns both kinds of secondary rays.
    assert {"reflected", "refracted"} <= kinds


def test_explain_schema_and_recomposition():
    scene = whitted.Scene.load(LECTURE)
    glass = scene.materials["glass"].index
    # A pixel at the middle of the glass sphere, found with the material-id AOV.
    ys, xs = np.nonzero(scene.aov("material-id", width=W, height=H)[..., 0] == glass)
    x, y = int(xs.mean()), int(ys.mean())
    tree = scene.explain(x, y, width=W, height=H)
    assert tree["version"] == 1 and tree["max_depth"] == 8
    root = tree["tree"]
    assert root["kind"] == "primary" and root["depth"] == 0 and root["weight"] == 1
    assert root["hit"]["shape"] == "sphere"
    assert root["hit"]["material"] == glass and root["hit"]["entering"]
    assert root["hit"]["ior_to"] == pytest.approx(1.5)
    # The lecture's glass has k_t = 0.9 and no k_s: one refracted child.
    assert [(c["kind"], c["weight"]) for c in root["children"]] == [
        ("refracted", pytest.approx(0.9))
    ]
    for c in root["children"]:
        assert c["depth"] == 1
        want = np.float32(c["weight"]) * np.float32(c["total"])
        assert np.array_equal(np.float32(c["contribution"]), want)
    assert all(l["verdict"] in ("visible", "blocked", "behind", "at-light") for l in root["lights"])
    st = tree["stats"]
    assert st["primary"] == 1 and st["shadow"] >= 2
    with pytest.raises(IndexError, match="outside"):
        scene.explain(W, 0, width=W, height=H)


def test_aovs_add_up_to_the_render():
    scene = whitted.Scene.load(LECTURE)
    w, h = 64, 36
    # The AOVs trace the scalar recursion: its counts, not the wavefront's (which culls
    # and tests in packets).
    image = scene.render(width=w, height=h, reference=True)
    tests = scene.aov("tests", width=w, height=h)
    assert tests.shape == (h, w, 3) and tests.dtype == np.float32
    assert int(tests[..., 0].astype(np.int64).sum()) == image.stats["primitive_tests"]
    assert int(tests[..., 1].astype(np.int64).sum()) == image.stats["node_tests"]
    shadows = scene.aov("shadow-rays", width=w, height=h)
    assert int(shadows[..., 0].astype(np.int64).sum()) == image.stats["shadow"]
    ids = scene.aov("object-id", width=w, height=h)
    for x, y in [(5, 5), (22, 27), (32, 20), (50, 25)]:
        tree = scene.explain(x, y, width=w, height=h)
        hit = tree["tree"]["hit"]
        assert ids[y, x, 0] == (hit["object"] if hit else -1), (x, y)
    depth = scene.aov("depth", width=w, height=h)
    assert np.isinf(depth[0, 0, 0])  # the sky
    with pytest.raises(ValueError, match="unknown AOV"):
        scene.aov("colour")


def test_stats_and_png():
    scene = whitted.Scene.load(LECTURE)
    assert scene.stats() is None
    image = scene.render(width=32, height=18, samples=1)
    assert scene.stats() == image.stats
    assert image.stats["primary"] == 32 * 18 and image.stats["seconds"] > 0
    png = image._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", png[16:24]) == (32, 18)


def test_save_writes_the_array(tmp_path):
    image = whitted.Scene.load(LECTURE).render(width=8, height=4, samples=1)
    image.array[0, 0] = (0.25, 0.5, 2.0)
    image.save(tmp_path / "x.pfm")
    back = read_pfm(tmp_path / "x.pfm")
    assert back[0, 0].tolist() == [0.25, 0.5, 2.0]
    assert np.array_equal(back, image.array)
    image.save(tmp_path / "x.png")
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match=".png"):
        image.save(tmp_path / "x.gif")


def test_progress_reaches_the_end_and_can_stop_it():
    scene = whitted.Scene.load(LECTURE)
    calls = []
    scene.render(width=320, height=180, samples=1, progress=lambda d, t: calls.append((d, t)))
    assert calls, "progress was never called"
    total = calls[-1][1]
    assert total == 320 * 180  # pixels, reported after each 16-pixel tile
    assert calls[-1][0] == total
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))

    class Stop(Exception):
        pass

    def stop(done, total):
        raise Stop

    with pytest.raises(Stop):
        scene.render(width=320, height=180, samples=4, progress=stop)
    with pytest.raises(TypeError):
        scene.render(progress=3)


def test_the_gil_is_released_while_rendering():
    scene = whitted.Scene.load(LECTURE)
    worker = threading.Thread(target=lambda: scene.render(width=480, height=270, samples=2))
    spins = 0
    worker.start()
    while worker.is_alive():
        spins += 1
    worker.join()
    # Held by the renderer, this loop would not run at all until the render ended.
    assert spins > 10_000, spins


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_ctrl_c_stops_the_render():
    scene = whitted.Scene.load(LECTURE)
    # Python's own Ctrl-C handler, even where this process was started ignoring SIGINT.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))

    def too_long(done, total):
        if time.perf_counter() - start > 60:
            raise RuntimeError("Ctrl-C did not stop the render")

    try:
        start = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            # Far more work than the test waits for: 1080p at 64 samples per pixel.
            scene.render(samples=64, progress=too_long)
        stopped = time.perf_counter() - start
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert stopped < 10, f"the render went on for {stopped:.1f} s after Ctrl-C"
    # The scene is still usable.
    assert scene.render(width=8, height=4, samples=1).array.shape == (4, 8, 3)


def test_a_model_file_renders():
    scene = whitted.Scene.load(SCENES / "models" / "ico.obj")
    # The ground plane put under a model rendered alone comes first, then the model.
    assert [o.type for o in scene.objects] == ["plane", "mesh"]
    assert scene.render(width=32, height=24).array.shape == (24, 32, 3)
    ids = scene.aov("object-id", width=32, height=24)[..., 0]
    # The framing camera puts the model in the middle, over the ground plane under it.
    assert ids[12, 16] == 1 and ids[23, 0] == 0
