"""Rendering on a Dask cluster: the same image as :meth:`whitted.Scene.render`, byte for byte.

    >>> from dask.distributed import Client
    >>> import whitted, whitted.distributed
    >>> client = Client("tcp://127.0.0.1:8786")
    >>> img = whitted.distributed.render(whitted.load("scenes/whitted_1980.toml"), client,
    ...                                  width=1920, height=1080)

How: the scene is scattered to the workers once (it pickles to its description, which each
worker rebuilds once); one task per tile renders it, and apart from it the pixels around it whose
samples the filter spreads into it (:meth:`whitted.Scene.halo`; none with the default box
filter), adds their sums over the tile and divides, with the code that finishes a local render
(:meth:`whitted.Partial.develop_region`); the client copies each developed tile into the image
as it arrives. No task holds more than its tile, and no worker the whole image's film, so the
largest image a cluster can render is bounded by the client's memory for the finished image.
The price of a filter wider than a pixel is tracing the halo's samples twice, (1 + 2r/t)² − 1
of the work for a reach of r pixels and tiles of t (6% for Mitchell's 2 pixels and 128-pixel
tiles). Because every pixel is a pure function of (scene, settings, pixel), neither the tiling,
the scheduling nor a worker dying and its tasks being recomputed changes a byte.
(:func:`render_partial`, which returns the tiles themselves, merges them in a tree of tasks.)

Threads: each task renders its tile on ``threads`` renderer threads (default 1), so a worker with
``--nthreads T`` uses T cores; start workers so that workers x threads does not exceed the cores.

Dask is imported only when these functions run (``pip install whitted[dask]``).
"""

from __future__ import annotations

import uuid
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import Partial, Scene, _progress_callback, _settings

__all__ = ["render", "render_developed", "render_partial"]

#: How many partials one merge task combines. Tiles do not overlap, so merging does not shrink
#: the data; each level of the tree re-sends the whole image, and a wide tree has few levels.
MERGE_FAN_IN = 32


def _render_tile(scene: Scene, settings: dict, rect) -> Partial:
    return scene.render_tiles([rect], **settings)


def _merge(*partials: Partial) -> Partial:
    return Partial.merge_all(list(partials))


def _render_and_develop_tile(scene: Scene, settings: dict, rect, halo) -> tuple:
    # The tile, and apart from it the pixels around it whose samples reach into it (none with
    # the default box filter), so that its sums are complete: developed here, it sends its
    # colour alone. Only the tile's own rays are counted (`develop_region`).
    return scene.render_tiles([rect, *halo], **settings).develop_region(rect)


def _submit_frame(client, scene_future, scene: Scene, settings: dict, tag: str):
    """Submits one frame's tile tasks and merge tree; returns (leaf futures, root future)."""
    rects = scene.tiles(**settings)
    leaves = [
        client.submit(_render_tile, scene_future, settings, rect, key=f"whitted-tile-{tag}-{i}",
                      retries=2)
        for i, rect in enumerate(rects)
    ]
    level, depth = leaves, 0
    while len(level) > 1:
        depth += 1
        level = [
            client.submit(_merge, *level[i : i + MERGE_FAN_IN], key=f"whitted-merge-{tag}-{depth}-{i}",
                          retries=2)
            for i in range(0, len(level), MERGE_FAN_IN)
        ]
    return leaves, level[0]


def _scatter_scenes(client, frames: Sequence[Mapping[str, Any]]) -> dict:
    """One scatter per distinct scene, to every worker: the tasks then find it locally, and a
    replacement worker fetches it from a peer. Keyed by the scene's ``id``."""
    scenes = {}
    for f in frames:
        scenes.setdefault(id(f["scene"]), f["scene"])
    return {k: client.scatter(s, broadcast=True, hash=False) for k, s in scenes.items()}


def _frame_settings(frame: Mapping[str, Any], tile_size: int) -> dict:
    settings = _settings({k: v for k, v in frame.items() if k != "scene"})
    settings["tile_size"] = tile_size
    settings.setdefault("threads", 1)
    return settings


def _frames_roots(client, frames: Sequence[Mapping[str, Any]], tile_size: int, progress) -> list:
    """Submits every frame and returns the futures of their merged partials (when reporting
    progress, after every tile task has finished)."""
    from dask.distributed import as_completed

    scattered = _scatter_scenes(client, frames)
    run = uuid.uuid4().hex[:12]
    all_leaves, roots = [], []
    for n, f in enumerate(frames):
        settings = _frame_settings(f, tile_size)
        leaves, root = _submit_frame(client, scattered[id(f["scene"])], f["scene"], settings,
                                     f"{run}-{n}")
        all_leaves += leaves
        roots.append(root)
    if progress is not None:
        total = len(all_leaves)
        for done, _ in enumerate(as_completed(all_leaves), 1):
            progress(done, total)
    return roots


def render_partial(
    scene: Scene,
    client,
    *,
    tile_size: int = 128,
    progress: Optional[Callable[[int, int], Any]] = None,
    **settings: Any,
) -> Partial:
    """Renders every tile on the cluster and merges them: a complete :class:`whitted.Partial`.

    ``progress(done_tiles, total_tiles)`` is called on the client as tile tasks finish.
    """
    roots = _frames_roots(client, [{"scene": scene, **settings}], tile_size, progress)
    return roots[0].result()


def render(
    scene: Optional[Scene],
    client=None,
    *,
    tile_size: int = 128,
    frames: Optional[Sequence[Mapping[str, Any]]] = None,
    progress: Any = None,
    **settings: Any,
) -> Any:
    """Renders ``scene`` on the Dask ``client`` (the default client when None).

    Keyword settings are those of :meth:`whitted.Scene.render`. Returns what it returns: an
    (H, W, 3) float32 array, or a dict with "color" and the AOVs when ``aovs`` is given.

    ``frames``, if given, is a sequence of per-frame overrides, e.g.
    ``[{"max_depth": d} for d in range(4)]``; a frame may name its own ``"scene"``. All frames'
    tiles are rendered together and a list of images comes back, one per frame.

    ``progress`` is a callable ``(done_tiles, total_tiles)`` or ``True`` for a tqdm bar.
    """
    if client is None:
        from dask.distributed import get_client

        client = get_client()
    single = frames is None
    base = {"scene": scene, **settings}
    frame_list = [base] if single else [{**base, **f} for f in frames]
    for f in frame_list:
        if not isinstance(f.get("scene"), Scene):
            raise TypeError("each frame needs a whitted.Scene (pass scene= or a frame's 'scene')")
    callback, bar = _progress_callback(progress, unit="tile")
    try:
        images = _render_frames(client, frame_list, tile_size, callback)
    finally:
        if bar is not None:
            bar.close()
    out = [{"color": color, **extra} if f.get("aovs") else color
           for f, (color, extra, _stats) in zip(frame_list, images)]
    return out[0] if single else out


def render_developed(scene: Scene, client, *, tile_size: int = 128,
                     progress: Optional[Callable[[int, int], Any]] = None,
                     **settings: Any) -> Tuple[np.ndarray, Dict[str, np.ndarray], Dict[str, int]]:
    """:func:`render` of one frame, with the rays traced: ``(color, aovs, ray_counts)``, as
    :meth:`whitted.Partial.develop` gives them (what ``whitted render --dask`` writes).
    ``progress(done_tiles, total_tiles)`` is called as tiles arrive."""
    return _render_frames(client, [{"scene": scene, **settings}], tile_size, progress)[0]


def _render_frames(client, frames: Sequence[Mapping[str, Any]], tile_size: int,
                   progress) -> List[Tuple[np.ndarray, Dict[str, np.ndarray], Dict[str, int]]]:
    """Renders and develops the frames tile by tile on the cluster; returns each frame's
    (color, AOVs, ray counts), assembled on the client as the tiles arrive."""
    from dask.distributed import as_completed

    from . import _whitted

    # The client holds every frame's finished image: refused before any work if they cannot fit.
    settings_list = [_frame_settings(f, tile_size) for f in frames]
    cfgs = [f["scene"].config(**s) for f, s in zip(frames, settings_list)]
    need = sum(f["scene"]._native.image_memory(s) for f, s in zip(frames, settings_list))
    if len(frames) == 1:
        what = f"a {cfgs[0]['width']}x{cfgs[0]['height']} render on the cluster (its finished image)"
    else:
        what = f"{len(frames)} frames rendered on the cluster (their finished images)"
    _whitted.check_memory(need, what)
    scattered = _scatter_scenes(client, frames)
    run = uuid.uuid4().hex[:12]
    tasks, where = [], {}
    images: List[Tuple[np.ndarray, Dict[str, np.ndarray], Dict[str, int]]] = []
    for n, (f, settings, cfg) in enumerate(zip(frames, settings_list, cfgs)):
        scene = f["scene"]
        rects = scene.tiles(**settings)
        futures = [client.submit(_render_and_develop_tile, scattered[id(scene)], settings, r,
                                 scene.halo(r, **settings), key=f"whitted-tile-{run}-{n}-{i}",
                                 retries=2)
                   for i, r in enumerate(rects)]
        for fut, rect in zip(futures, rects):
            tasks.append(fut)
            where[fut.key] = (n, rect)
        images.append((np.empty((cfg["height"], cfg["width"], 3), np.float32), {}, {}))
    total = len(tasks)
    if progress is not None:
        progress(0, total)
    for done, (fut, (color, extra, rays)) in enumerate(as_completed(tasks, with_results=True), 1):
        n, (x0, y0, x1, y1) = where[fut.key]
        image, aovs, stats = images[n]
        image[y0:y1, x0:x1] = color
        for kind, count in rays.items():
            stats[kind] = stats.get(kind, 0) + count
        for name, tile in extra.items():
            if name not in aovs:
                h, w = image.shape[:2]
                aovs[name] = np.empty((h, w) + tile.shape[2:], tile.dtype)
            aovs[name][y0:y1, x0:x1] = tile
        fut.release()
        if progress is not None:
            progress(done, total)
    return images
