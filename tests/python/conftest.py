import os
import pathlib
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def murk_bin():
    path = os.environ.get("MURK_BIN") or str(ROOT / "build" / "tools" / "murk")
    if not os.path.exists(path):
        pytest.fail(f"murk binary not found at {path}; build first or set MURK_BIN")
    return path
