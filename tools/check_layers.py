#!/usr/bin/env python3
"""Checks the include graph of src/ against docs/architecture.md's table.

Every `#include "folder/..."` in src/<a>/ must name <a> itself or a folder
that the table's "depends on" column lists for <a>; every listed folder must
be reached from <a> through the includes (so the table says no more than is
true);
every folder of src/ must have a row; the table must be acyclic (layers);
and the layers below render/ read the runtime Scene's objects, not its
description: no `scene.desc` / `scene_.desc` in photons/ or integrators/.
Prints one line per violation, naming the file, line and include, and exits 1.

    python3 tools/check_layers.py [ROOT]
"""
import re
import sys
from pathlib import Path

ROW = re.compile(r"^\|\s*`([a-z_]+)/`\s*\|.*\|\s*([^|]*?)\s*\|\s*$")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
SCENE_DESC = re.compile(r"\bscene_?\s*(\.|->)\s*desc\b")
NO_DESC = ("photons", "integrators")


def read_table(doc):
    deps = {}
    for line in doc.read_text().splitlines():
        m = ROW.match(line)
        if not m:
            continue
        folder, col = m.group(1), m.group(2)
        names = [] if col.strip() == "nothing" else [c.strip().strip("`").rstrip("/") for c in col.split(",")]
        deps[folder] = set(n for n in names if n)
    return deps


def includes(src):
    """(folder, file, line number, included folder, include text) for every quoted include."""
    for path in sorted(src.rglob("*")):
        if path.suffix not in (".h", ".cpp", ".inc") or not path.is_file():
            continue
        folder = path.relative_to(src).parts[0]
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if m and "/" in m.group(1):
                yield folder, path, n, m.group(1).split("/")[0], m.group(1)


def check(root):
    root = Path(root)
    src, doc = root / "src", root / "docs" / "architecture.md"
    deps = read_table(doc)
    errors = []
    if not deps:
        return [f"{doc}: no dependency table rows found (| `folder/` | holds | depends on |)"]
    folders = sorted(p.name for p in src.iterdir() if p.is_dir())
    for f in folders:
        if f not in deps:
            errors.append(f"{doc}: src/{f}/ has no row in the dependency table")
    for f, ds in deps.items():
        for d in ds:
            if d not in deps:
                errors.append(f"{doc}: `{f}/` depends on `{d}/`, which has no row")
    used = {f: set() for f in deps}
    for folder, path, n, target, text in includes(src):
        if target not in deps:
            continue  # a system or third-party header with a slash
        if target == folder:
            continue
        if folder in deps and target not in deps[folder]:
            errors.append(f"{path.relative_to(root)}:{n}: #include \"{text}\": {folder}/ may not include {target}/ "
                          f"(docs/architecture.md: {folder}/ depends on {', '.join(sorted(deps[folder])) or 'nothing'})")
        used.setdefault(folder, set()).add(target)
    # Each listed folder must be reached from the row's folder through the
    # includes (directly or through another folder), so the table claims no
    # dependency that is not there.
    def reach(f):
        seen, todo = set(), [f]
        while todo:
            for d in used.get(todo.pop(), ()):
                if d not in seen:
                    seen.add(d)
                    todo.append(d)
        return seen

    for f, ds in deps.items():
        if not (src / f).is_dir():
            continue
        for d in sorted(ds - reach(f)):
            errors.append(f"{doc}: `{f}/` is listed as depending on `{d}/`, but no include of src/{f}/ leads there")
    for f in NO_DESC:
        for path in sorted((src / f).rglob("*")) if (src / f).is_dir() else []:
            if path.suffix not in (".h", ".cpp"):
                continue
            for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if SCENE_DESC.search(line.split("//")[0]):
                    errors.append(f"{path.relative_to(root)}:{n}: reads the scene description ({line.strip()}); "
                                  f"{f}/ should use the runtime Scene (world/scene.h)")
    # Layers: the table's graph has no cycle.
    state = {}

    def visit(f, stack):
        state[f] = 1
        for d in sorted(deps.get(f, ())):
            if state.get(d) == 1:
                errors.append(f"{doc}: dependency cycle {' -> '.join(stack + [f, d])}")
            elif d in deps and d not in state:
                visit(d, stack + [f])
        state[f] = 2

    for f in sorted(deps):
        if f not in state:
            visit(f, [])
    return errors


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent
    errors = check(root)
    for e in errors:
        print(e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
