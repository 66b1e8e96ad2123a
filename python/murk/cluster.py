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
import json
import os
import sys
from typing import Dict, Iterable, List, Optional, Sequence

import numpy as np

from ._murk import Scene, render, write_exr
from .sequence import has_frame_pattern, keep_existing, parse_frames, scene_for_frame, substitute_frame


def _write_text_atomically(path: str, text: str) -> None:
    tmp = os.path.join(os.path.dirname(path) or ".", f".{os.path.basename(path)}.tmp{os.getpid()}")
    try:
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _frame_task(scene_path: str, overrides: List[str], frame: int, output: str, threads: int, passes: bool,
                skip_existing: bool, stats_json: Optional[str] = None) -> Optional[str]:
    out = substitute_frame(output, frame)
    if skip_existing and keep_existing(out):
        return None
    try:
        scene = scene_for_frame(Scene.load(scene_path, overrides), frame)
        r = render(scene, threads=threads, passes=passes)
        r.write_exr(out)
        if stats_json:
            _write_text_atomically(substitute_frame(stats_json, frame), r.stats_json)
        return None
    except Exception as e:  # noqa: BLE001 - reported per frame
        return str(e)


def render_frames(client, scene_path: str, frames: Iterable[int], output: str, *, overrides: Sequence[str] = (),
                  threads: int = 0, passes: bool = False, skip_existing: bool = False,
                  stats_json: Optional[str] = None) -> Dict[int, Optional[str]]:
    """One task per frame; returns frame -> error message (None when it rendered).

    skip_existing keeps outputs that read back as finished images (a truncated
    or corrupt file, or a checkpoint, is rendered again). stats_json: a path
    (with a frame pattern for several frames) for each frame's statistics, as
    ``murk render --stats-json`` writes them.
    """
    frames = list(frames)
    if len(frames) > 1 and not has_frame_pattern(output):
        raise ValueError(f"output {output!r} needs a frame pattern (#### or %04d) for several frames")
    if stats_json and len(frames) > 1 and not has_frame_pattern(stats_json):
        raise ValueError(f"stats_json {stats_json!r} needs a frame pattern (#### or %04d) for several frames")
    scene_path = os.path.abspath(scene_path)
    output = os.path.abspath(output)
    stats_json = os.path.abspath(stats_json) if stats_json else None
    futures = [client.submit(_frame_task, scene_path, list(overrides), f, output, threads, passes, skip_existing,
                             stats_json, pure=False, key=f"murk-frame-{f}-{os.getpid()}-{id(frames)}")
               for f in frames]
    return dict(zip(frames, client.gather(futures)))


# Statistics that describe the frame, not the pixels of a tile: every tile
# loads the same media and traces the same photon maps (same seed), so one
# tile's value is the frame's.
_PER_FRAME = ("media_memory_bytes", "passes", "passes_discarded")


def merge_stats(texts: Sequence[str]) -> str:
    """The statistics of one frame rendered as tiles, from each tile's stats JSON.

    Counts of per-pixel work (samples, rays, march steps, ...) add up; the
    photon maps' and media's statistics (the same in every tile) are one
    tile's; maxima, times, memory and thread counts are the largest tile's,
    except samples_per_second, which is all samples over all tiles' render
    time. Distributions combine count, sum, min and max.
    """
    docs = [json.loads(t) for t in texts]
    out = {"format": "murk-stats", "version": docs[0].get("version", 1), "tiles": len(docs), "stats": {}}
    for name, first in docs[0]["stats"].items():
        items = [d["stats"][name] for d in docs if name in d["stats"]]
        m = {k: v for k, v in first.items() if k not in ("value", "count", "mean", "min", "max", "sum")}
        if first["kind"] == "distribution":
            count = sum(i["count"] for i in items)
            total = sum(i["sum"] for i in items if i["sum"] is not None)
            lows = [i["min"] for i in items if i["count"] and i["min"] is not None]
            highs = [i["max"] for i in items if i["count"] and i["max"] is not None]
            m.update(count=count, mean=(total / count if count else 0), min=min(lows, default=0),
                     max=max(highs, default=0), sum=total)
        else:
            vals = [i["value"] for i in items if i["value"] is not None]
            per_pixel = (first["kind"] == "sum" and first.get("deterministic", False)
                         and not name.startswith("photons.") and name not in _PER_FRAME)
            m["value"] = (sum(vals) if per_pixel else max(vals)) if vals else None
        out["stats"][name] = m
    st = out["stats"]
    if "samples_per_second" in st and "samples" in st and "render_seconds" in st:
        secs = sum(d["stats"]["render_seconds"]["value"] or 0 for d in docs)
        st["samples_per_second"]["value"] = st["samples"]["value"] / secs if secs > 0 else 0
    return json.dumps(out, indent=1)


def _stats_header(stats_json: str) -> Dict[str, str]:
    """murk:stats:* header attributes of merged statistics, formatted as the CLI writes them."""
    def fmt(v, integer):
        if v is None:
            return "nan"
        return str(int(v)) if integer else f"{v:.6g}"
    md = {}
    for name, s in json.loads(stats_json)["stats"].items():
        if s["kind"] == "distribution":
            for k in ("count", "max", "mean", "min", "sum"):
                md[f"murk:stats:{name}_{k}"] = fmt(s[k], s["integer"] and k != "mean")
        else:
            md[f"murk:stats:{name}"] = fmt(s["value"], s["integer"])
    return md


def _tile_task(scene_dict: dict, base_dir: str, crop: Sequence[int], threads: int):
    scene = Scene.from_dict(scene_dict, base_dir=base_dir)
    r = render(scene, threads=threads, crop=tuple(crop))
    x0, y0, x1, y1 = crop
    return crop, r.beauty[y0:y1, x0:x1].copy(), r.alpha[y0:y1, x0:x1].copy(), r.metadata, r.stats_json


def render_tiles(client, scene: Scene, *, tile: int = 128, threads: int = 0, with_stats: bool = False):
    """Render one frame as tiles on the cluster; returns (beauty, alpha, metadata).

    with_stats: return (beauty, alpha, metadata, stats_json) instead, the
    tiles' statistics merged by merge_stats.
    """
    w, h = scene.resolution
    crops = [(x, y, min(w, x + tile), min(h, y + tile)) for y in range(0, h, tile) for x in range(0, w, tile)]
    d, base = scene.to_dict(), scene.base_dir
    futures = [client.submit(_tile_task, d, base, c, threads, pure=False) for c in crops]
    beauty = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.float32)
    metadata = {}
    stats = []
    for crop, b, a, meta, st in client.gather(futures):
        x0, y0, x1, y1 = crop
        beauty[y0:y1, x0:x1] = b
        alpha[y0:y1, x0:x1] = a
        metadata = meta
        stats.append(st)
    merged = merge_stats(stats)
    metadata = dict(metadata, **_stats_header(merged))
    if with_stats:
        return beauty, alpha, metadata, merged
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
    ap.add_argument("--stats-json", help="also write the statistics as JSON (#### follows --frames)")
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
                                   threads=args.threads, passes=args.passes, skip_existing=args.skip_existing,
                                   stats_json=args.stats_json)
            failed = [f for f, e in status.items() if e]
            for f in failed:
                print(f"murk: error: frame {f}: {status[f]}", file=sys.stderr)
            if not args.quiet or failed:
                print(f"murk: {len(status) - len(failed)} frames done on the cluster, {len(failed)} failed", file=sys.stderr)
            return 1 if failed else 0
        if args.skip_existing and keep_existing(args.output):
            if not args.quiet:
                print(f"murk: skipping {args.output}: it exists", file=sys.stderr)
            return 0
        scene = Scene.load(args.scene, overrides)
        beauty, alpha, metadata, stats = render_tiles(client, scene, tile=args.tile, threads=args.threads,
                                                      with_stats=True)
        write_exr(args.output, beauty, alpha=alpha, metadata=metadata)
        if args.stats_json:
            _write_text_atomically(args.stats_json, stats)
        if not args.quiet:
            print(f"murk: wrote {args.output} from {-(-scene.resolution[0] // args.tile) * -(-scene.resolution[1] // args.tile)} tiles", file=sys.stderr)
        return 0


if __name__ == "__main__":
    # Run the copy imported as murk.cluster, so tasks pickle by reference
    # (functions of __main__ would be pickled by value, with the extension).
    from murk.cluster import main as _main
    sys.exit(_main())
