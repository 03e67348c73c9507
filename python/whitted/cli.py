"""The ``whitted`` console script: the Rust command line, plus ``render --dask ADDRESS``.

Every subcommand and flag is the Rust binary's own (the same parser runs, inside the extension).
``--dask tcp://HOST:PORT`` on ``whitted render`` renders the tiles on that Dask scheduler's
workers instead of locally; the files written are identical.
"""

from __future__ import annotations

import sys
from typing import List, Optional, Sequence

from . import _whitted

DASK_HELP = """
Python front end:
      --dask <ADDRESS>  Render on the Dask scheduler at ADDRESS (e.g. tcp://127.0.0.1:8786);
                        the image is identical to a local render
      --dask-tile-size <N>  Tile side of the Dask tasks [default: 128]
"""


def _take_option(argv: List[str], name: str) -> Optional[str]:
    """Removes ``name VALUE`` or ``name=VALUE`` from argv and returns VALUE."""
    for i, a in enumerate(argv):
        if a == name:
            if i + 1 >= len(argv):
                raise SystemExit(f"error: {name} needs a value")
            value = argv[i + 1]
            del argv[i : i + 2]
            return value
        if a.startswith(name + "="):
            del argv[i]
            return a[len(name) + 1 :]
    return None


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv if argv is None else argv)
    args[0:1] = ["whitted"]
    sub = args[1] if len(args) > 1 else None
    address = _take_option(args, "--dask")
    tile_size = _take_option(args, "--dask-tile-size")
    if sub == "render" and any(a in ("-h", "--help") for a in args):
        sys.stdout.flush()
        code = _whitted.main(args)
        sys.stdout.write(DASK_HELP)
        return code
    if address is None:
        if tile_size is not None:
            print("error: --dask-tile-size needs --dask", file=sys.stderr)
            return 2
        return _whitted.main(args)
    if sub != "render":
        print("error: --dask applies to `whitted render` only", file=sys.stderr)
        return 2
    try:
        ts = int(tile_size) if tile_size is not None else 128
    except ValueError:
        print(f"error: --dask-tile-size expects a number, found `{tile_size}`", file=sys.stderr)
        return 2

    from dask.distributed import Client

    from . import distributed

    try:
        client = Client(address, timeout="30s")
    except (OSError, ValueError) as e:
        # Not a traceback: an unreachable or malformed address is the user's to fix.
        print(f"error: cannot reach the Dask scheduler at {address}: {e}", file=sys.stderr)
        return 1
    with client:

        def hook(scene, settings, progress):
            settings = dict(settings)
            settings.pop("tile_size", None)
            return distributed.render_developed(scene, client, tile_size=ts, progress=progress,
                                                **settings)

        return _whitted.main(args, hook)


if __name__ == "__main__":
    sys.exit(main())
