"""The plant node refuses a rover config or a terrain profile that is not what it claims: one line, exit 2."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from ..conftest import REPO, VENV

PLANT = VENV / "lib" / "rocker_bogie_sim" / "plant"
pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first")]


@pytest.mark.parametrize(("name", "data", "param", "match"), [
    ("p.csv", "x,y\n0,0\n1,0\n".encode("utf-16"), "terrain", "holds NUL bytes: it is binary or UTF-16"),
    ("p.csv", ("x,y\n0,0\n" + "1" * 200_000 + ",0\n").encode(), "terrain", "field larger than field limit (131072)"),
    ("rover.yaml", (REPO / "config" / "rover.yaml").read_text().replace("SI units.", "SI units, café.")
     .encode("latin-1"), "rover_config", "is not UTF-8 text"),
    ("rover.yaml", ((REPO / "config" / "rover.yaml").read_text() + "x: &a [1]\ny: *a\n").encode(), "rover_config",
     "YAML anchors and aliases"),
])
def test_bad_files_are_refused_at_start(tmp_path: Path, name: str, data: bytes, param: str, match: str):
    path = tmp_path / name
    path.write_bytes(data)
    value = f"profile:{path}" if param == "terrain" else str(path)
    p = subprocess.run([str(PLANT), "--ros-args", "-p", f"{param}:={value}"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr + p.stdout
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("plant: error: ") and match in lines[0], p.stderr[:2000]
