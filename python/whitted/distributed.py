"""Rendering on a Dask cluster: the same image as :meth:`whitted.Scene.render`, byte for byte.

    >>> from dask.distributed import Client
    >>> import whitted, whitted.distributed
    >>> client = Client("tcp://127.0.0.1:8786")
    >>> img = whitted.distributed.render(whitted.load("scenes/whitted_1980.toml"), client,
    ...                                  width=1920, height=1080)

How: the scene is scattered to the workers once (it pickles to its description, which each
worker rebuilds once); one task renders each tile into a :class:`whitted.Partial`; the partials
are merged in a tree of tasks; a last task develops the result with the local render's own
assemble step, which adds the sums and divides. Because every pixel is a pure function of
(scene, settings, pixel), neither the tiling, the scheduling nor a worker dying and its
tasks being recomputed changes a byte.

Threads: each task renders its tile on ``threads`` renderer threads (default 1), so a worker with
``--nthreads T`` uses T cores; start workers so that workers x threads does not exceed the cores.

Dask is imported only when these functions run (``pip install whitted[dask]``).
"""

from __future__ import annotations

import uuid
from typing import Any, Callable, List, Mapping, Optional, Sequence

from . import Partial, Scene, _progress_callback, _settings

__all__ = ["render", "render_partial"]

#: How many partials one merge task combines. Tiles do not overlap, so merging does not shrink
#: the data; each level of the tree re-sends the whole image, and a wide tree has few levels.
MERGE_FAN_IN = 32


def _render_tile(scene: Scene, settings: dict, rect) -> Partial:
    return scene.render_tiles([rect], **settings)


def _merge(*partials: Partial) -> Partial:
    return Partial.merge_all(list(partials))


def _develop(partial: Partial):
    color, extra, _stats = partial.develop()
    return color, extra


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


def _frames_roots(client, frames: Sequence[Mapping[str, Any]], tile_size: int, progress) -> list:
    """Submits every frame and returns the futures of their merged partials (when reporting
    progress, after every tile task has finished)."""
    from dask.distributed import as_completed

    scenes = {}
    for f in frames:
        scenes.setdefault(id(f["scene"]), f["scene"])
    # One scatter per distinct scene, to every worker: the tasks then find it locally, and a
    # replacement worker fetches it from a peer.
    scattered = {k: client.scatter(s, broadcast=True, hash=False) for k, s in scenes.items()}
    run = uuid.uuid4().hex[:12]
    all_leaves, roots = [], []
    for n, f in enumerate(frames):
        settings = _settings({k: v for k, v in f.items() if k != "scene"})
        settings["tile_size"] = tile_size
        settings.setdefault("threads", 1)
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
    callback, bar = _progress_callback(progress)
    try:
        roots = _frames_roots(client, frame_list, tile_size, callback)
    finally:
        if bar is not None:
            bar.close()
    # Develop where the merged tiles are: the developed image is smaller than the sums, and NumPy
    # arrays travel without an extra encoding step.
    developed = client.gather([client.submit(_develop, r, key=f"whitted-develop-{r.key}") for r in roots])
    images = []
    for f, (color, extra) in zip(frame_list, developed):
        images.append({"color": color, **extra} if f.get("aovs") else color)
    return images[0] if single else images
