"""The Python API: arrays, settings, errors, pickling, images; and equality with the CLI."""

from __future__ import annotations

import pickle
import subprocess
import threading
import time

import numpy as np
import pytest

import whitted
from conftest import console_script


@pytest.fixture(scope="module")
def scene(whitted_scene_path):
    return whitted.load(whitted_scene_path)


def test_render_is_float32_hwc_linear_radiance(scene):
    img = scene.render(width=40, height=30)
    assert isinstance(img, np.ndarray)
    assert img.shape == (30, 40, 3)
    assert img.dtype == np.float32
    assert img.flags.c_contiguous
    assert np.isfinite(img).all()
    # The blue sky fills the top row; the red/yellow checkerboard the bottom one.
    assert img[0, :, 2].mean() > img[0, :, 0].mean()
    assert img[-1, :, 0].mean() > img[-1, :, 2].mean()
    # Scene defaults apply when nothing is given.
    assert scene.render(width=8, height=None).shape == (450, 8, 3)


def test_render_hands_the_rust_buffer_to_numpy_without_a_copy(scene):
    img = scene.render(width=16, height=12)
    # The array does not own a NumPy allocation: its memory is the Rust Vec, kept alive by the
    # base object (rust-numpy's container), which is not another ndarray we could have copied.
    assert not img.flags.owndata
    assert img.base is not None and not isinstance(img.base, np.ndarray)
    assert type(img.base).__name__ == "PySliceContainer"
    img[0, 0, 0] = 42.0  # and it is ours to write
    assert img[0, 0, 0] == 42.0


def test_the_ao_aov_is_a_fraction_and_leaves_the_colour_alone(scene):
    out = scene.render(width=20, height=10, aovs=["ao"])
    ao = out["ao"]
    assert ao.shape == (10, 20) and ao.dtype == np.float32
    assert ((ao >= 0) & (ao <= 1)).all()
    # The sky rows see nothing: fully open. The floor near the spheres is partly occluded by
    # them, and so are the spheres' undersides by the floor below them.
    assert (ao[0] == 1).all()
    assert ao[-3:].min() < 1
    assert ao[3:7, 5:14].min() < 0.5
    assert out["color"].tobytes() == scene.render(width=20, height=10).tobytes()


def test_aovs_come_as_a_dict_of_arrays(scene):
    out = scene.render(width=20, height=10, aovs=["depth", "normal", "albedo", "rays"])
    assert set(out) == {"color", "depth", "normal", "albedo", "rays"}
    assert out["color"].shape == (10, 20, 3)
    assert out["depth"].shape == (10, 20) and out["depth"].dtype == np.float32
    assert out["normal"].shape == (10, 20, 3)
    assert out["albedo"].shape == (10, 20, 3)
    assert out["rays"].dtype == np.uint32 and (out["rays"] >= 1).all()
    # The top rows look at the sky: no hit, infinite depth. The bottom rows hit the floor.
    assert np.isinf(out["depth"][0]).all()
    assert np.isfinite(out["depth"][-1]).all()
    assert np.allclose(np.linalg.norm(out["normal"][-1], axis=-1), 1.0, atol=1e-4)
    # The comma-separated form of the CLI works too, and the colour is the same either way.
    again = scene.render(width=20, height=10, aovs="depth,rays")
    assert set(again) == {"color", "depth", "rays"}
    assert again["color"].tobytes() == out["color"].tobytes()


def test_settings_change_the_image_and_bad_ones_are_refused(scene):
    base = scene.render(width=32, height=18)
    assert scene.render(width=32, height=18, max_depth=0).tobytes() != base.tobytes()
    assert scene.render(width=32, height=18, fresnel="exact").tobytes() != base.tobytes()
    # Threads and tiles never change a byte.
    assert scene.render(width=32, height=18, threads=1, tile_size=5).tobytes() == base.tobytes()
    with pytest.raises(ValueError, match="fresnel"):
        scene.render(width=8, height=8, fresnel="fancy")
    with pytest.raises(ValueError, match="zero side"):
        scene.render(width=0, height=8)
    with pytest.raises(ValueError, match="unknown AOV"):
        scene.render(width=8, height=8, aovs=["velocity"])
    with pytest.raises(ValueError, match="unknown sampler"):
        scene.render(width=8, height=8, sampler="blue-noise")
    with pytest.raises(ValueError, match="square number"):
        scene.render(width=8, height=8, spp=5, sampler="jittered")
    with pytest.raises(ValueError, match="exactly 1 sample"):
        scene.render(width=8, height=8, spp=4, sampler="center")
    with pytest.raises(ValueError, match="unknown filter"):
        scene.render(width=8, height=8, filter="sinc")
    with pytest.raises(ValueError, match="radius"):
        scene.render(width=8, height=8, filter="tent:wide")
    with pytest.raises(ValueError, match="threshold"):
        scene.render(width=8, height=8, adaptive=True)
    # A value of the wrong type or range keeps Python's exception type and names the setting.
    with pytest.raises(OverflowError, match='render setting "max_depth"'):
        scene.render(width=8, height=8, max_depth=-1)
    with pytest.raises(OverflowError, match='render setting "spp"'):
        scene.render(width=8, height=8, spp=-4)
    with pytest.raises(TypeError, match='render setting "width"'):
        scene.render(width=8.5, height=8)
    with pytest.raises(TypeError, match='render setting "adaptive"'):
        scene.render(width=8, height=8, adaptive=(0.1, 2))
    # The defaults are the scene's (one centre sample, box filter): the same bytes.
    assert scene.render(width=32, height=18, spp=1, sampler="center",
                        filter="box").tobytes() == base.tobytes()


def test_a_size_the_machine_cannot_hold_raises_memory_error(scene):
    # 32768 x 32768 with every output variable needs 77 GB at the render's peak (72 bytes per
    # pixel); the Python process was killed by the system's out-of-memory killer before sizes
    # were refused.
    need = 32768 * 32768 * 72
    try:
        with open("/proc/meminfo") as f:
            info = {l.split(":")[0]: int(l.split()[1]) * 1024 for l in f if l.strip()}
    except OSError:
        pytest.skip("no /proc/meminfo: the available memory is unknown here")
    if info["MemAvailable"] + info.get("SwapFree", 0) >= need:
        pytest.skip("this machine could hold the render")
    with pytest.raises(MemoryError, match=r"with 6 output variables needs about 77\.\d GB of memory"):
        scene.render(width=32768, height=32768,
                     aovs=["depth", "normal", "albedo", "rays", "samples", "ao"])


def test_spp_sampler_and_filter_take_effect_as_the_cli_flags_do(scene, whitted_scene_path, tmp_path):
    size = dict(width=64, height=36)
    base = scene.render(**size)
    aa = scene.render(**size, spp=16, sampler="jittered")
    # Deterministic: the sample positions are a function of (seed, pixel, sample index).
    assert scene.render(**size, spp=16, sampler="jittered", threads=1, tile_size=7).tobytes() == aa.tobytes()
    # As on the command line, more samples without a sampler named means jittered.
    assert scene.render(**size, spp=16).tobytes() == aa.tobytes()
    # Supersampling changes the pixels on edges (the spheres' outlines, the checkerboard's
    # squares) and leaves flat regions close to what they were.
    diff = np.abs(aa - base).max(axis=-1)
    assert (diff > 0.05).sum() >= 20
    assert np.median(diff) < 0.02
    assert scene.render(**size, spp=16, sampler="sobol").tobytes() != aa.tobytes()
    # A wide filter blurs further; its default radius may be spelled out.
    mitchell = scene.render(**size, spp=16, filter="mitchell")
    assert mitchell.tobytes() != aa.tobytes()
    assert scene.render(**size, spp=16, filter="mitchell:2").tobytes() == mitchell.tobytes()
    assert scene.config(spp=16, filter="tent:1.5")["filter"] == "tent:1.5"
    assert scene.config(spp=16)["sampler"] == "jittered"
    # The samples AOV counts the camera rays per pixel; adaptive sampling spends more on edges.
    n = scene.render(**size, spp=16, aovs=["samples"])["samples"]
    assert n.dtype == np.float32 and (n == 16).all()
    adaptive = scene.render(**size, adaptive=0.1, aovs=["samples"])
    assert adaptive["samples"].max() > adaptive["samples"].min()
    assert scene.render(**size, adaptive="0.1:2").tobytes() == adaptive["color"].tobytes()
    assert scene.render(**size, adaptive=False).tobytes() == base.tobytes()
    # The command line with the same flags writes the same bytes.
    out = tmp_path / "aa.pfm"
    r = subprocess.run(
        [console_script(), "render", str(whitted_scene_path), "--size", "64x36", "--spp", "16",
         "--sampler", "jittered", "--filter", "mitchell", "-o", str(out), "-q"],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert whitted.read(out).tobytes() == mitchell.tobytes()


def test_the_gil_is_released_for_the_whole_render(scene):
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.05)
        t0 = time.perf_counter()
        before = ticks
        scene.render(width=640, height=360, threads=1)
        during = ticks - before
        elapsed = time.perf_counter() - t0
    finally:
        stop.set()
        t.join()
    assert elapsed > 0.05, "the render was too quick to tell"
    # With the GIL held by the render the counter could move only at the two boundaries.
    assert during > 10_000, f"the Python thread advanced only {during} times in {elapsed:.2f} s"


def test_progress_callback_reports_pixels_and_its_errors_propagate(scene):
    calls = []
    scene.render(width=40, height=20, tile_size=8, progress=lambda d, t: calls.append((d, t)))
    assert len(calls) == 15  # 5 x 3 tiles
    assert all(t == 800 for _, t in calls)
    assert sorted(d for d, _ in calls)[-1] == 800

    def boom(done, total):
        raise RuntimeError("stop it")

    with pytest.raises(RuntimeError, match="stop it"):
        scene.render(width=16, height=16, progress=boom)


def test_tqdm_progress_bar(scene, capsys):
    pytest.importorskip("tqdm")
    scene.render(width=16, height=16, progress=True)
    assert "256" in capsys.readouterr().err


def test_scene_errors_carry_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\n\n[camera]\ntype = "perspective"\nfov = "wide"\n')
    with pytest.raises(whitted.SceneError) as info:
        whitted.load(bad)
    e = info.value
    assert isinstance(e, ValueError)
    assert e.path == str(bad)
    assert (e.line, e.column) == (5, 7)
    assert "expected" in e.message
    assert str(e).startswith(f"{bad}:5:7: ")
    # A file-level error has no line.
    with pytest.raises(whitted.SceneError) as missing:
        whitted.load(tmp_path / "absent.toml")
    assert missing.value.line is None and missing.value.column is None
    assert "absent.toml" in str(missing.value)
    # from_toml names the path it is given; the error survives pickling (Dask ships errors).
    with pytest.raises(whitted.SceneError) as text:
        whitted.Scene.from_toml("version = 1\n[camera\n", "inline.toml")
    assert (text.value.path, text.value.line) == ("inline.toml", 2)
    back = pickle.loads(pickle.dumps(text.value))
    assert (back.path, back.line, back.column) == ("inline.toml", 2, text.value.column)


def test_from_dict_equals_the_file(whitted_scene_path, scene):
    tomllib = pytest.importorskip("tomllib")
    desc = tomllib.loads(whitted_scene_path.read_text())
    from_dict = whitted.Scene.from_dict(desc)
    assert from_dict.path == "<dict>"
    a = from_dict.render(width=24, height=16)
    assert a.tobytes() == scene.render(width=24, height=16).tobytes()
    desc["camera"]["fov"] = "wide"
    with pytest.raises(whitted.SceneError) as info:
        whitted.Scene.from_dict(desc)
    assert info.value.line is not None  # a line of the TOML text the dict became
    with pytest.raises(TypeError, match="camera.fov"):
        whitted.Scene.from_dict({"version": 1, "camera": {"fov": object()}})


def test_pickle_round_trip_renders_identically_with_meshes_elsewhere(mesh_scene_path, tmp_path, monkeypatch):
    scene = whitted.load(mesh_scene_path)
    img = scene.render()
    assert img[16, 24, 0] > img[16, 24, 2]  # the red tetrahedron is in the middle
    data = pickle.dumps(scene)
    assert len(data) < 2 * len(scene.source) + 500  # a description, not memory
    monkeypatch.chdir(tmp_path.parent)  # the mesh path resolves from the scene's path, not cwd
    back = pickle.loads(data)
    assert back.path == scene.path and back.source == scene.source
    assert back.render().tobytes() == img.tobytes()
    # The native scene pickles by itself too.
    native = pickle.loads(pickle.dumps(scene._native))
    assert native.render()[0].tobytes() == img.tobytes()


@pytest.mark.parametrize("aa", [{}, {"spp": 4, "filter": "mitchell"}], ids=["centre-box", "4spp-mitchell"])
def test_tiles_merged_in_any_order_develop_to_the_render(scene, aa):
    settings = dict(width=50, height=30, tile_size=8, aovs=["depth", "samples"], **aa)
    whole = scene.render(**settings)
    rects = scene.tiles(**settings)
    assert len(rects) == 7 * 4
    rng = np.random.default_rng(7)
    order = rng.permutation(len(rects))
    parts = [scene.render_tiles([rects[i] for i in chunk], **settings)
             for chunk in np.array_split(order, 5)]
    parts = [pickle.loads(pickle.dumps(p)) for p in parts]
    out = whitted.develop(parts[::-1], aovs=True)
    assert out["color"].tobytes() == whole["color"].tobytes()
    assert out["depth"].tobytes() == whole["depth"].tobytes()
    assert out["samples"].tobytes() == whole["samples"].tobytes()
    sums, weights = whitted.merge(parts).sums()
    assert sums.shape == (30, 50, 3) and weights.shape == (30, 50)
    assert sums.dtype == np.float64 and weights.dtype == np.float64
    if not aa:
        # One centre sample per pixel through a box of radius 1/2: each pixel has weight 1.
        assert (weights == 1).all()
    else:
        # Mitchell's support is 4 pixels wide: each pixel takes weights from its neighbours'
        # samples too, so Σw is not 1, but it stays positive and the image is Σw·L / Σw.
        assert not np.allclose(weights, 1)
        assert (weights > 0).all()
    assert np.allclose(sums / weights[..., None], whole["color"], rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="in no part"):
        whitted.develop(parts[:-1])
    other = scene.render_tiles(rects[:1], **{**settings, "max_depth": 1})
    with pytest.raises(ValueError, match="fingerprints"):
        parts[0].merge(other)
    with pytest.raises(ValueError, match="outside"):
        scene.render_tiles([(0, 0, 60, 8)], **settings)


@pytest.mark.parametrize("aa", [{}, {"spp": 4, "filter": "mitchell"}], ids=["centre-box", "4spp-mitchell"])
def test_each_tile_rendered_with_its_halo_develops_to_its_part_of_the_render(scene, aa):
    settings = dict(width=50, height=30, tile_size=8, aovs=["depth"], **aa)
    whole = scene.render(**settings)
    color, rays = np.zeros_like(whole["color"]), {}
    for rect in scene.tiles(**settings):
        x0, y0, x1, y1 = rect
        halo = scene.halo(rect, **settings)
        # Mitchell reaches 2 pixels: strips around the tile, clipped at the image's edges.
        assert (halo == []) == (not aa)
        part = scene.render_tiles([rect, *halo], **settings)
        c, extra, stats = part.develop_region(rect)
        assert c.shape == (y1 - y0, x1 - x0, 3)
        assert extra["depth"].tobytes() == whole["depth"][y0:y1, x0:x1].tobytes()
        color[y0:y1, x0:x1] = c
        for k, v in stats.items():
            rays[k] = rays.get(k, 0) + v
    assert color.tobytes() == whole["color"].tobytes()
    _, _, total = scene.render_tiles(**settings).develop()
    assert rays == total  # only the tiles' own rays, not their halos'
    if aa:
        # Without its halo an inner tile's border is short of its neighbours' samples.
        c, _, _ = scene.render_tiles([(8, 8, 16, 16)], **settings).develop_region((8, 8, 16, 16))
        assert c.tobytes() != whole["color"][8:16, 8:16].tobytes()
    with pytest.raises(ValueError, match="in 0 of the tiles"):
        scene.render_tiles([(0, 0, 8, 8)], **settings).develop_region((0, 0, 16, 8))
    with pytest.raises(ValueError, match="outside"):
        scene.halo((40, 0, 60, 8), **settings)


def test_images_save_read_encode_and_show(scene, tmp_path):
    img = scene.render(width=24, height=16)
    whitted.save(tmp_path / "a.pfm", img)
    assert whitted.read(tmp_path / "a.pfm").tobytes() == img.tobytes()
    whitted.save(tmp_path / "a.exr", img, exr_float=True)
    assert whitted.read(tmp_path / "a.exr").tobytes() == img.tobytes()
    whitted.save(tmp_path / "a.png", img)
    png = (tmp_path / "a.png").read_bytes()
    srgb = whitted.to_srgb8(img)
    assert srgb.dtype == np.uint8 and srgb.shape == img.shape
    # The PNG holds exactly the 8-bit codes to_srgb8 computes.
    back = whitted.read(tmp_path / "a.png")
    assert (whitted.to_srgb8(back) == srgb).all()
    assert whitted.show(img)._repr_png_() == png
    assert scene._repr_png_().startswith(b"\x89PNG\r\n\x1a\n")
    assert to_srgb8_of([[[0.0, 1.0, 2.0]]]) == [0, 255, 255]
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        whitted.save(tmp_path / "b.png", np.zeros((4, 4)))
    with pytest.raises(OSError, match="unknown extension"):
        whitted.save(tmp_path / "b.gif", img)
    # 8-bit codes are sRGB, not radiance: to_srgb8's output saves as the same PNG (it had
    # saved as white), and every code comes back from a PNG as it went in.
    whitted.save(tmp_path / "c.png", srgb)
    assert (tmp_path / "c.png").read_bytes() == png
    codes = np.arange(256, dtype=np.uint8).repeat(3).reshape(16, 16, 3)
    whitted.save(tmp_path / "d.png", codes)
    assert (whitted.to_srgb8(whitted.read(tmp_path / "d.png")) == codes).all()
    with pytest.raises(TypeError, match="uint16"):
        whitted.save(tmp_path / "e.png", np.zeros((4, 4, 3), np.uint16))


def to_srgb8_of(values):
    return whitted.to_srgb8(np.array(values, dtype=np.float64)).ravel().tolist()


def test_the_cli_writes_exactly_what_the_api_renders(scene, whitted_scene_path, tmp_path):
    out = tmp_path / "cli.pfm"
    r = subprocess.run(
        [console_script(), "render", str(whitted_scene_path), "--size", "64x36", "--max-depth", "3",
         "--fresnel", "exact", "-o", str(out), "-q"],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    api = scene.render(width=64, height=36, max_depth=3, fresnel="exact")
    assert whitted.read(out).tobytes() == api.tobytes()


def test_trace_pixel_returns_the_ray_tree_whose_contributions_make_the_pixel(scene):
    # A pixel of the classic scene seen through the glass sphere: the tree has the camera ray,
    # transmitted rays with the indices of glass on the way in, and shadow rays.
    w, h, x, y = 160, 90, 56, 50
    tree = whitted.trace_pixel(scene, x, y, width=w, height=h)
    assert tree["schema"] == "whitted-ray-tree"
    assert tree["pixel"] == [x, y]
    (sample,) = tree["samples"]
    kinds = [n["kind"] for n in sample["nodes"]]
    assert kinds[0] == "camera" and "transmitted" in kinds
    entering = [n["interface"] for n in sample["nodes"] if n["interface"] and n["hit"] and n["hit"]["front_face"]]
    assert any(abs(i["eta_i"] - 1.0) < 1e-6 and abs(i["eta_t"] - 1.5) < 1e-6 for i in entering)
    # Each node's contribution adds up to the sample's radiance, which is the rendered pixel
    # (one sample through a box of radius 1/2).
    total = np.sum([n["contribution"] for n in sample["nodes"]], axis=0)
    np.testing.assert_allclose(total, sample["radiance"], rtol=1e-4, atol=1e-6)
    pixel = scene.render(width=w, height=h)[y, x]
    np.testing.assert_allclose(sample["radiance"], pixel, rtol=1e-5, atol=1e-6)
    assert scene.trace_pixel(x, y, width=w, height=h) == tree
    with pytest.raises(ValueError, match="outside"):
        whitted.trace_pixel(scene, w, 0, width=w, height=h)
    with pytest.raises(ValueError, match="pixel -1,0 is outside"):
        whitted.trace_pixel(scene, -1, 0, width=w, height=h)
    with pytest.raises(TypeError):
        whitted.trace_pixel(scene, 1.5, 0, width=w, height=h)
    assert whitted.trace_pixel(scene, np.int64(x), y, width=w, height=h) == tree
