"""Input files that are not what they claim, through the real commands: one line, exit 2, no traceback.

Each example of the issue is a real file in tmp_path given to ``rocker-bogie statics --config`` (rover
YAML), ``statics --terrain profile:`` (CSV), ``simulate FILE.yaml`` (scenario) or the CAN emulator.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from .conftest import REPO, VENV

CLI = VENV / "bin" / "rocker-bogie"
ROVER = (REPO / "config" / "rover.yaml").read_text()
EMULATOR = [sys.executable, "-m", "rocker_bogie_sim.hal.emulator", "--protocol", "vesc", "--interface", "virtual",
            "--duration", "0.1"]

pytestmark = pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")


def one_line_exit_2(args: list[str], match: str) -> str:
    p = subprocess.run(args, capture_output=True, text=True, timeout=60, cwd=REPO, stdin=subprocess.DEVNULL)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr[:2000]
    assert match in lines[0], lines[0]
    assert len(lines[0]) < 400, lines[0][:400]  # never the document
    return lines[0]


def _alias_bomb() -> str:
    levels = ['lol0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    levels += [f"lol{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    return ROVER + "\n" + "\n".join(levels) + "\n"


ROVER_FILES: list[tuple[str, Callable[[Path], None], str]] = [
    ("400-digit integer", lambda p: p.write_text(ROVER.replace("mass_kg: 17.5", "mass_kg: " + "9" * 400)),
     "config field 'body.mass_kg' must be in (0, 100000], got 999999999999... (400 digits)"),
    ("integer keys", lambda p: p.write_text(ROVER.replace("  mass_kg: 17.5", "  1: 17.5\n  2: 3")),
     "line 27: mapping key 1 is not text (int)"),
    ("latin-1", lambda p: p.write_bytes(ROVER.replace("SI units.", "SI units, café.").encode("latin-1")),
     "is not UTF-8 text (byte 0xe9 at offset"),
    ("deep nesting", lambda p: p.write_text(ROVER + "deep: " + "[" * 5000 + "]" * 5000 + "\n"),
     "nested deeper than 16 levels"),
    ("alias bomb", lambda p: p.write_text(_alias_bomb()), "YAML anchors and aliases (&name, *name) are not allowed"),
    ("60 MB file", lambda p: p.write_text(ROVER + "# " + "x" * (60 << 20) + "\n"),
     "bytes, over the limit of 1048576 bytes"),
    ("duplicate key", lambda p: p.write_text(ROVER.replace("mass_kg: 17.5", "mass_kg: 17.5\n  mass_kg: 30")),
     "line 28: duplicate key 'mass_kg' (first at line 27)"),
    ("sexagesimal", lambda p: p.write_text(ROVER.replace("mass_kg: 17.5", "mass_kg: 1:30")),
     "config field 'body.mass_kg' must be a number, got '1:30'"),
    ("yes as a number", lambda p: p.write_text(ROVER.replace("gravity_m_s2: 9.81", "gravity_m_s2: yes")),
     "config field 'gravity_m_s2' must be a number, got 'yes'"),
    ("UTF-16", lambda p: p.write_text(ROVER, encoding="utf-16"), "holds NUL bytes: it is binary or UTF-16"),
    ("a FIFO", lambda p: os.mkfifo(p), "is not a regular file"),
]


@pytest.mark.parametrize(("write", "match"), [(w, m) for _, w, m in ROVER_FILES], ids=[n for n, _, _ in ROVER_FILES])
def test_rover_config_files(tmp_path: Path, write: Callable[[Path], None], match: str):
    cfg = tmp_path / "rover.yaml"
    write(cfg)
    line = one_line_exit_2([str(CLI), "statics", "--terrain", "flat", "--x-rear", "0", "--config", str(cfg)], match)
    assert line.startswith("rocker-bogie statics: error: ")


def test_tiny_in_range_joint_limits_are_accepted(tmp_path: Path):
    cfg = tmp_path / "rover.yaml"
    cfg.write_text(ROVER.replace("rocker_rad: [-0.7, 0.7]", "rocker_rad: [-1e-12, 1e-12]"))
    p = subprocess.run([str(CLI), "statics", "--terrain", "flat", "--x-rear", "0", "--config", str(cfg), "--json"],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert p.returncode == 0, p.stderr
    assert '"mass": 17.5' in p.stdout


PROFILES: list[tuple[str, Callable[[Path], None], str]] = [
    ("binary", lambda p: p.write_bytes(bytes(range(1, 256)) * 8), "is not UTF-8 text (byte 0x80 at offset 127)"),
    ("binary with NUL", lambda p: p.write_bytes(bytes(range(256)) * 8), "holds NUL bytes"),
    ("UTF-16", lambda p: p.write_text("x,y\n0,0\n1,0\n", encoding="utf-16"), "holds NUL bytes: it is binary or UTF-16"),
    ("long field", lambda p: p.write_text("x,y\n0,0\n" + "1" * 200_000 + ",0\n"),
     "line 3: field larger than field limit (131072)"),
    ("extreme coordinates", lambda p: p.write_text("x,y\n-1e200,0\n0,0\n1e200,1e200\n"),
     "line 2: x, y = -1e+200, 0 is outside the terrain's extent |x|, |y| <= 10000 m"),
]


@pytest.mark.parametrize(("write", "match"), [(w, m) for _, w, m in PROFILES], ids=[n for n, _, _ in PROFILES])
def test_profile_csv_files(tmp_path: Path, write: Callable[[Path], None], match: str):
    csv = tmp_path / "p.csv"
    write(csv)
    one_line_exit_2([str(CLI), "statics", "--terrain", f"profile:{csv}", "--x-rear", "0"], match)


def test_repeated_terrain_spec_key():
    one_line_exit_2([str(CLI), "statics", "--terrain", "slope:angle=10,angle=20", "--x-rear", "0"],
                    "terrain 'slope': key 'angle' is given twice")


@pytest.mark.parametrize(("text", "match"), [
    ("terrain: flat\nduration_s: 6\nvoltage_v: 9\nvoltage_v: 12\nx_rear_m: 0\n", "line 4: duplicate key 'voltage_v'"),
    ("terrain: &t flat\nduration_s: 6\nvoltage_v: 9\nx_rear_m: *t\n", "line 1: YAML anchors and aliases"),
    ("terrain: flat\nduration_s: 1:30\nvoltage_v: 9\nx_rear_m: 0\n", "field 'duration_s' must be a finite number"),
])
def test_scenario_files(tmp_path: Path, text: str, match: str):
    sc = tmp_path / "s.yaml"
    sc.write_text(text)
    one_line_exit_2([str(CLI), "simulate", str(sc), "--out", str(tmp_path / "out")], match)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("name", "text", "option", "match"), [
    ("p.csv", "x,y\n0,0\n" + "1" * 200_000 + ",0\n", "--terrain", "field larger than field limit"),
    ("rover.yaml", "", "--config", "is not UTF-8 text"),
])
def test_can_emulator_refuses_bad_files_at_start(tmp_path: Path, name: str, text: str, option: str, match: str):
    path = tmp_path / name
    if text:
        path.write_text(text)
    else:
        path.write_bytes(ROVER.replace("SI units.", "SI units, café.").encode("latin-1"))
    value = f"profile:{path}" if option == "--terrain" else str(path)
    line = one_line_exit_2([*EMULATOR, option, value], match)
    assert line.startswith("rocker-bogie can-emulator: error: ")
