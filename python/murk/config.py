"""Validation of the JSON configs the measuring tools read (``murk sweep`` configs, ``murk stability`` suites).

Every check raises :class:`ConfigError` with a message naming the file and
the JSON path of the offending value, e.g.
``sweep.json: families[2].ladder.render.spp: expected a non-empty list, got 3``.
"""
from __future__ import annotations

import json
import math
import re
from typing import Any, Dict, Sequence

from .runs import ConfigError

__all__ = ["ConfigError", "check_keys", "check_ladder", "check_overrides", "expect", "is_int", "is_num", "read_json",
           "short", "where"]


def where(path: str) -> str:
    """A JSON path for messages; the empty path is the top level."""
    return path or "(top level)"


def short(v: Any) -> str:
    """A value for messages, as JSON, cut at 60 characters."""
    s = json.dumps(v)
    return s if len(s) <= 60 else s[:57] + "..."


def expect(cond: bool, file: str, path: str, what: str, got: Any) -> None:
    """Raises ConfigError("FILE: PATH: expected WHAT, got GOT") unless cond."""
    if not cond:
        raise ConfigError(f"{file}: {where(path)}: expected {what}, got {short(got)}")


def check_keys(obj: Dict[str, Any], allowed: Sequence[str], file: str, path: str) -> None:
    """Every key of obj is one of allowed."""
    for k in obj:
        if k not in allowed:
            raise ConfigError(f"{file}: {where(path)}: unknown key {json.dumps(k)} (allowed: "
                              + ", ".join(json.dumps(a) for a in allowed) + ")")


def is_int(v: Any) -> bool:
    """A JSON integer (not a bool)."""
    return isinstance(v, int) and not isinstance(v, bool)


def is_num(v: Any) -> bool:
    """A finite JSON number (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_overrides(obj: Any, file: str, path: str) -> None:
    """An object of dotted scene keys (render.spp) -> values; {"x_default": f} is a factor on murk's default."""
    expect(isinstance(obj, dict), file, path, "an object of scene key -> value", obj)
    for k, v in obj.items():
        expect(bool(re.fullmatch(r"[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*", k)), file, f"{path}.{k}" if path else k,
               "a dotted scene key such as render.spp", k)
        if isinstance(v, dict) and "x_default" in v:
            check_keys(v, ["x_default"], file, f"{path}.{k}")
            expect(is_num(v["x_default"]) and v["x_default"] > 0, file, f"{path}.{k}.x_default",
                   "a number > 0 (a factor on murk's default)", v["x_default"])


def check_ladder(lad: Any, file: str, path: str) -> None:
    """A budget ladder: scene key -> list of values, all lists as long as each other."""
    expect(isinstance(lad, dict) and len(lad) > 0, file, path,
           "an object of scene key -> list of values (the budget steps), or a name from \"ladders\"", lad)
    check_overrides({k: 0 for k in lad}, file, path)
    n = None
    for k, vals in lad.items():
        expect(isinstance(vals, list) and len(vals) > 0, file, f"{path}.{k}", "a non-empty list", vals)
        expect(n is None or len(vals) == n, file, f"{path}.{k}", f"a list as long as the ladder's other lists ({n})",
               vals)
        n = len(vals)
        for v in vals:
            if isinstance(v, dict):
                check_overrides({k: v}, file, path)


def read_json(path: str, what: str) -> Any:
    """The parsed JSON of a config file; errors name the file (and line and column for bad JSON)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read {what}: {e.strerror}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}: invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}") from None
