"""The ``tether-gym`` console script: every subcommand's help, and a replay end to end."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
from rerun.chunk import RrdReader

EXE = shutil.which("tether-gym")


def run(*args, timeout=300):
    assert EXE, "the tether-gym console script is not installed (pip install -e .)"
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout)


def test_help_of_the_console_script():
    proc = run("--help")
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout


@pytest.mark.parametrize("sub", [["replay"], ["evaluate"], ["reproduce"], ["benchmark"],
                                 ["benchmark", "envs"]])
def test_help(sub, capsys, monkeypatch):
    """Each subcommand's help, in process (the console script itself: the test above)."""
    from tether_gym import cli

    monkeypatch.setattr(sys, "argv", ["tether-gym"])
    try:
        code = cli.main([*sub, "--help"])  # `benchmark --help` returns, argparse exits
    except SystemExit as exc:
        code = exc.code
    assert code in (0, None)
    assert "usage:" in capsys.readouterr().out


def test_replay_end_to_end(tmp_path):
    out = tmp_path / "deploy.rrd"
    proc = run("replay", "--policy", "exponential", "--scenario", "HaloDeployment", "--out",
               str(out), "--set", "horizon_days=5")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"wrote {out}: 5 steps" in proc.stdout and "rerun " in proc.stdout
    paths = {str(chunk.entity_path) for chunk in RrdReader(str(out)).stream()}
    assert "/series/tension_nanonewton/tether_1" in paths and "/events/termination" in paths


def test_bad_policy_and_benchmark_names():
    proc = run("replay", "--policy", "nope", "--out", "x.rrd")
    assert proc.returncode == 2 and "unknown policy 'nope'" in proc.stderr
    proc = run("benchmark", "gpu")
    assert proc.returncode == 2 and "allowed physics, envs, replay" in proc.stderr


def test_module_entry_point_matches():
    proc = subprocess.run([sys.executable, "-m", "tether_gym.cli", "--help"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "replay" in proc.stdout
