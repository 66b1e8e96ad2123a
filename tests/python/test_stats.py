"""One statistics registry (issue 12 item 5): the EXR header, the CLI summary,
`murk render --stats-json` and Python's RenderResult.stats hold the same
numbers, the JSON's schema is stable, and counters that must count do."""
import json
import re
import subprocess

import pytest

murk = pytest.importorskip("murk")

PHOTON = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [16, 12]},
    "lights": [{"type": "point", "position": [0, 2, 2], "intensity": 4}],
    "shapes": [{"type": "quad", "corner": [-1, -1, 1], "u": [2, 0, 0], "v": [0, 0, -2]}],
    "media": [{"type": "homogeneous", "min": [-0.6, -0.6, -0.6], "max": [0.6, 0.6, 0.6], "sigma_s": 1.5,
               "sigma_a": 0.2}],
    "render": {"integrator": "photon", "spp": 2, "seed": 3, "photons": {"volume": 3000, "indirect": 2000}},
}
PATH = dict(PHOTON, render={"integrator": "path", "spp": 2, "seed": 3})

# The statistics every render reports (the registry's counters and the
# render loop's values): renaming one breaks readers of the header and
# the JSON, so it must be a deliberate change here and in docs/statistics.md.
ALWAYS = {
    "cache_lookups": "sum", "camera_paths": "sum", "flights": "sum", "load_seconds": "sum",
    "march_halvings": "sum", "march_steps": "distribution", "media_memory_bytes": "sum", "nan_samples": "sum",
    "passes": "sum", "passes_discarded": "sum", "peak_rss_bytes": "sum", "photons_per_lookup": "distribution",
    "pixel_samples_max": "max", "preprocess_seconds": "sum", "rays": "sum", "render_seconds": "sum",
    "samples": "sum", "samples_per_second": "sum", "scatter_events": "sum", "threads": "sum",
    "tracking_steps": "sum", "wall_seconds": "sum",
}
PHOTON_ONLY = {"photons.emitted", "photons.memory_bytes", "photons.trace_seconds", "photons.build_seconds",
               "photons.volume.stored", "photons.volume.emitted", "photons.volume.cell_size"}
COMMON_KEYS = {"kind", "unit", "integer", "deterministic", "description"}
PARTS = ("count", "mean", "min", "max", "sum")


def render_cli(murk_bin, tmp_path, scene, threads=1, name="r"):
    sp = tmp_path / f"{name}.json"
    sp.write_text(json.dumps(scene))
    exr, js = tmp_path / f"{name}.exr", tmp_path / f"{name}-stats.json"
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(exr), "--stats-json", str(js), "--threads",
                        str(threads), "-v"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    header = {k[len("murk:stats:"):]: v for k, v in murk.read_exr(str(exr))[2].items() if k.startswith("murk:stats:")}
    return json.loads(js.read_text()), js.read_text(), header, r.stderr


def flat(doc):
    """The JSON's statistics as the header's (key, text) pairs."""
    out = {}
    for name, s in doc["stats"].items():
        if s["kind"] == "distribution":
            for p in PARTS:
                out[f"{name}_{p}"] = s[p]
        else:
            out[name] = s["value"]
    return out


def summary(stderr, names):
    """The CLI summary's values by key (the lines that name a statistic)."""
    out = {}
    for line in stderr.splitlines():
        m = re.match(r"^  (\S+)\s+(.*)$", line)
        if not m or m.group(1) not in names:
            continue
        name, rest = m.groups()
        d = re.match(r"count (\S+), mean (\S+), min (\S+), max (\S+), sum (\S+) \(", rest)
        if d:
            out.update({f"{name}_{p}": v for p, v in zip(PARTS, d.groups())})
        else:
            out[name] = rest.split()[0]
    return out


@pytest.mark.parametrize("scene", [PHOTON, PATH], ids=["photon", "path"])
def test_header_summary_json_and_python_agree(murk_bin, tmp_path, scene):
    doc, text, header, stderr = render_cli(murk_bin, tmp_path, scene)
    values = flat(doc)
    # The header holds exactly the JSON's statistics, as the same text.
    assert set(header) == set(values)
    lines = {json.loads(ln.split(": {", 1)[0]): ln for ln in text.splitlines() if ln.startswith('  "')}
    for name, s in doc["stats"].items():
        keys = [(f"{name}_{p}", p) for p in PARTS] if s["kind"] == "distribution" else [(name, "value")]
        for k, part in keys:
            assert json.loads(header[k]) == values[k], k
            # The JSON's number is the header's text verbatim (not re-rounded).
            assert f'"{part}": {header[k]}' in lines[name], k
    # The CLI summary (-v: every statistic) shows the same text.
    shown = summary(stderr, set(doc["stats"]))
    assert shown == header
    # Python: the same keys, the same numbers for everything that does not
    # depend on time or the machine.
    r = murk.render(murk.Scene.from_dict(scene), threads=1)
    assert set(r.stats) == set(values)
    pydoc = json.loads(r.stats_json)
    assert set(pydoc["stats"]) == set(doc["stats"])
    for name, s in doc["stats"].items():
        keys = [f"{name}_{p}" for p in PARTS] if s["kind"] == "distribution" else [name]
        for k in keys:
            assert isinstance(r.stats[k], int if s["integer"] and not k.endswith("_mean") else float), k
            if s["deterministic"]:
                assert r.stats[k] == values[k], k
    assert {k: v for k, v in r.metadata.items() if k.startswith("murk:stats:")}.keys() == {
        "murk:stats:" + k for k in values}


def test_json_schema_is_stable(murk_bin, tmp_path):
    for scene, extra in ((PATH, set()), (PHOTON, PHOTON_ONLY)):
        doc, _, _, _ = render_cli(murk_bin, tmp_path, scene, name=scene["render"]["integrator"])
        assert set(doc) == {"format", "version", "stats"}
        assert doc["format"] == "murk-stats" and doc["version"] == 1
        for name, kind in ALWAYS.items():
            assert doc["stats"].get(name, {}).get("kind") == kind, name
        assert extra <= set(doc["stats"])
        if not extra:
            assert not any(n.startswith("photons.") for n in doc["stats"]), "path renders have no photon statistics"
        for name, s in doc["stats"].items():
            assert s["kind"] in ("sum", "max", "distribution"), name
            assert isinstance(s["unit"], str) and s["unit"] and isinstance(s["description"], str) and s["description"]
            want = COMMON_KEYS | (set(PARTS) if s["kind"] == "distribution" else {"value"})
            assert set(s) == want, name
            nums = [s[p] for p in PARTS] if s["kind"] == "distribution" else [s["value"]]
            assert all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in nums), name
            if s["kind"] == "distribution":
                assert s["min"] <= s["mean"] <= s["max"] or s["count"] == 0, name
                assert s["sum"] == pytest.approx(s["mean"] * s["count"], rel=1e-5), name


def test_counters_count_and_do_not_depend_on_threads(murk_bin, tmp_path):
    one, _, _, _ = render_cli(murk_bin, tmp_path, PHOTON, threads=1, name="t1")
    two, _, _, _ = render_cli(murk_bin, tmp_path, PHOTON, threads=2, name="t2")
    for name, s in one["stats"].items():
        if s["deterministic"]:
            assert s == two["stats"][name], name
    s = one["stats"]
    pixels = 16 * 12
    assert s["samples"]["value"] == pixels * 2 and s["camera_paths"]["value"] == pixels * 2
    # Every camera ray is marched (0 steps where it misses the medium's box).
    assert s["march_steps"]["count"] == pixels * 2 and s["march_steps"]["max"] > 0 and s["march_steps"]["min"] == 0
    assert s["cache_lookups"]["value"] > 0  # the default caches answer the camera rays' estimates
    assert s["rays"]["value"] >= pixels * 2
    assert s["photons.emitted"]["value"] > 0 and s["photons.volume.stored"]["value"] > 0
    assert s["nan_samples"]["value"] == 0
    path, _, _, _ = render_cli(murk_bin, tmp_path, PATH, name="p")
    assert path["stats"]["scatter_events"]["value"] > 0 and path["stats"]["flights"]["value"] > 0
    assert path["stats"]["march_steps"]["count"] == 0  # the path tracer does not march


def test_stats_json_is_atomic_and_follows_frames(murk_bin, tmp_path):
    sp = tmp_path / "s.json"
    sp.write_text(json.dumps(PATH))
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(tmp_path / "f####.exr"), "--frames", "1-2",
                        "--stats-json", str(tmp_path / "f####.json"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f0001.exr", "f0001.json", "f0002.exr", "f0002.json",
                                                          "s.json"]
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(tmp_path / "g####.exr"), "--frames", "1-2",
                        "--stats-json", str(tmp_path / "g.json"), "-q"], capture_output=True, text=True)
    assert r.returncode == 2 and "--stats-json" in r.stderr
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(tmp_path / "h.exr"),
                        "--stats-json", str(tmp_path / "missing" / "h.json"), "-q"], capture_output=True, text=True)
    assert r.returncode == 1 and "missing" in r.stderr
