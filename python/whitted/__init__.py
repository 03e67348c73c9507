"""whitted: a recursive (Whitted-style) ray tracer, from Python.

    >>> import whitted
    >>> scene = whitted.load("scenes/whitted_1980.toml")
    >>> img = scene.render(width=320, height=180)      # (180, 320, 3) float32, linear radiance
    >>> whitted.save("out.png", img)                    # or .exr / .pfm

Rendering releases the GIL for its whole duration. Images are NumPy arrays whose memory was
allocated by the renderer and handed over without a copy. ``whitted.distributed`` renders the same
image on a Dask cluster, byte for byte, whatever the sampler and filter. ``trace_pixel`` returns
the ray tree of one pixel as plain Python objects.
"""

from __future__ import annotations

import operator
import os
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _whitted
from ._whitted import Partial, SceneError, __version__

__all__ = [
    "trace_pixel",
    "Scene",
    "SceneError",
    "Partial",
    "ImageView",
    "load",
    "render",
    "render_tile",
    "merge",
    "develop",
    "to_srgb8",
    "save",
    "read",
    "show",
    "__version__",
]

Rect = Tuple[int, int, int, int]
Progress = Union[None, bool, Callable[[int, int], Any]]

#: The keyword arguments of :meth:`Scene.render`, which mirror ``RenderConfig``'s fields.
SETTINGS = (
    "width",
    "height",
    "max_depth",
    "min_weight",
    "seed",
    "threads",
    "tile_size",
    "aovs",
    "fresnel",
    "shadows",
    "spp",
    "sampler",
    "filter",
    "adaptive",
)


def _settings(kwargs: Mapping[str, Any]) -> dict:
    unknown = set(kwargs) - set(SETTINGS)
    if unknown:
        raise TypeError(f"unknown render setting(s): {', '.join(sorted(unknown))}")
    out = {k: v for k, v in kwargs.items() if v is not None}
    if isinstance(out.get("aovs"), str):
        out["aovs"] = [a.strip() for a in out["aovs"].split(",") if a.strip()]
    return out


def _progress_callback(progress: Progress,
                       unit: str = "px") -> Tuple[Optional[Callable[[int, int], Any]], Any]:
    """A callback for the renderer and the bar (counting ``unit``s) to close afterwards, if any."""
    if progress is None or progress is False:
        return None, None
    if progress is True:
        from tqdm.auto import tqdm  # notebook-aware: a widget in Jupyter, text elsewhere

        bar = tqdm(total=None, unit=unit, unit_scale=True, desc="render")

        def update(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return update, bar
    if callable(progress):
        return progress, None
    raise TypeError("progress must be None, a bool, or a callable(done, total)")


class Scene:
    """A loaded scene. Make one with :func:`load`, :meth:`from_toml` or :meth:`from_dict`.

    Scenes pickle to their description (the TOML text and its path), so Dask can send them to
    workers, which rebuild them with meshes found relative to the same path.
    """

    __slots__ = ("_native",)

    def __init__(self, native: _whitted.Scene) -> None:
        self._native = native

    @classmethod
    def from_file(cls, path: Union[str, os.PathLike]) -> "Scene":
        """Loads the scene file at ``path``."""
        return cls(_whitted.Scene.from_file(os.fspath(path)))

    @classmethod
    def from_toml(cls, source: str, path: Union[str, os.PathLike, None] = None) -> "Scene":
        """Loads a scene from TOML text; ``path`` names it in errors and anchors mesh paths."""
        return cls(_whitted.Scene.from_toml(source, None if path is None else os.fspath(path)))

    @classmethod
    def from_dict(cls, desc: Mapping[str, Any], path: Union[str, os.PathLike, None] = None) -> "Scene":
        """Loads a scene from a dict shaped like the TOML format (see docs/scene-format.md)."""
        return cls(_whitted.Scene.from_dict(dict(desc), None if path is None else os.fspath(path)))

    @property
    def source(self) -> str:
        """The TOML text of the scene."""
        return self._native.source

    @property
    def path(self) -> str:
        """The file it came from, or ``<string>`` / ``<dict>``."""
        return os.fspath(self._native.path)

    @property
    def settings(self) -> dict:
        """The scene's own render settings (its ``[render]`` table)."""
        return self._native.settings

    @property
    def material_names(self) -> list:
        return self._native.material_names

    def config(self, **settings: Any) -> dict:
        """The validated settings a render with these keyword arguments would use."""
        return self._native.config(_settings(settings))

    def render(
        self,
        *,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_depth: Optional[int] = None,
        min_weight: Optional[float] = None,
        seed: Optional[int] = None,
        threads: Optional[int] = None,
        tile_size: Optional[int] = None,
        aovs: Union[None, str, Sequence[str]] = None,
        fresnel: Optional[str] = None,
        shadows: Optional[str] = None,
        spp: Optional[int] = None,
        sampler: Optional[str] = None,
        filter: Optional[str] = None,
        adaptive: Union[None, bool, float, str] = None,
        progress: Progress = None,
    ) -> Any:
        """Renders the image with the GIL released.

        Returns an (H, W, 3) float32 array of linear radiance; with ``aovs`` (some of "depth",
        "normal", "albedo", "rays", "samples", "ao") a dict holding "color" and each AOV instead
        ("ao": ambient occlusion at the first hit, with the scene's AO settings).
        ``spp``, ``sampler``, ``filter`` (``"KIND[:RADIUS]"``) and ``adaptive``
        (``"THRESHOLD[:MAXDEPTH]"``, a threshold, or False) mean what ``whitted render``'s flags
        of the same names mean. ``None`` keeps the scene's setting. ``progress`` is a callable ``(done_pixels, total_pixels)`` or
        ``True`` for a tqdm bar (a widget in notebooks).
        """
        s = _settings(dict(width=width, height=height, max_depth=max_depth, min_weight=min_weight,
                           seed=seed, threads=threads, tile_size=tile_size, aovs=aovs,
                           fresnel=fresnel, shadows=shadows, spp=spp, sampler=sampler,
                           filter=filter, adaptive=adaptive))
        callback, bar = _progress_callback(progress)
        try:
            color, extra, _stats = self._native.render(s, callback)
        finally:
            if bar is not None:
                bar.close()
        if s.get("aovs"):
            return {"color": color, **extra}
        return color

    def tiles(self, **settings: Any) -> list:
        """The image's tiles ``(x0, y0, x1, y1)`` under these settings (their ``tile_size``)."""
        return self._native.tiles(_settings(settings))

    def halo(self, rect: Rect, **settings: Any) -> list:
        """The pixels outside tile ``rect`` whose samples reach into it through the filter, as up
        to four rectangles: render them with it and :meth:`Partial.develop_region` finishes the
        tile alone."""
        return self._native.halo(tuple(rect), _settings(settings))

    def render_tiles(self, rects: Optional[Iterable[Rect]] = None, **settings: Any) -> Partial:
        """Renders some tiles (all when ``rects`` is None) into a :class:`Partial`."""
        return self._native.render_tiles(_settings(settings), None if rects is None else list(rects))

    def trace_pixel(self, x: int, y: int, **settings: Any) -> dict:
        """The ray tree of pixel (x, y): see :func:`trace_pixel`."""
        return trace_pixel(self, x, y, **settings)

    def preview(self, width: int = 320) -> "ImageView":
        """A small render, shown as a picture in notebooks."""
        s = self.settings
        height = max(1, round(width * s["height"] / s["width"]))
        return ImageView(self.render(width=width, height=height))

    def _repr_png_(self) -> bytes:
        return self.preview()._repr_png_()

    def __reduce__(self):
        return (Scene.from_toml, (self.source, self.path))

    def __repr__(self) -> str:
        return repr(self._native)


class ImageView:
    """A linear image that shows itself as a PNG in Jupyter (``_repr_png_``)."""

    __slots__ = ("image",)

    def __init__(self, image: Any) -> None:
        self.image = _as_image(image)

    def _repr_png_(self) -> bytes:
        return _whitted.png_bytes(self.image)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return self.image if dtype is None else self.image.astype(dtype)

    def __repr__(self) -> str:
        h, w, _ = self.image.shape
        return f"ImageView({w}x{h})"


def _as_image(img: Any) -> np.ndarray:
    if isinstance(img, ImageView):
        return img.image
    arr = np.asarray(img)
    if arr.dtype.kind in "biu" and arr.dtype != np.uint8:
        raise TypeError(
            f"expected a linear float image (or 8-bit sRGB codes as uint8); got {arr.dtype}: "
            "divide by the largest code and decode its transfer curve first"
        )
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"expected an image of shape (H, W, 3); got {arr.shape}")
    if arr.dtype == np.uint8:
        # 8-bit codes (what to_srgb8 returns, or an image read by another library) are sRGB, not
        # radiance: taken as radiance, every code above 1 had saved as white. They are decoded
        # by the table 8-bit textures go through.
        return _whitted.from_srgb8(np.ascontiguousarray(arr))
    return np.ascontiguousarray(arr, dtype=np.float32)


def load(path: Union[str, os.PathLike]) -> Scene:
    """Loads the scene file at ``path``; a bad one raises :class:`SceneError` with its location."""
    return Scene.from_file(path)


def render(scene: Scene, **kwargs: Any) -> Any:
    """``scene.render(**kwargs)``."""
    return scene.render(**kwargs)


def render_tile(scene: Scene, rect: Rect, **settings: Any) -> Partial:
    """Renders the one tile ``rect = (x0, y0, x1, y1)`` into a :class:`Partial`."""
    return scene.render_tiles([rect], **settings)


def merge(partials: Iterable[Partial]) -> Partial:
    """One partial holding the tiles of all of ``partials`` (parts of the same render)."""
    parts = list(partials)
    if not parts:
        raise ValueError("merge() needs at least one partial")
    return parts[0] if len(parts) == 1 else Partial.merge_all(parts)


def develop(partials: Union[Partial, Iterable[Partial]], *, aovs: bool = False) -> Any:
    """Adds the tiles' sums and divides: the finished (H, W, 3) image (a dict with AOVs if
    ``aovs``). The parts must cover every pixel exactly once."""
    p = partials if isinstance(partials, Partial) else merge(partials)
    color, extra, _stats = p.develop()
    return {"color": color, **extra} if aovs else color


def to_srgb8(img: Any) -> np.ndarray:
    """The exact sRGB encoding of a linear image, clamped: (H, W, 3) uint8."""
    return _whitted.to_srgb8(_as_image(img))


def save(path: Union[str, os.PathLike], img: Any, *, exr_float: bool = False) -> None:
    """Writes a linear image as PNG (8-bit sRGB), EXR (half floats, or 32-bit with
    ``exr_float``) or PFM, chosen by the extension; the same writer as the command line.

    A uint8 array is taken as 8-bit sRGB codes (such as :func:`to_srgb8` returns) and decoded
    first, so a PNG holds the same codes; other integer arrays are refused."""
    _whitted.save(os.fspath(path), _as_image(img), exr_float)


def read(path: Union[str, os.PathLike]) -> np.ndarray:
    """Reads a PNG, EXR or PFM file as a linear (H, W, 3) float32 image."""
    return _whitted.read(os.fspath(path))


def show(img: Any) -> ImageView:
    """Wraps an image so that Jupyter displays it."""
    return ImageView(img)


def trace_pixel(scene: "Scene", x: int, y: int, **settings: Any) -> dict:
    """The ray tree of pixel (x, y) as plain Python objects (dicts, lists, floats, strings).

    The structure is the JSON schema ``whitted-ray-tree`` of ``whitted tree --json``
    (docs/ray-tree.md): ``samples`` holds one tree per camera sample, each with its ``nodes`` (every
    camera, reflected and transmitted ray with its hit, Fresnel interface, weights, stop reason,
    shadow rays and contribution) and its ``radiance``, which the contributions sum to. ``settings``
    are the render settings of :meth:`Scene.render` (``width``, ``height``, ``max_depth``...).
    """
    import json

    # Whole numbers only (1.5 is not a pixel; int() would have truncated it), and not negative
    # (the extension's unsigned conversion said only "out of range integral type conversion").
    x, y = operator.index(x), operator.index(y)
    if x < 0 or y < 0:
        raise ValueError(f"pixel {x},{y} is outside the image (columns and rows count from 0)")
    text = scene._native.trace_pixel_json(x, y, _settings(settings))
    return json.loads(text)
