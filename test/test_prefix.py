"""Install prefixes: the installed package finds its own prefix, and the config files under it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .conftest import REPO


def test_the_installed_package_finds_its_prefix_and_config(tmp_path: Path):
    code = ("import rocker_bogie_sim, rocker_bogie_sim.prefix as p, rocker_bogie_sim.physics.params as q; "
            "print(rocker_bogie_sim.__file__); print(p.install_prefixes()[0]); print(q.config_file('plant.yaml'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=60,
                         check=True).stdout.split("\n")
    where, prefix, plant_yaml = Path(out[0]), Path(out[1]), Path(out[2])
    if "site-packages" not in str(where):  # an editable or source-tree import: the source config
        assert plant_yaml == REPO / "config" / "plant.yaml"
        return
    assert where.is_relative_to(prefix)
    assert plant_yaml == prefix / "share" / "rocker_bogie_sim" / "config" / "plant.yaml" and plant_yaml.is_file()
