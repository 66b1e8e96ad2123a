"""murk.config: the validation shared by murk sweep configs and murk stability suites."""
import json

import pytest

from murk import config, stability, sweep


def test_errors_name_the_file_and_the_json_path(tmp_path):
    with pytest.raises(config.ConfigError, match=r"^c\.json: families\[2\]\.ladder: expected a non-empty list, got 3$"):
        config.expect(False, "c.json", "families[2].ladder", "a non-empty list", 3)
    with pytest.raises(config.ConfigError, match=r"c\.json: \(top level\): unknown key \"x\" \(allowed: \"a\", \"b\"\)"):
        config.check_keys({"a": 1, "x": 2}, ["a", "b"], "c.json", "")
    with pytest.raises(config.ConfigError, match=r"c\.json: set\.render\.spp\.x_default: expected a number > 0"):
        config.check_overrides({"render.spp": {"x_default": -1}}, "c.json", "set")
    with pytest.raises(config.ConfigError, match=r"as long as the ladder's other lists \(2\)"):
        config.check_ladder({"render.spp": [1, 2], "render.seed": [1]}, "c.json", "ladder")
    config.check_ladder({"render.spp": [1, 2], "render.photons.volume": [{"x_default": 0.5}, {"x_default": 1}]},
                        "c.json", "ladder")


def test_numbers_are_not_bools():
    assert config.is_int(3) and not config.is_int(True) and not config.is_int(3.0)
    assert config.is_num(0.5) and not config.is_num(float("nan")) and not config.is_num(False)


def test_read_json_reports_line_and_column(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "a": 1,\n  oops\n}\n')
    with pytest.raises(config.ConfigError, match=r"bad\.json: invalid JSON at line 3, column 3"):
        config.read_json(str(bad), "sweep config")
    with pytest.raises(config.ConfigError, match=r"missing\.json: cannot read stability suite"):
        config.read_json(str(tmp_path / "missing.json"), "stability suite")
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"a": [1, 2]}))
    assert config.read_json(str(good), "x") == {"a": [1, 2]}


def test_sweep_and_stability_share_the_checks(tmp_path):
    # One implementation: both modules call murk.config's functions (not copies, not each other's privates).
    assert sweep._expect is config.expect and stability._expect is config.expect
    assert sweep._check_ladder is config.check_ladder and stability._check_ladder is config.check_ladder
    bad = tmp_path / "s.json"
    bad.write_text(json.dumps({"scenes": [], "bogus": 1}))
    with pytest.raises(config.ConfigError, match=r"s\.json: \(top level\): unknown key \"bogus\""):
        stability.load_suite(str(bad))
    bad.write_text(json.dumps({"families": [], "bogus": 1}))
    with pytest.raises(config.ConfigError, match=r"s\.json: \(top level\): unknown key \"bogus\""):
        sweep.load_config(str(bad))
