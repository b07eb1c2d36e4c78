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


@pytest.mark.parametrize("sub", [[], ["replay"], ["evaluate"], ["reproduce"], ["benchmark"],
                                 ["benchmark", "envs"]])
def test_help(sub):
    proc = run(*sub, "--help")
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout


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
