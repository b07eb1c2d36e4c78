"""Smoke tests of the benchmark scripts (subprocesses, ``slow``): they run and print their
tables and ratio lines.  Nothing is timed.  The plain-numpy reference the physics benchmark
compares against is tested in ``tests/physics/test_numpy_reference.py``."""

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_physics.py"


def _load_bench():
    spec = importlib.util.spec_from_file_location("bench_physics", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_bench_envs_quick_runs(tmp_path):
    """benchmarks/bench_envs.py --quick with tiny step counts: table, ratio lines, JSON."""
    import json
    import subprocess
    import sys

    from tether_gym.envs import SCENARIOS

    path = _PATH.with_name("bench_envs.py")
    out_json = tmp_path / "envs.json"
    proc = subprocess.run(
        [sys.executable, str(path), "--quick", "--steps", "40", "--vec-calls", "3",
         "--repeats", "1", "--json", str(out_json)],
        capture_output=True, text=True, timeout=120, cwd=_PATH.parents[1],
    )
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "env / mode" in text and "env-steps/s" in text
    for line in ("ratio HaloStationkeeping single / CartPole-v1",
                 "ratio vector B=256 / HaloStationkeeping single",
                 "ratio vector B=16 / HaloStationkeeping single"):
        assert line in text, text
    assert "(goal >= 0.25)" in text and "(goal >= 5)" in text
    res = json.loads(out_json.read_text(encoding="utf-8"))
    assert set(res["single"]) == set(SCENARIOS)
    assert [r["num_envs"] for r in res["vector"]][:3] == [1, 16, 256]
    assert all(r["steps_per_s"] > 0 for r in [*res["single"].values(), *res["vector"]])
    assert res["cartpole"]["steps_per_s"] > 0 and res["sb3"]["steps_per_s"] > 0
    assert [p.name for p in tmp_path.iterdir()] == ["envs.json"]  # no temp file left over


@pytest.mark.slow
def test_bench_step_cost_quick_runs(tmp_path):
    """benchmarks/bench_step_cost.py --quick with tiny episodes: table, goal lines, JSON."""
    import json
    import subprocess
    import sys

    path = _PATH.with_name("bench_step_cost.py")
    out_json = tmp_path / "cost.json"
    proc = subprocess.run(
        [sys.executable, str(path), "--quick", "--episodes", "1", "--scalar-episodes", "1",
         "--max-steps", "3", "--repeats", "1", "--json", str(out_json)],
        capture_output=True, text=True, timeout=120, cwd=_PATH.parents[1],
    )
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "steps per CPU-second" in text and "worst case across everything" in text
    assert "(goal >= 200 steps/CPU-s)" in text and "(goal <= 1.20)" in text
    res = json.loads(out_json.read_text(encoding="utf-8"))
    rows = res["step_cost"]
    assert len(rows) == 4 * 5  # four tasks, five action cases
    assert all(r["vector"]["steps"] == 3 and r["scalar"]["steps"] == 3 for r in rows)
    assert all(r["vector"]["steps_per_cpu_s"] > 0 and r["scalar"]["worst_step_ms"] > 0
               for r in rows)
    geo = res["geometry"]
    assert len(geo) == 2 and all(g["same_steps"] and g["same_final_state"] for g in geo)
    assert all(g["ratio"] > 0 for g in geo)
    assert [p.name for p in tmp_path.iterdir()] == ["cost.json"]  # no temp file left over
