"""Charts and self-contained HTML reports for ``murk sweep`` and ``murk stability``.

Charts are matplotlib (Agg, no display needed) PNGs; the HTML report embeds
them as base64 data URIs and uses no scripts, fonts or styles from elsewhere,
so it opens anywhere without a network.
"""
from __future__ import annotations

import base64
import html
import io
import math
import os
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from .runs import atomic_write_bytes, atomic_write_text

METRIC_LABELS = {
    "rmse": "RMSE (linear radiance)",
    "relmse": "relative MSE",
    "relmse_trim": "relative MSE, worst 0.1% pixels dropped",
    "mae": "MAE (linear radiance)",
    "flip": "FLIP (mean, HDR)",
    "dssim": "1 - SSIM (luminance)",
    "rmse_noise_corrected": "RMSE, reference noise subtracted",
    "relmse_noise_corrected": "relative MSE, reference noise subtracted",
}
MARKERS = "os^Dv<>pXh*P"
LINESTYLES = ["-", "--", "-.", ":"]


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported late: only chart code needs it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 100, "font.size": 9, "axes.titlesize": 10, "legend.fontsize": 8,
                         "axes.grid": True, "grid.alpha": 0.3, "grid.linestyle": ":"})
    return plt


def save_figure(fig, path: os.PathLike) -> None:
    """PNG written atomically (rendered to memory, then a temp file renamed)."""
    from PIL import Image  # matplotlib's own dependency

    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight", facecolor="white")
    # Opaque RGB, optimised: the charts have no transparency, and the files stay small enough to embed.
    out = io.BytesIO()
    Image.open(buf).convert("RGB").save(out, format="PNG", optimize=True)
    atomic_write_bytes(path, out.getvalue())
    import matplotlib.pyplot as plt

    plt.close(fig)


def style(i: int) -> Dict[str, Any]:
    """A distinct colour, marker and line style per series (readable in greyscale too)."""
    import matplotlib

    colors = matplotlib.colormaps["tab10"].colors
    return {"color": colors[i % 10], "marker": MARKERS[i % len(MARKERS)],
            "linestyle": LINESTYLES[(i // 10) % len(LINESTYLES)]}


def short_number(v: Any) -> str:
    """50000 -> 50k, 1250000 -> 1.25M, 4 -> 4: compact budget labels for chart points."""
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return str(v)
    for div, suf in ((1e6, "M"), (1e3, "k")):
        if abs(v) >= div:
            return f"{v / div:.3g}{suf}"
    return f"{v:.3g}"


def draw_series(ax, x: Sequence[float], y: Sequence[float], lo: Optional[Sequence[float]], hi: Optional[Sequence[float]],
                label: str, st: Dict[str, Any], *, faint: bool = False, point_labels: Optional[Sequence[str]] = None) -> None:
    """A line through the points in budget order, with markers; lo/hi draw a shaded band (the seed spread)."""
    xs, ys = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(xs) & np.isfinite(ys) & (ys > 0) & (xs > 0)
    if not ok.any():
        return
    kw = dict(st)
    if faint:
        kw.update(linestyle=":", marker=".")
    ax.plot(xs[ok], ys[ok], label=label, linewidth=1.0 if faint else 1.6, markersize=4 if faint else 5,
            alpha=0.5 if faint else 1.0, **kw)
    if lo is not None and hi is not None and not faint:
        los, his = np.asarray(lo, float)[ok], np.asarray(hi, float)[ok]
        if np.any(his > los):
            ax.fill_between(xs[ok], np.maximum(los, 1e-300), his, color=kw["color"], alpha=0.18, linewidth=0)
    if point_labels is not None and not faint:
        for xi, yi, t, good in zip(xs, ys, point_labels, ok):
            if good:
                ax.annotate(t, (xi, yi), textcoords="offset points", xytext=(4, 3), fontsize=6.5, color=kw["color"])


def _g(v: float, _pos=None) -> str:
    return f"{v:g}"


def log_axes(ax, xlabel: str, ylabel: str, title: str) -> None:
    """Log-log axes with plain numbers (0.3, 2, 50) instead of 3x10^-1; on axes spanning under two decades the
    minor ticks at 2 and 5 (and 3 under one decade) are labelled too, the others stay unlabelled."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        axis.set_major_formatter(FuncFormatter(_g))
        decades = math.log10(lim[1] / lim[0]) if lim[0] > 0 and lim[1] > lim[0] else 99
        if decades < 0.6:
            # Too narrow for decade ticks to land inside: evenly spaced round values instead.
            axis.set_major_locator(MaxNLocator(nbins=5, min_n_ticks=3))
            axis.set_minor_formatter(NullFormatter())
            continue
        digits = {2, 3, 5} if decades < 1 else {2, 5} if decades < 2 else set()

        def minor(v: float, _pos=None, digits=digits) -> str:
            lead = round(v / 10 ** math.floor(math.log10(v) + 1e-9)) if v > 0 else 0
            return f"{v:g}" if lead in digits else ""

        axis.set_minor_formatter(FuncFormatter(minor) if digits else NullFormatter())
    ax.tick_params(axis="both", which="minor", labelsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)


def tonemap(rgb: np.ndarray) -> np.ndarray:
    """Linear radiance -> displayable sRGB in [0, 1] (clamp, sRGB curve), as murk's PNG previews."""
    x = np.clip(np.nan_to_num(rgb, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def relative_error_map(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a-b| / (|b| + 0.01) averaged over RGB: the quantity murk compare --heatmap draws."""
    e = np.abs(a - b) / (np.abs(b) + 0.01)
    e = np.where(np.isfinite(e), e, 1e30)
    return e.mean(axis=2)


# --------------------------------------------------------------------------
# HTML

CSS = """
body{font-family:sans-serif;margin:1.5em auto;max-width:1200px;color:#222;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:0.82em;margin:0.6em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}
td.l,th.l{text-align:left}tr.flag td{background:#fff3cd}tr.fail td{background:#f8d7da}
td.pass{color:#155724}td.flag{color:#856404;font-weight:bold}td.fail{color:#721c24;font-weight:bold}
img{max-width:100%;border:1px solid #ddd;margin:0.4em 0}
code{background:#f4f4f4;padding:0 3px}.note{color:#555;font-size:0.9em}
"""


def esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def img_tag(png_path: os.PathLike, alt: str) -> str:
    with open(png_path, "rb") as f:
        data = base64.b64encode(f.read()).decode("ascii")
    return f'<img alt="{esc(alt)}" src="data:image/png;base64,{data}">'


def fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v == 0:
            return "0"
        a = abs(v)
        return f"{v:.4g}" if 1e-3 <= a < 1e5 else f"{v:.3e}"
    return str(v)


def table(rows: Sequence[Dict[str, Any]], columns: Sequence[tuple], row_class: Optional[Callable] = None,
          cell_class: Optional[Callable] = None) -> str:
    """columns: (key, heading[, left-aligned]) tuples."""
    out = ["<table>"]
    if any(c[1] for c in columns):  # a key/value table has no heading row
        out.append("<tr>")
        for c in columns:
            out.append(f'<th class="l">{esc(c[1])}</th>' if len(c) > 2 and c[2] else f"<th>{esc(c[1])}</th>")
        out.append("</tr>")
    for r in rows:
        cls = row_class(r) if row_class else ""
        out.append(f'<tr class="{cls}">' if cls else "<tr>")
        for c in columns:
            k = c[0]
            extra = cell_class(r, k) if cell_class else ""
            cl = " ".join(x for x in ("l" if len(c) > 2 and c[2] else "", extra or "") if x)
            out.append(f'<td class="{cl}">{esc(fmt(r.get(k)))}</td>' if cl else f"<td>{esc(fmt(r.get(k)))}</td>")
        out.append("</tr>")
    out.append("</table>")
    return "".join(out)


def machine_table(m: Dict[str, Any]) -> str:
    rows = [{"k": k, "v": m.get(k)} for k in ("cpu", "cores", "memory", "os", "python", "murk", "source", "murk_bin", "flip",
                                              "date", "loadavg", "host")]
    return table(rows, [("k", "", True), ("v", "", True)])


def write_html(path: os.PathLike, title: str, body: List[str]) -> None:
    page = ["<!DOCTYPE html><html><head><meta charset=\"utf-8\">", f"<title>{esc(title)}</title>",
            f"<style>{CSS}</style></head><body>", f"<h1>{esc(title)}</h1>"] + body + ["</body></html>\n"]
    atomic_write_text(path, "\n".join(page))
