"""Distributed-versus-local overhead and the 2-worker speed-up of `whitted.distributed`.

    python benches/dask_overhead.py [--size 1920x1080] [--spp 16] [--filter box] [--repeat 3] [--tile-size 128] [--out FILE.md]

Measures, for the same scene and settings (the images are checked to be byte-identical):
  local-1    Scene.render(threads=1)
  local-2    Scene.render(threads=2)
  dask-1     whitted.distributed.render on a LocalCluster of 1 worker process x 1 thread
  dask-2     the same on 2 worker processes x 1 thread
Cluster start-up is not timed (it is paid once per session); scattering the scene is.
Overhead = dask-2 / local-2 - 1 (same core count); speed-up = dask-1 / dask-2.
Build the extension in release mode (`pip install .`, not `maturin develop`) before measuring.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import whitted
import whitted.distributed as wd
from dask.distributed import Client, LocalCluster

ROOT = Path(__file__).resolve().parents[1]


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "whitted_1980.toml"))
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tile-size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16,
                    help="samples per pixel (jittered when above 1, as on the command line)")
    ap.add_argument("--filter", default=None,
                    help="reconstruction filter KIND[:RADIUS] (default: the scene's, a box)")
    ap.add_argument("--out", help="also write the results as Markdown to this file")
    a = ap.parse_args()
    w, h = map(int, a.size.lower().split("x"))
    scene = whitted.load(a.scene)
    settings = dict(width=w, height=h, spp=a.spp, filter=a.filter)

    rows = []
    base_min, base_med, ref = timed(lambda: scene.render(threads=1, **settings), a.repeat)
    rows.append(("local-1", base_min, base_med))
    mn, md, img = timed(lambda: scene.render(threads=2, **settings), a.repeat)
    assert img.tobytes() == ref.tobytes()
    rows.append(("local-2", mn, md))
    for n in (1, 2):
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
            client.wait_for_workers(n)
            wd.render(scene, client, width=32, height=32, tile_size=a.tile_size)  # warm the workers
            mn, md, img = timed(lambda: wd.render(scene, client, tile_size=a.tile_size, **settings),
                                a.repeat)
            assert img.tobytes() == ref.tobytes(), "distributed image differs from the local one"
            rows.append((f"dask-{n}", mn, md))

    t = {name: mn for name, mn, _ in rows}
    overhead = t["dask-2"] / t["local-2"] - 1
    speedup = t["dask-1"] / t["dask-2"]
    n_tiles = len(scene.tiles(tile_size=a.tile_size, **settings))
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
    except OSError:
        commit = "?"
    lines = [
        f"# whitted.distributed overhead, {datetime.date.today()}",
        "",
        f"- machine: {platform.node()}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"load average before {os.getloadavg()[0]:.2f}",
        f"- python {platform.python_version()}, whitted {whitted.__version__} at {commit}",
        f"- command: `{' '.join([os.path.basename(sys.executable)] + sys.argv)}`",
        f"- scene {Path(a.scene).name}, {w}x{h}, {a.spp} sample(s) per pixel, filter {a.filter or 'box'}, "
        f"{n_tiles} tiles of {a.tile_size} px, best and median of {a.repeat}",
        "- every distributed image was checked byte-identical to the local one",
        "",
        "| path | best s | median s |",
        "|---|---|---|",
        *[f"| {name} | {mn:.3f} | {md:.3f} |" for name, mn, md in rows],
        "",
        f"- overhead of dask-2 against local-2 (same cores): {overhead * 100:+.1f} %",
        f"- speed-up of 2 worker processes over 1: {speedup:.2f}x",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
