"""Whether a large render fits a cluster of small workers.

    python benches/dask_memory.py {tiles,tree} [--scene scenes/whitted_1980.toml]
        [--size 4096x4096] [--memory-limit 600MB] [--tile-size 128] [--filter box]

  tiles  whitted.distributed.render: each tile rendered with its halo and developed in its own
         task; the client copies the developed tiles into the image.
  tree   the tiles merged in render_partial's tree of tasks, then developed where the root lies:
         what whitted.distributed.render did before 2026-12-22 (kept here for the comparison).

Two worker processes x 1 thread on 127.0.0.1, each with Dask's memory limit (the nanny restarts
a worker that passes 95% of it). Prints whether the render finished, its time, and the client's
peak resident memory; a finished image is checked against the local render, byte for byte.
"""

from __future__ import annotations

import argparse
import logging
import resource
import time
import warnings

import whitted
import whitted.distributed as wd
from dask.distributed import Client, LocalCluster


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["tiles", "tree"])
    ap.add_argument("--scene", default="scenes/whitted_1980.toml")
    ap.add_argument("--size", default="4096x4096")
    ap.add_argument("--memory-limit", default="600MB")
    ap.add_argument("--tile-size", type=int, default=128)
    ap.add_argument("--filter", default="box")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    # Distributed's warnings about the restarted worker are the expected outcome of `tree`.
    warnings.filterwarnings("ignore")
    logging.disable(logging.INFO)
    scene = whitted.load(args.scene)
    settings = dict(width=width, height=height, filter=args.filter)
    with LocalCluster(n_workers=2, threads_per_worker=1, memory_limit=args.memory_limit,
                      host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        start = time.time()
        try:
            if args.mode == "tiles":
                img = wd.render(scene, client, tile_size=args.tile_size, **settings)
            else:
                frame = [{"scene": scene, **settings}]
                root = wd._frames_roots(client, frame, args.tile_size, None)[0]
                img = client.submit(lambda p: p.develop()[0], root).result()
        except Exception as e:  # the render's failure is the measurement
            print(f"{args.mode}: failed after {time.time() - start:.1f} s: "
                  f"{type(e).__name__}: {str(e)[:200]}")
            return
        elapsed = time.time() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    same = img.tobytes() == scene.render(**settings).tobytes()
    print(f"{args.mode}: finished in {elapsed:.1f} s, {width}x{height}, client peak RSS "
          f"{peak_mb:.0f} MB, byte-identical to the local render: {same}")


if __name__ == "__main__":
    main()
