"""End-to-end test of `whitted view` in headless Chromium, driven by Playwright for Python.

Needs Debian's Chromium and Playwright (never `playwright install`, which downloads browsers):

    apt-get install -y chromium
    pip install playwright pytest
    python3 -m pytest tests/browser

Nothing is skipped: without /usr/bin/chromium (or $CHROMIUM) or Playwright the test fails and
says what to install. The `whitted` binary is $WHITTED_BIN, or the debug build in
$CARGO_TARGET_DIR (default target/), which `cargo build -p whitted-cli` brings up to date first.
"""

import http.client
import os
import re
import struct
import subprocess
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "whitted_1980.toml"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
# Pixel 62,40 of whitted_1980 at 160x90 looks through the glass sphere: its tree (also checked
# by crates/whitted-cli/tests/tree.rs) has 1 camera, 3 reflected, 4 transmitted and 10 shadow rays.
PIXEL = (62, 40)
EXPECTED = {"camera": 1, "reflected": 3, "transmitted": 4, "shadow": 10}


def whitted_bin():
    b = os.environ.get("WHITTED_BIN")
    if b:
        return b
    subprocess.run(["cargo", "build", "-q", "-p", "whitted-cli"], cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return str(target / "debug" / "whitted")


@pytest.fixture()
def viewer():
    proc = subprocess.Popen(
        [whitted_bin(), "view", str(SCENE), "--port", "0", "--size", "160x90"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        m = re.match(r"whitted view: (http://127\.0\.0\.1:\d+/)", line)
        assert m, f"whitted view printed {line!r}; stderr: {proc.stderr.read() if proc.poll() is not None else ''}"
        yield m.group(1)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.fixture()
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail(
            f"Chromium not found at {CHROMIUM}: install it with `apt-get install -y chromium` "
            "(or set $CHROMIUM); this test is never skipped"
        )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("Playwright for Python is missing: `pip install playwright pytest`")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


def png_pixels(data):
    """Decodes an 8-bit RGB or RGBA PNG (what Chromium's screenshots are) to rows of bytes."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype in (2, 6), (depth, ctype)
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def counts(page):
    return {
        el.get_attribute("data-kind"): int(el.get_attribute("data-count"))
        for el in page.query_selector_all("#summary span.count")
    }


def test_click_a_pixel_shows_its_ray_tree(viewer, browser, tmp_path):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(viewer)
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert page.eval_on_selector("#render", "img => img.naturalWidth") == 160

    overlay = page.query_selector("#overlay")
    zoom = overlay.bounding_box()["width"] / 160
    assert zoom >= 1
    x, y = PIXEL
    overlay.click(position={"x": (x + 0.5) * zoom, "y": (y + 0.5) * zoom})
    page.wait_for_selector("#summary span.count")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert f"pixel {x},{y}" in page.inner_text("#summary")
    assert counts(page) == EXPECTED
    # The table has one expandable entry per ray of the tree, nested as the tree is.
    kinds = [d.get_attribute("data-kind") for d in page.query_selector_all("#table details.node")]
    assert kinds.count("camera") == 1 and kinds.count("transmitted") == 4 and kinds.count("reflected") == 3
    assert page.query_selector("#table details.node[data-kind=camera] > details.node[data-kind=transmitted] > details.node[data-kind=transmitted]")
    # The rays were drawn over the image and in the 3-D view.
    drawn = page.evaluate(
        """() => {
        const g = document.getElementById('overlay').getContext('2d');
        const d = g.getImageData(0, 0, g.canvas.width, g.canvas.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++;
        return n; }"""
    )
    assert drawn > 200, f"only {drawn} overlay pixels drawn"

    shot = page.screenshot(path=str(tmp_path / "viewer.png"), full_page=True)
    w, h, bpp, rows = png_pixels(shot)
    colours = {row[i : i + 3] for row in rows[::4] for i in range(0, w * bpp, bpp * 4)}
    assert len(colours) > 200, f"the screenshot looks blank: {len(colours)} colours"
    view3d = page.query_selector("#view3d").screenshot()
    _, _, bpp3d, rows3d = png_pixels(view3d)
    magenta = sum(
        1
        for row in rows3d
        for i in range(0, len(row), bpp3d)
        if row[i] > 200 and row[i + 1] < 120 and row[i + 2] > 170
    )
    assert magenta > 10, "no transmitted ray in the 3-D view"

    # The 3-D view rasterised every triangle the server sent (2 spheres of 960 and the floor cut
    # to the scene's region), and they cover a good part of it.
    served = page.request.get(viewer + "api/surfaces").json()
    assert served["triangles"] == sum(s["count"] for s in served["surfaces"]) == len(served["positions"]) // 9
    assert [s["kind"] for s in served["surfaces"]] == ["plane", "sphere", "sphere"]
    assert served["simplified"] == []
    assert page.get_attribute("#view3d", "data-triangles") == str(served["triangles"])
    assert f"{served['triangles']} triangles" in page.inner_text("#surfaces-note")
    covered = page.evaluate(
        """() => {
        const g = document.getElementById('view3d').getContext('2d');
        const d = g.getImageData(0, 0, g.canvas.width, g.canvas.height).data;
        let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] !== 16 || d[i + 1] !== 16 || d[i + 2] !== 24) n++;
        return n / (d.length / 4); }"""
    )
    assert covered > 0.1, f"surfaces cover only {covered:.1%} of the 3-D view"

    # Re-render with max depth 0: the same pixel has only its camera ray and shadow rays.
    page.fill("#max-depth", "0")
    page.dispatch_event("#max-depth", "change")
    page.wait_for_function("document.querySelector('#summary span[data-kind=transmitted]').dataset.count === '0'")
    c = counts(page)
    assert c["camera"] == 1 and c["reflected"] == 0 and c["transmitted"] == 0 and c["shadow"] == 2

    # A heat map of rays spawned per pixel goes over the image.
    page.select_option("#heat", "rays")
    page.wait_for_function("!document.getElementById('heat-img').hidden && document.getElementById('heat-img').naturalWidth === 160")
    assert errors == [], errors


def test_sampler_controls_follow_adaptive_supersampling(viewer, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(viewer)
    ready = "document.getElementById('status').textContent === 'ready'"
    page.wait_for_function(ready)
    assert page.is_hidden("#threshold")
    page.select_option("#sampler", "adaptive")
    page.fill("#threshold", "0.1")
    page.fill("#adaptive-depth", "2")
    page.dispatch_event("#adaptive-depth", "change")
    page.wait_for_function(ready)
    assert "sampler=adaptive" in page.get_attribute("#render", "src")
    assert page.is_visible("#threshold") and page.is_hidden("#spp")

    # Pixel 20,30 lies on the mirror sphere's edge, where the subdivision goes two levels deep
    # (crates/whitted-cli/tests/tree.rs checks the same pixel against the render).
    zoom = page.query_selector("#overlay").bounding_box()["width"] / 160
    page.click("#overlay", position={"x": 20.5 * zoom, "y": 30.5 * zoom})
    page.wait_for_function("document.querySelector('#summary #samples') !== null")
    page.wait_for_function(ready)
    n = int(page.get_attribute("#samples", "data-samples"))
    assert n > 9, n
    assert abs(float(page.get_attribute("#samples", "data-weights")) - 1) < 1e-4
    levels = [e.get_attribute("data-level") for e in page.query_selector_all("#table div.sample")]
    assert len(levels) == n and levels.count("0") == 4 and levels.count("1") == 5 and "2" in levels

    # A 2×2 grid: four samples of a quarter each.
    page.select_option("#sampler", "grid")
    page.fill("#spp", "4")
    page.dispatch_event("#spp", "change")
    page.wait_for_function("document.getElementById('samples').dataset.samples === '4'")
    assert float(page.get_attribute("#samples", "data-weights")) == 1
    assert errors == [], errors

    # Settings the renderer refuses are 400s, with a reason.
    for bad in [
        "spp=0",
        "spp=65",
        "sampler=bogus",
        "sampler=grid&spp=5",
        "sampler=adaptive&threshold=-1",
        "sampler=adaptive&adaptive_depth=5",
        "filter=bogus",
        "filter=box:-1",
    ]:
        for route in ["api/tree?x=1&y=1&", "api/image.png?"]:
            r = page.request.get(viewer + route + bad)
            assert r.status == 400, (bad, route, r.status)
            assert r.text(), bad


def test_requests_outside_the_scene_folder_are_refused(viewer, browser):
    page = browser.new_page()
    ok = page.request.get(viewer + "scene/whitted_1980.toml")
    assert ok.status == 200 and "Whitted" in ok.text()
    # Through the browser (which may normalise dot segments itself): refused, never served.
    for bad in ["scene/%2e%2e/Cargo.toml", "scene/..%2fCargo.toml", "scene/%2Fetc%2Fpasswd", "../Cargo.toml"]:
        r = page.request.get(viewer + bad)
        assert 400 <= r.status < 500, (bad, r.status)
        assert "[workspace]" not in r.text() and "root:" not in r.text()
    # Raw request lines, as a hostile client sends them: the server itself says 403.
    host, port = viewer[len("http://") :].rstrip("/").split(":")
    for raw in ["/scene/../Cargo.toml", "/scene/%2e%2e/%2e%2e/etc/passwd", "/scene//etc/passwd", "/scene/..%5cCargo.toml"]:
        conn = http.client.HTTPConnection(host, int(port), timeout=10)
        conn.request("GET", raw)
        resp = conn.getresponse()
        body = resp.read().decode("utf-8", "replace")
        conn.close()
        assert resp.status == 403, (raw, resp.status, body)
        assert "[workspace]" not in body
    assert page.request.get(viewer + "no/such/page").status == 404
    assert page.request.get(viewer + "api/tree?x=500&y=1").status == 400
    assert page.request.get(viewer + "api/tree?x=1&y=1&max_depth=lots").status == 400
    assert page.request.post(viewer + "api/tree").status == 405
