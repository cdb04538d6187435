"""Every ``rocker-bogie`` command: ``--help`` works, and a bad value of each numeric option is one line, exit 2.

The numeric options are found in the parser itself (their argparse type), so an option added
without a range in :data:`rocker_bogie_sim.cli.ranges.RANGES` fails here.
"""

from __future__ import annotations

import argparse
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

from rocker_bogie_sim.cli import build_parser, main
from rocker_bogie_sim.cli.common import finite
from rocker_bogie_sim.cli.ranges import RANGES, Range

from .conftest import REPO, VENV

CLI = VENV / "bin" / "rocker-bogie"
REQUIRED = {"statics": ["--terrain", "flat", "--x-rear", "0"], "can-emulator": ["--protocol", "vesc"],
            "graph": ["--out", "g.dot"], "analyze": ["run"], "reindex": ["bag"], "sweep": ["spec.yaml"],
            "optimize": ["spec.yaml"]}


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def numeric_options(parser: argparse.ArgumentParser) -> list[str]:
    """Options parsed as numbers: by their type, or by a numeric default (a custom parser such as int(s, 0))."""
    return [a.option_strings[-1] for a in parser._actions if a.option_strings and (
        a.type in (int, float, finite)
        or getattr(a.type, "__name__", "") in a.option_strings  # hal/can_cli.py's range-checked parsers
        or (a.type is not None and isinstance(a.default, (int, float)) and not isinstance(a.default, bool)))]


def below(rng: Range) -> str:
    value = rng.lo if rng.lo_open else rng.lo - 1
    return str(int(value)) if rng.integer else repr(float(value))


def above(rng: Range) -> str:
    value = rng.hi + max(1.0, abs(rng.hi))
    return str(int(value)) if rng.integer else repr(float(value))


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=120, cwd=REPO)


def test_every_numeric_option_has_a_range_and_every_range_an_option():
    for name, parser in subparsers().items():
        assert sorted(numeric_options(parser)) == sorted(RANGES.get(name, {})), name


@pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")
def test_help_of_every_command_and_the_issues_bad_values_in_a_real_process():
    runs: list[tuple[list[str], str]] = [([name, "--help"], "") for name in subparsers()]
    runs += [(["bench", "--stepper-seconds", "0"], "--stepper-seconds"),  # was a ZeroDivisionError
             (["bench", "--stepper-seconds", "-5"], "--stepper-seconds"),  # was "-5086472x real time", exit 0
             (["bench", "--model", "spatial", "--repeat", "0"], "--repeat"),
             (["can-emulator", "--protocol", "vesc", "--duration", "nan"], "--duration")]  # was: never stops
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda r: cli(*r[0]), runs))
    for (args, option), p in zip(runs, results, strict=True):
        if not option:
            assert p.returncode == 0 and p.stdout.startswith("usage:"), (args, p.stderr)
            for opt, rng in RANGES.get(args[0], {}).items():
                assert rng.text(opt) in " ".join(p.stdout.split()), (args, opt)
            continue
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in p.stderr, (args, p.stderr)
        assert option in lines[0] and "out of range" in lines[0], (args, lines[0])
        assert p.stdout == "", (args, p.stdout)


def run_main(args: list[str]) -> int:
    try:
        return main(args)
    except SystemExit as exc:  # argparse refusing a value its type does not take (NaN for a finite option)
        return int(exc.code or 0)


@pytest.mark.parametrize("name", sorted(RANGES))
def test_values_below_and_above_the_range_and_not_finite_are_refused(name, capsys):
    for option, rng in RANGES[name].items():
        for value in [below(rng), above(rng)] + ([] if rng.integer else ["nan", "inf", "-inf"]):
            assert run_main([name, *REQUIRED.get(name, []), option, value]) == 2, (option, value)
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and option in err, err
