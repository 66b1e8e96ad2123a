"""Measured runs of the murk command, shared by ``murk sweep`` and ``murk stability``.

Each render is its own ``murk render`` process, so the wall time and the peak
resident memory (``os.wait4``'s rusage of that one child) are those of a real
run, photon tracing and VDB loading included. Error metrics come from
``murk compare --json`` (the same code as the command) plus FLIP in-process
when ``flip-evaluator`` is installed.
"""
from __future__ import annotations

import datetime
import json
import os
import pathlib
import platform
import shutil
import subprocess
import tempfile
import threading
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import flip as _flip


class RunError(Exception):
    """A run or a configuration failed; the message names the file and place."""


class ConfigError(RunError):
    """A sweep config or stability suite is invalid or missing."""


# --------------------------------------------------------------------------
# Locations


def murk_bin() -> str:
    """The murk binary: $MURK_BIN (set by the murk command itself), else the build next to this package."""
    env = os.environ.get("MURK_BIN")
    if env:
        return env
    here = pathlib.Path(__file__).resolve()
    for cand in (here.parents[2] / "tools" / "murk", here.parents[2] / "build" / "tools" / "murk"):
        if cand.is_file() and os.access(cand, os.X_OK):
            return str(cand)
    found = shutil.which("murk")
    if found:
        return found
    raise RunError("cannot find the murk binary; set MURK_BIN (or run this as `murk sweep` / `murk stability`)")


def source_root() -> Optional[pathlib.Path]:
    """The murk source tree (for scenes/sweeps and scenes/stability), if it can be found."""
    cands: List[pathlib.Path] = []
    if os.environ.get("MURK_SOURCE_DIR"):
        cands.append(pathlib.Path(os.environ["MURK_SOURCE_DIR"]))
    here = pathlib.Path(__file__).resolve()
    # python/murk/ in the source tree, BUILD/python/murk/ in a build inside it, then the working folder.
    cands += [here.parents[2], here.parents[3], pathlib.Path.cwd()]
    for c in cands:
        if (c / "scenes" / "sweeps").is_dir() or (c / "scenes" / "stability").is_dir():
            return c
    return None


def source_file(rel: str, what: str, flag: str) -> str:
    """A file shipped in the source tree (scenes/...), or a clear error naming the way round."""
    root = source_root()
    cand = root / rel if root else None
    if cand is None or not cand.is_file():
        raise ConfigError(f"no {what} found ({rel} in the murk source tree; set MURK_SOURCE_DIR or give {flag})")
    return str(cand)


# --------------------------------------------------------------------------
# Atomic outputs


_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: os.PathLike, data: bytes) -> None:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: os.PathLike, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1, default=_json_default, allow_nan=False) + "\n")


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, pathlib.Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def finite_or_none(v: Any) -> Any:
    """JSON has no NaN/Inf: such values become null (the CSV writes them empty)."""
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def atomic_write_csv(path: os.PathLike, rows: Sequence[Dict[str, Any]], columns: Sequence[str]) -> None:
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    atomic_write_text(path, buf.getvalue())


# --------------------------------------------------------------------------
# Overrides


def set_args(overrides: Dict[str, Any]) -> List[str]:
    """{"render.spp": 4, "render.integrator": "path"} -> ["render.spp=4", 'render.integrator="path"'] (values as JSON)."""
    return [f"{k}={json.dumps(v)}" for k, v in overrides.items()]


# --------------------------------------------------------------------------
# Rendering

def render(scene: os.PathLike, output: os.PathLike, overrides: Sequence[str], *, threads: int = 2,
           timeout: float = 3600.0, nice: int = 0) -> Dict[str, Any]:
    """Runs ``murk render SCENE -o OUTPUT --set ...`` and measures it.

    Returns wall_s, cpu_s (user + system), peak_rss_mb (this child's maximum resident set), load_1min and
    the EXR header's statistics (:func:`exr_stats`: every ``murk:stats:*`` as ``stat:NAME``, plus NaN
    samples dropped, tracking steps per free flight, rays per sample, load and preprocess time).
    Raises RunError with murk's message when the render fails. ``nice`` > 0 runs it under ``nice -n``.
    """
    cmd = [murk_bin(), "render", str(scene), "-o", str(output), "--threads", str(threads), "-q"]
    if nice > 0:
        cmd = ["nice", "-n", str(int(nice))] + cmd
    for s in overrides:
        cmd += ["--set", s]
    # Errors go to stderr (the statistics are read from the EXR header); a
    # file, not a pipe, so the child never blocks on a full pipe.
    load = os.getloadavg()[0]  # how busy the machine was as the run started
    with tempfile.TemporaryFile(mode="w+") as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        timer = threading.Timer(timeout, p.kill)
        timer.start()
        try:
            _, status, ru = os.wait4(p.pid, 0)
        finally:
            timer.cancel()
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        text = err.read()
    if p.returncode != 0:
        lines = [ln for ln in text.splitlines() if "error" in ln or ln.startswith("murk:")] or text.splitlines()[-3:]
        why = "killed after the time limit" if p.returncode < 0 else "; ".join(lines).strip()
        raise RunError(f"murk render {scene} failed ({why})")
    # CPU time (user + system) of the child: on a shared machine it moves less than the wall time.
    rec: Dict[str, Any] = {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "peak_rss_mb": ru.ru_maxrss / 1024.0,
                           "load_1min": load}
    rec.update(exr_stats(output))
    return rec


def exr_stats(path: os.PathLike) -> Dict[str, Any]:
    """Non-finite pixel count and the murk:* header statistics of an EXR murk wrote.

    Every ``murk:stats:NAME`` attribute becomes ``stat:NAME`` (the statistics registry, docs/statistics.md),
    and a few derived columns: nan_samples, tracking_steps_per_flight, rays_per_sample, render_s, load_s,
    preprocess_s."""
    from ._murk import read_exr

    rgb, _, meta = read_exr(str(path))
    rec: Dict[str, Any] = {"nonfinite_pixels": int(np.count_nonzero(~np.isfinite(rgb)))}
    rec["render_s"] = _num(meta.get("murk:render_time"))
    for k, v in meta.items():
        if k.startswith("murk:stats:"):
            rec["stat:" + k[len("murk:stats:"):]] = _num(v)

    def ratio(a: str, b: str) -> Optional[float]:
        x, y = rec.get("stat:" + a), rec.get("stat:" + b)
        return float(x) / float(y) if isinstance(x, (int, float)) and isinstance(y, (int, float)) and y else None

    rec["nan_samples"] = rec.get("stat:nan_samples", 0)
    rec["tracking_steps_per_flight"] = ratio("tracking_steps", "flights")
    rec["rays_per_sample"] = ratio("rays", "samples")
    rec["load_s"] = rec.get("stat:load_seconds")
    rec["preprocess_s"] = rec.get("stat:preprocess_seconds")
    try:
        rec["settings"] = json.loads(meta.get("murk:settings", "{}"))
    except ValueError:
        rec["settings"] = {}
    rec["murk_version"] = meta.get("murk:version")
    return rec


def _num(v: Optional[str]) -> Any:
    if v is None:
        return None
    try:
        x = float(v)
        return int(x) if x.is_integer() and abs(x) < 2**53 and "." not in v and "e" not in v.lower() else x
    except ValueError:
        return v


def compare(image: os.PathLike, reference: os.PathLike, *, flip: bool = True) -> Dict[str, Any]:
    """Every error metric of image against reference: rmse, relmse, mae, ssim (murk compare's code), flip (or None),
    and rmse / relmse with the reference's per-pixel noise subtracted (None unless it is a murk reference)."""
    from ._murk import compare_exr, read_exr

    try:
        m = compare_exr(str(image), str(reference))
    except Exception as e:  # noqa: BLE001 - murk.Error names both files
        raise RunError(f"comparing {image} with {reference}: {e}") from None
    out = {k: m[k] for k in ("rmse", "relmse", "mae", "ssim", "mean_a", "mean_b", "rmse_noise_corrected",
                             "relmse_noise_corrected")}
    a, b = read_exr(str(image))[0], read_exr(str(reference))[0]
    out["relmse_trim"] = trimmed_relmse(a, b)
    out["flip"] = None
    if flip and _flip.available() is None and m["nonfinite_a"] == 0:
        out["flip"] = _flip.flip_error(a, b)
    return out


TRIM_FRACTION = 0.001


def trimmed_relmse(a: np.ndarray, b: np.ndarray) -> float:
    """relMSE without the 0.1% (at least one) pixels of largest error.

    At 1 spp one camera sample that lands on a small bright light can hold
    99% of an image's relMSE, the same pixel for every configuration rendered
    with that seed; dropping the worst 0.1% of pixels ranks the methods by
    the rest of the image (as is usual in rendering papers)."""
    e = ((a.astype(np.float64) - b) ** 2 / (b.astype(np.float64) ** 2 + 0.01)).mean(axis=2).ravel()
    e = np.where(np.isfinite(e), e, np.inf)
    drop = max(1, int(round(TRIM_FRACTION * e.size)))
    keep = np.partition(e, e.size - drop)[: e.size - drop] if e.size > drop else e
    return float(keep.mean())


def reference(scene: os.PathLike, overrides: Sequence[str], *, spp: int, threads: int, output: os.PathLike,
              cache: Optional[str] = None) -> Dict[str, Any]:
    """``murk reference`` (cached), in this process through murk.reference: returns its dict (reference, cached,
    spp, noise_rmse) plus wall_s."""
    from ._murk import Error, reference as _reference

    t0 = time.perf_counter()
    try:
        info = _reference(str(scene), spp=spp, overrides=list(overrides), threads=threads, cache=cache or "",
                          output=str(output))
    except Error as e:
        raise RunError(f"murk reference {scene} failed: {e}") from None
    info["wall_s"] = time.perf_counter() - t0
    return info


def reference_seeds(scene: os.PathLike, overrides: Sequence[str]) -> List[int]:
    """The seeds murk reference renders its halves with (2s+1, 2s+2): runs must not reuse them."""
    from ._murk import Scene

    s = int(Scene.load(str(scene), list(overrides)).to_dict().get("render", {}).get("seed", 0))
    return [2 * s + 1, 2 * s + 2]


def run_seeds(n: int, avoid: Sequence[int]) -> List[int]:
    seeds, s = [], 1000
    while len(seeds) < n:
        if s not in avoid:
            seeds.append(s)
        s += 1
    return seeds


# --------------------------------------------------------------------------
# The machine and the build, for reports


def machine_info() -> Dict[str, Any]:
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        version = subprocess.run([murk_bin(), "--version"], capture_output=True, text=True).stdout.strip()
    except OSError:
        version = "unknown"
    try:
        from . import flip as f

        flip = "flip-evaluator available" if f.available() is None else f.available()
    except Exception:  # noqa: BLE001
        flip = "unavailable"
    revision = "unknown"
    root = source_root()
    if root is not None:
        try:
            r = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty"], capture_output=True, text=True)
            revision = r.stdout.strip() or revision
        except OSError:
            pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            mem = f.readline().split(":", 1)[1].strip()
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory": mem,
        "host": platform.node(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "murk": version,
        "murk_bin": murk_bin(),
        "source": revision,
        "flip": flip,
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "loadavg": " ".join(f"{x:.2f}" for x in os.getloadavg()),
    }
