"""Frame sequences from Python, with the same rules as ``murk render --frames``."""
from __future__ import annotations

import os
import re
import sys
from typing import Dict, Iterable, List, Optional, Union

from ._murk import Scene, render, unfinished_output

_PATTERN = re.compile(r"#+|%(\d*)d")


def has_frame_pattern(s: str) -> bool:
    """True if ``s`` contains ``####`` or ``%04d`` style frame placeholders."""
    return bool(_PATTERN.search(s))


def substitute_frame(pattern: str, frame: int) -> str:
    """Replace every ``####`` (zero-padded to the number of #) or ``%0Nd`` by ``frame``."""
    def repl(m: "re.Match[str]") -> str:
        text = m.group(0)
        width = len(text) if text.startswith("#") else int(m.group(1) or 0)
        return f"{frame:0{width}d}"
    return _PATTERN.sub(repl, pattern)


def parse_frames(spec: str) -> List[int]:
    """``"150-159"``, ``"1-9:2"``, ``"3"`` or ``"1,4,7-9"`` -> list of frames."""
    frames: List[int] = []
    for part in spec.split(","):
        step = 1
        if ":" in part:
            part, s = part.split(":", 1)
            step = int(s)
            if step <= 0:
                raise ValueError(f"--frames {spec!r}: step must be positive")
        if "-" in part[1:]:
            i = part.index("-", 1)
            a, b = int(part[:i]), int(part[i + 1:])
            if b < a:
                raise ValueError(f"--frames {spec!r}: range end before its start")
            frames.extend(range(a, b + 1, step))
        else:
            frames.append(int(part))
    return frames


def scene_for_frame(scene: Scene, frame: int) -> Scene:
    """A copy of ``scene`` whose VDB and mesh paths have the frame number filled in."""
    d = scene.to_dict()
    for key in ("media", "shapes"):
        for item in d.get(key, []):
            if isinstance(item.get("file"), str):
                item["file"] = substitute_frame(item["file"], frame)
    return Scene.from_dict(d, base_dir=scene.base_dir)


def keep_existing(out: str) -> bool:
    """--skip-existing: keep an output that reads back as a finished image.

    A file that exists but is truncated, corrupt or a checkpoint is rendered
    again, and stderr says so (as the CLI does).
    """
    if not os.path.exists(out):
        return False
    why = unfinished_output(out)
    if why is None:
        return True
    print(f"murk: {out} exists but is not a complete image ({why}); rendering it again", file=sys.stderr)
    return False


def render_sequence(scene: Union[Scene, str], frames: Iterable[int], output: str, *, threads: int = 0,
                    skip_existing: bool = False, passes: bool = False) -> Dict[int, Optional[str]]:
    """Render ``frames`` to ``output`` (with ``####``); returns frame -> error message or None.

    Gives the same pixels as ``murk render SCENE --frames ... -o OUTPUT``. A
    frame that fails is reported in the result and the others still render.
    """
    if isinstance(scene, str):
        scene = Scene.load(scene)
    frames = list(frames)
    if len(frames) > 1 and not has_frame_pattern(output):
        raise ValueError(f"output {output!r} needs a frame pattern (#### or %04d) for several frames")
    status: Dict[int, Optional[str]] = {}
    for f in frames:
        out = substitute_frame(output, f)
        if skip_existing and keep_existing(out):
            status[f] = None
            continue
        try:
            render(scene_for_frame(scene, f), threads=threads, passes=passes).write_exr(out)
            status[f] = None
        except Exception as e:  # noqa: BLE001 - reported per frame, like the CLI
            status[f] = str(e)
    return status
