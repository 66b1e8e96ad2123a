"""docs/architecture.md's dependency table against src/'s include graph (tools/check_layers.py)."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("check_layers", ROOT / "tools" / "check_layers.py")
check_layers = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check_layers)


def test_include_graph_matches_architecture_table():
    errors = check_layers.check(ROOT)
    assert not errors, "\n".join(errors)


def _tree(tmp_path, table_rows, files):
    (tmp_path / "docs").mkdir()
    rows = "\n".join(f"| `{f}/` | x | {deps} |" for f, deps in table_rows)
    (tmp_path / "docs" / "architecture.md").write_text("| folder | holds | depends on |\n|---|---|---|\n" + rows + "\n")
    for path, text in files.items():
        p = tmp_path / "src" / path
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def test_upward_include_is_named(tmp_path):
    # Negative control: a lower layer including an upper one fails, naming the file, line and include.
    root = _tree(tmp_path, [("core", "nothing"), ("world", "core")],
                 {"core/a.h": '#include <vector>\n#include "world/scene.h"\n', "world/scene.h": '#include "core/a.h"\n'})
    errors = check_layers.check(root)
    assert any('src/core/a.h:2: #include "world/scene.h"' in e for e in errors), errors


def test_stale_row_cycle_and_missing_row_fail(tmp_path):
    root = _tree(tmp_path, [("core", "nothing"), ("a", "core, b"), ("b", "a")],
                 {"core/x.h": "", "a/x.h": '#include "core/x.h"\n', "b/x.h": '#include "a/x.h"\n', "c/x.h": ""})
    errors = "\n".join(check_layers.check(root))
    assert "`a/` is listed as depending on `b/`" in errors
    assert "dependency cycle" in errors
    assert "src/c/ has no row" in errors


def test_clean_tree_passes(tmp_path):
    root = _tree(tmp_path, [("core", "nothing"), ("a", "core")], {"core/x.h": "", "a/x.cpp": '#include "core/x.h"\n'})
    assert check_layers.check(root) == []


def test_scene_desc_below_render_is_named(tmp_path):
    root = _tree(tmp_path, [("core", "nothing"), ("integrators", "core")],
                 {"core/x.h": "", "integrators/p.cpp": '#include "core/x.h"\nint d = scene_.desc.render.maxDepth;\n'})
    errors = check_layers.check(root)
    assert any("src/integrators/p.cpp:2: reads the scene description" in e for e in errors), errors
