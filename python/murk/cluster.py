"""Rendering on a Dask distributed cluster: frames, or one large frame by tiles.

Workers must be able to ``import murk`` and must see the scene files and VDBs
at the paths given (a shared filesystem, as on a render farm). Results equal
the single-machine render: every pixel depends only on the scene and seed.

    from dask.distributed import Client
    import murk.cluster
    client = Client("tcp://farm:8786")
    murk.cluster.render_frames(client, "shot.json", range(1001, 1101), "out/shot.####.exr")
    image = murk.cluster.render_tiles(client, murk.Scene.load("still.json"), tile=128)

From the command line: ``murk render SCENE -o OUT --scheduler tcp://HOST:PORT``
(with ``--frames`` for a sequence, otherwise the frame is split in tiles).
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Dict, Iterable, List, Optional, Sequence

import numpy as np

from ._murk import Scene, render, write_exr
from .sequence import has_frame_pattern, parse_frames, scene_for_frame, substitute_frame


def _frame_task(scene_path: str, overrides: List[str], frame: int, output: str, threads: int, passes: bool,
                skip_existing: bool) -> Optional[str]:
    out = substitute_frame(output, frame)
    if skip_existing and os.path.exists(out):
        return None
    try:
        scene = scene_for_frame(Scene.load(scene_path, overrides), frame)
        render(scene, threads=threads, passes=passes).write_exr(out)
        return None
    except Exception as e:  # noqa: BLE001 - reported per frame
        return str(e)


def render_frames(client, scene_path: str, frames: Iterable[int], output: str, *, overrides: Sequence[str] = (),
                  threads: int = 0, passes: bool = False, skip_existing: bool = False) -> Dict[int, Optional[str]]:
    """One task per frame; returns frame -> error message (None when it rendered)."""
    frames = list(frames)
    if len(frames) > 1 and not has_frame_pattern(output):
        raise ValueError(f"output {output!r} needs a frame pattern (#### or %04d) for several frames")
    scene_path = os.path.abspath(scene_path)
    output = os.path.abspath(output)
    futures = [client.submit(_frame_task, scene_path, list(overrides), f, output, threads, passes, skip_existing,
                             pure=False, key=f"murk-frame-{f}-{os.getpid()}-{id(frames)}") for f in frames]
    return dict(zip(frames, client.gather(futures)))


def _tile_task(scene_dict: dict, base_dir: str, crop: Sequence[int], threads: int):
    scene = Scene.from_dict(scene_dict, base_dir=base_dir)
    r = render(scene, threads=threads, crop=tuple(crop))
    x0, y0, x1, y1 = crop
    return crop, r.beauty[y0:y1, x0:x1].copy(), r.alpha[y0:y1, x0:x1].copy(), r.metadata


def render_tiles(client, scene: Scene, *, tile: int = 128, threads: int = 0):
    """Render one frame as tiles on the cluster; returns (beauty, alpha, metadata)."""
    w, h = scene.resolution
    crops = [(x, y, min(w, x + tile), min(h, y + tile)) for y in range(0, h, tile) for x in range(0, w, tile)]
    d, base = scene.to_dict(), scene.base_dir
    futures = [client.submit(_tile_task, d, base, c, threads, pure=False) for c in crops]
    beauty = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.float32)
    metadata = {}
    for crop, b, a, meta in client.gather(futures):
        x0, y0, x1, y1 = crop
        beauty[y0:y1, x0:x1] = b
        alpha[y0:y1, x0:x1] = a
        metadata = meta
    return beauty, alpha, metadata


def main(argv: Optional[List[str]] = None) -> int:
    """``python -m murk.cluster render SCENE -o OUT --scheduler ADDR [...]`` (what ``murk render --scheduler`` runs)."""
    ap = argparse.ArgumentParser(prog="murk render --scheduler", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=["render"])
    ap.add_argument("scene")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--scheduler", required=True, help="Dask scheduler address, e.g. tcp://HOST:8786")
    ap.add_argument("--frames")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--threads", type=int, default=0, help="threads per task on each worker")
    ap.add_argument("--set", action="append", default=[], dest="overrides")
    ap.add_argument("--skip-existing", action="store_true")
    ap.add_argument("--passes", action="store_true")
    ap.add_argument("--tile", type=int, default=128, help="tile size when one frame is split across workers")
    ap.add_argument("-q", "--quiet", action="store_true")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    overrides = list(args.overrides)
    if args.spp is not None:
        overrides.append(f"render.spp={args.spp}")
    if args.seed is not None:
        overrides.append(f"render.seed={args.seed}")
    from dask.distributed import Client
    with Client(args.scheduler) as client:
        if args.frames:
            status = render_frames(client, args.scene, parse_frames(args.frames), args.output, overrides=overrides,
                                   threads=args.threads, passes=args.passes, skip_existing=args.skip_existing)
            failed = [f for f, e in status.items() if e]
            for f in failed:
                print(f"murk: error: frame {f}: {status[f]}", file=sys.stderr)
            if not args.quiet or failed:
                print(f"murk: {len(status) - len(failed)} frames done on the cluster, {len(failed)} failed", file=sys.stderr)
            return 1 if failed else 0
        scene = Scene.load(args.scene, overrides)
        beauty, alpha, metadata = render_tiles(client, scene, tile=args.tile, threads=args.threads)
        write_exr(args.output, beauty, alpha=alpha, metadata=metadata)
        if not args.quiet:
            print(f"murk: wrote {args.output} from {-(-scene.resolution[0] // args.tile) * -(-scene.resolution[1] // args.tile)} tiles", file=sys.stderr)
        return 0


if __name__ == "__main__":
    # Run the copy imported as murk.cluster, so tasks pickle by reference
    # (functions of __main__ would be pickled by value, with the extension).
    from murk.cluster import main as _main
    sys.exit(_main())
