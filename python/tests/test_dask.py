"""Distributed rendering on real Dask clusters on 127.0.0.1: byte-identical to the local render.

Every cluster here binds to the loopback interface with random ports (dashboards too), so runs
in parallel do not collide and nothing leaves the machine.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

import whitted

distributed = pytest.importorskip("distributed")
from dask.distributed import Client, LocalCluster  # noqa: E402

import whitted.distributed as wd  # noqa: E402
from conftest import console_script  # noqa: E402

pytestmark = [
    pytest.mark.dask,
    # Tearing clusters down makes distributed emit warnings about closed comms, not about us.
    pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning",
                               "ignore::RuntimeWarning",
                               "ignore::pytest.PytestUnraisableExceptionWarning"),
]

SETTINGS = dict(width=96, height=54)


def local_cluster(**kw):
    return LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address="127.0.0.1:0", **kw)


@pytest.fixture(scope="module")
def client():
    with local_cluster() as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def scene(whitted_scene_path):
    return whitted.load(whitted_scene_path)


def test_local_cluster_render_equals_local_byte_for_byte(client, scene):
    assert len(client.scheduler_info()["workers"]) == 2
    local = scene.render(**SETTINGS, aovs=["depth", "rays"])
    dist = wd.render(scene, client, tile_size=16, **SETTINGS, aovs=["depth", "rays"])
    for k in ("color", "depth", "rays"):
        assert dist[k].dtype == local[k].dtype and dist[k].shape == local[k].shape
        assert dist[k].tobytes() == local[k].tobytes(), k
    # Tiles of another size, and the default client: still the same bytes.
    with client.as_current():
        again = wd.render(scene, tile_size=13, **SETTINGS)
    assert again.tobytes() == local["color"].tobytes()


def test_a_wide_filter_and_supersampling_stay_byte_identical(client, scene):
    # Mitchell's samples reach 2 pixels into the neighbouring tiles: the tiles' padded sums
    # overlap and are added across workers, exactly (fixed point), in whatever order.
    aa = dict(spp=4, filter="mitchell", aovs=["samples"], **SETTINGS)
    local = scene.render(**aa)
    for tile_size in (16, 13):
        dist = wd.render(scene, client, tile_size=tile_size, **aa)
        for k in ("color", "samples"):
            assert dist[k].tobytes() == local[k].tobytes(), (k, tile_size)
    assert local["color"].tobytes() != scene.render(**SETTINGS).tobytes()


def test_both_workers_take_part_and_meshes_resolve_there(client, mesh_scene_path):
    scene = whitted.load(mesh_scene_path)
    seen = []
    img = wd.render(scene, client, tile_size=8, progress=lambda d, t: seen.append((d, t)))
    assert img.tobytes() == scene.render().tobytes()
    assert seen[0] == (0, 24) and seen[-1] == (24, 24)  # 6 x 4 tiles of 8 px in 48 x 32
    assert [d for d, _ in seen] == list(range(25))
    # render_developed (the --dask path) reports the same way, and adds up the tiles' rays.
    seen.clear()
    color, aovs, rays = wd.render_developed(scene, client, tile_size=8,
                                            progress=lambda d, t: seen.append((d, t)))
    assert color.tobytes() == img.tobytes() and aovs == {}
    assert seen[0] == (0, 24) and seen[-1] == (24, 24)
    assert rays == scene.render_tiles().develop()[2]
    # Tiles ran in both worker processes (their logs name the tile tasks they ran).
    def tile_tasks(dask_worker):
        return len({str(e[0]) for e in dask_worker.state.log if "whitted-tile" in str(e[0])})

    counts = client.run(tile_tasks)
    assert len(counts) == 2 and all(n > 0 for n in counts.values()), counts


class _LargestResult(distributed.diagnostics.plugin.SchedulerPlugin):
    """Records the largest result (as Dask weighs it) of each kind of whitted task."""

    def __init__(self):
        self.largest = {}

    async def start(self, scheduler):
        self.scheduler = scheduler

    def transition(self, key, start, finish, *args, **kwargs):
        if finish == "memory" and "whitted" in str(key):
            kind = str(key).split("-")[1]  # tile, develop or merge
            nbytes = self.scheduler.tasks[key].nbytes
            self.largest[kind] = max(self.largest.get(kind, 0), nbytes)


def test_no_task_holds_the_whole_image_and_partials_weigh_their_sums(scene):
    # 20 x 12 tiles of 16 px with Mitchell's 2-pixel reach: each tile task renders its tile and
    # halo and sends its colour alone; render_partial's merge tree ends in a task holding every
    # tile, which shows that the plugin sees what the tasks hold.
    settings = dict(width=320, height=192, filter="mitchell")
    one_tile_sums = (16 + 4) ** 2 * 32  # a padded inner tile's fixed-point sums
    one_tile_color = 16 * 16 * 12
    whole_image_sums = 320 * 192 * 32
    partial = whitted.render_tile(scene, (16, 16, 32, 32), **settings)  # an inner tile
    assert one_tile_sums <= sys.getsizeof(partial) < 2 * one_tile_sums
    with local_cluster() as cluster, Client(cluster) as client:
        plugin = _LargestResult()
        cluster.scheduler.add_plugin(plugin)
        plugin.scheduler = cluster.scheduler
        for s in (settings, dict(settings, filter="box")):
            plugin.largest.clear()
            img = wd.render(scene, client, tile_size=16, **s)
            assert img.tobytes() == scene.render(**s).tobytes()
            assert set(plugin.largest) == {"tile"}
            assert one_tile_color <= plugin.largest["tile"] < one_tile_color + 1024
        wd.render_partial(scene, client, tile_size=16, **settings)
        assert plugin.largest["merge"] >= whole_image_sums


def test_frames_that_cannot_fit_on_the_client_are_refused_before_any_task(client, scene):
    # 64 finished images of 32768 x 32768 pixels: 824 GB on the client, whatever the cluster.
    before = len(client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.tasks)))
    with pytest.raises(MemoryError, match=r"^64 frames rendered on the cluster \(their finished "
                       r"images\) needs about 824\.6 GB of memory but .* are available$"):
        wd.render(scene, client, frames=[{}] * 64, width=32768, height=32768)
    after = len(client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.tasks)))
    assert after == before


def test_frames_render_together_and_each_equals_its_local_render(client, scene):
    frames = [{"max_depth": d} for d in range(3)]
    imgs = wd.render(scene, client, tile_size=24, frames=frames, progress=True, **SETTINGS)
    assert len(imgs) == 3
    for d, img in enumerate(imgs):
        assert img.tobytes() == scene.render(max_depth=d, **SETTINGS).tobytes()
    assert imgs[0].tobytes() != imgs[2].tobytes()


def test_a_killed_worker_is_replaced_and_the_image_is_still_identical(scene):
    settings = dict(width=192, height=108)
    local = scene.render(**settings)
    with local_cluster() as cluster, Client(cluster) as client:
        client.wait_for_workers(2)
        pids_before = set(client.run(os.getpid).values())
        killed = []

        def kill_one(done, total):
            if not killed and done >= total // 10:
                victim = sorted(pids_before)[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        img = wd.render(scene, client, tile_size=6, progress=kill_one, **settings)
        assert killed, "the render finished before a worker could be killed"
        assert img.tobytes() == local.tobytes()
        client.wait_for_workers(2, timeout=60)
        pids_after = set(client.run(os.getpid).values())
        assert killed[0] not in pids_after and len(pids_after) == 2  # the nanny replaced it


def _wait_for(path, proc, seconds=60):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if os.path.exists(path) and os.path.getsize(path) > 0:
            return json.loads(open(path).read())["address"]
        if proc.poll() is not None:
            raise RuntimeError(f"dask scheduler exited with {proc.returncode}")
        time.sleep(0.2)
    raise TimeoutError("the dask scheduler did not start")


def test_separate_scheduler_and_worker_processes_and_the_cli_dask_flag(scene, whitted_scene_path,
                                                                        tmp_path):
    sched_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen(
        dask + ["--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0",
                "--scheduler-file", str(sched_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        address = _wait_for(sched_file, scheduler)
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
             "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            img = wd.render(scene, client, tile_size=16, **SETTINGS)
            assert img.tobytes() == scene.render(**SETTINGS).tobytes()
        # The console script's --dask path writes the same file as a local render, with the
        # sampling flags handed to the workers (a filter radius other than the default too).
        out_local, out_dask = tmp_path / "local.pfm", tmp_path / "dask.pfm"
        base = [console_script(), "render", str(whitted_scene_path), "--size", "80x45",
                "--spp", "4", "--sampler", "halton", "--filter", "mitchell:1.5", "--aov", "depth"]
        r = subprocess.run(base + ["-o", str(out_local)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        d = subprocess.run(base + ["-o", str(out_dask), "--dask", address, "--dask-tile-size", "20"],
                           capture_output=True, text=True, timeout=120)
        assert d.returncode == 0, d.stderr
        assert out_dask.read_bytes() == out_local.read_bytes()
        # The summary's ray counts, added up from the tiles developed on the workers.
        counts = [re.search(r"\(camera \d+, shadow \d+, reflection \d+, refraction \d+\)",
                            p.stdout + p.stderr) for p in (r, d)]
        assert counts[0] and counts[1], (r.stderr, d.stderr)
        assert counts[0].group(0) == counts[1].group(0)
        assert (tmp_path / "dask.depth.pfm").read_bytes() == (tmp_path / "local.depth.pfm").read_bytes()
    finally:
        for p in (worker, scheduler):
            if p is not None:
                p.terminate()
        for p in (worker, scheduler):
            if p is not None:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
