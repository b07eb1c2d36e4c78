"""Smoke tests of the benchmark scripts (subprocesses, ``slow``): they run and print their
tables and ratio lines.  Nothing is timed.  The plain-numpy reference the physics benchmark
compares against is tested in ``tests/physics/test_numpy_reference.py``.  The refusal of a
wrong CleanRL file by ``bench_stock_ppo.py`` is checked in process and is not ``slow``."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_physics.py"


def _script(name: str):
    """The benchmark script ``benchmarks/<name>.py``, loaded as a module (not a package)."""
    spec = importlib.util.spec_from_file_location(name, _PATH.with_name(f"{name}.py"))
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


def test_the_docs_speed_claims_are_the_committed_measurements():
    """docs/environments.md says that in the committed run of bench_training_speed.py every
    v2 task trains at >= 0.8 of CartPole's speed with 16 envs and above 0.25 with one (PASS on
    every row, one row per task and n_envs), and that a repeat measured the retrieval below
    0.8, faster at its own rtol 1e-8 than at the default 1e-10 (training_speed_v2_rtol.json)."""
    import json

    repo = _PATH.parents[1]
    doc = " ".join((repo / "docs" / "environments.md").read_text(encoding="utf-8").split())
    assert "with 16 envs every v2 task trains at 0.8 of CartPole's speed or faster" in doc
    text = (repo / "results" / "benchmark" / "training_speed_v2.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| TetherGymPreview/")]
    tasks = {"HaloStationkeeping", "HaloDeployment", "HaloRetrieval", "L2StaticReconfiguration"}
    seen = {(r.split("|")[1].strip(), int(r.split("|")[2])) for r in rows}
    assert seen == {(f"TetherGymPreview/{t}-v2", n) for t in tasks for n in (16, 1)}
    assert all(r.rstrip(" |").endswith("PASS") for r in rows), rows
    assert "measured the retrieval below 0.8 of CartPole's speed" in doc
    rep = json.loads((repo / "results" / "benchmark" / "training_speed_v2_rtol.json")
                     .read_text(encoding="utf-8"))["ratio_to_cartpole"]
    assert rep["retrieval_rtol_1e-10"] < rep["retrieval_rtol_1e-8"] < 0.8


def test_the_docs_tolerance_outcomes_are_the_committed_measurement():
    """docs/environments.md's success rates of the seed-1 retrieval agent at four tolerances,
    and the count of episodes that change outcome, are bench_tolerance_outcomes.py's file."""
    import json

    repo = _PATH.parents[1]
    doc = " ".join((repo / "docs" / "environments.md").read_text(encoding="utf-8").split())
    res = json.loads((repo / "results" / "benchmark" / "tolerance_outcomes_retrieval_s1.json")
                     .read_text(encoding="utf-8"))
    rates = {k: round(100 * v["success_rate"]) for k, v in res["tolerances"].items()}
    assert (f"wins {rates['1e-12']} % at rtol 1e-12, {rates['1e-10']} % at 1e-10, "
            f"{rates['1e-09']} % at 1e-9 and {rates['1e-08']} % at 1e-8") in doc
    n = len(res["episodes_whose_outcome_differs"])
    move = res["largest_move_of_their_final_length_error_m"]
    assert f"{n} of the 100 episodes change outcome" in doc
    assert f"moving by up to {move:.1f} m" in doc


@pytest.mark.slow
def test_bench_training_speed_quick_runs(tmp_path):
    """benchmarks/bench_training_speed.py --quick on one id with 2 envs: PPO learns on it and on
    CartPole-v1, prints the ratio line and writes the markdown table."""
    import subprocess
    import sys

    path = _PATH.with_name("bench_training_speed.py")
    out_md = tmp_path / "speed.md"
    proc = subprocess.run(
        [sys.executable, str(path), "--quick", "--ids", "TetherGym/HaloRetrieval-v1",
         "--n-envs", "2", "--steps", "2048", "--out", str(out_md)],
        capture_output=True, text=True, timeout=300, cwd=_PATH.parents[1],
    )
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "ratio HaloRetrieval-v1 / CartPole-v1,  2 envs:" in text, text
    assert "load averages (1, 5, 15 min)" in text and "nproc" in text
    table = out_md.read_text(encoding="utf-8")
    assert "| TetherGym/HaloRetrieval-v1 | 2 | 1024 | 2048 |" in table, table
    assert [p.name for p in tmp_path.iterdir()] == ["speed.md"]  # no temp file left over


def test_readme_stock_ppo_table_is_the_runs_summaries():
    """The README's CleanRL table is what ``bench_stock_ppo.py table --readme`` writes from
    the committed runs' summaries (their success rates, steps and wall times), and each
    run's numbers are its episodes CSV's: the last tenth's success rate recomputed."""
    import csv
    import math

    bench = _script("bench_stock_ppo")
    repo = _PATH.parents[1]
    readme = (repo / "README.md").read_text(encoding="utf-8")
    dirs = [repo / d for d in bench.README_RUNS]
    assert bench.readme_block(readme) == bench.table(dirs, repo)
    for d in dirs:
        run = bench._summary_of(d)["runs"][0]  # summary.json, or a stopped run's CSV
        with open(d / Path(run["csv"]).name, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
        k = math.ceil(len(rows) / 10)
        assert len(rows) == run["episodes"] and k == run["tenth"]
        flags = [r["is_success"] == "1" for r in rows[-k:] if r["is_success"] != ""]
        assert sum(flags) / len(flags) == pytest.approx(run["success_rate_last_tenth"]), d


def test_bench_stock_ppo_table_needs_summaries(tmp_path, capsys):
    bench = _script("bench_stock_ppo")
    with pytest.raises(SystemExit):
        bench.main(["table", str(tmp_path)])
    assert "no summary.json (nor one episodes CSV) in" in capsys.readouterr().err
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n", encoding="utf-8")
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "summary.json").write_text('{"runs": [], "load_avg_end": [0, 0, 0]}')
    with pytest.raises(SystemExit):
        bench.main(["table", "--readme", str(readme), str(tmp_path / "r")])
    assert "needs one <!-- stock_ppo:table start -->" in capsys.readouterr().err


def test_bench_stock_ppo_refuses_other_file(tmp_path, capsys):
    """bench_stock_ppo.py refuses a CleanRL file whose SHA-256 is not the pinned one, before
    anything runs (in process: nothing is trained)."""
    import hashlib

    bench = _script("bench_stock_ppo")
    fake = tmp_path / "cleanrl" / "ppo_continuous_action.py"
    fake.parent.mkdir()
    fake.write_text("print('not CleanRL')\n", encoding="utf-8")
    digest = hashlib.sha256(fake.read_bytes()).hexdigest()
    for arg in (fake, tmp_path):  # the file itself, and a "checkout" holding it
        assert bench.main(["--cleanrl", str(arg), "--quick", "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert f"has SHA-256 {digest}, expected {bench.CLEANRL_SHA256}" in err, err
        assert bench.CLEANRL_COMMIT in err
    assert not (tmp_path / "o").exists()
    assert bench.main(["--cleanrl", str(tmp_path / "nowhere"), "--quick"]) == 2
    assert "not found: --cleanrl is a checkout of CleanRL" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_stock_ppo_quick_runs(tmp_path):
    """bench_stock_ppo.py --quick (2048 steps of CleanRL's PPO on one id): the episodes CSV has
    an is_success column and a row per finished episode.  Needs CleanRL's pinned file (a
    checkout at $CLEANRL, default /tmp/cleanrl) and tyro; skipped otherwise."""
    import csv
    import hashlib
    import os
    import subprocess
    import sys

    checkout = Path(os.environ.get("CLEANRL", "/tmp/cleanrl"))
    script = checkout / "cleanrl" / "ppo_continuous_action.py"
    if importlib.util.find_spec("tyro") is None:
        pytest.skip("tyro (CleanRL's CLI library) is not installed: pip install tyro")
    if not script.is_file():
        pytest.skip(f"no CleanRL checkout at {checkout} (set $CLEANRL; see "
                    "benchmarks/bench_stock_ppo.py for the pinned commit)")
    bench = _script("bench_stock_ppo")
    if hashlib.sha256(script.read_bytes()).hexdigest() != bench.CLEANRL_SHA256:
        pytest.skip(f"{script} is not CleanRL's pinned file (commit {bench.CLEANRL_COMMIT})")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(_PATH.with_name("bench_stock_ppo.py")), "--cleanrl", str(checkout),
         "--quick", "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "TetherGym/HaloRetrieval-v1: 2048 steps in" in proc.stdout, proc.stdout
    with open(out / "episodes_HaloRetrieval.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and "is_success" in rows[0]
    assert all(r["is_success"] in ("0", "1") for r in rows)
    steps = [int(r["global_step"]) for r in rows]
    assert steps == sorted(steps) and steps[-1] <= 2048
    # same-step autoreset: consecutive episodes of the one env tile the global steps
    assert steps == list(np.cumsum([int(r["length"]) for r in rows]))
    assert {"summary.md", "summary.json", "cleanrl_HaloRetrieval.log"} <= {
        p.name for p in out.iterdir()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # CleanRL wrote inside --out


def test_bench_rl_zoo_reads_the_zoos_monitor_files_and_log(tmp_path):
    """The zoo's monitor files (a JSON header line, then r, l, t and the recorded
    ``is_success``) merge in time order; the last tenth rounds up (11 episodes: the last 2)."""
    bench = _script("bench_rl_zoo")
    for env, rows in ((0, [(1.0, 360, 5.0, "True"), (2.0, 360, 1.0, "False")]),
                      (1, [(float(k), 360, 10.0 + k, "False") for k in range(8)]
                       + [(9.0, 360, 30.0, "True")])):
        text = '#{"t_start": 0, "env_id": "x"}\nr,l,t,is_success\n'
        text += "".join(f"{r},{n},{t},{s}\n" for r, n, t, s in rows)
        (tmp_path / f"{env}.monitor.csv").write_text(text)
    rows = bench.merged_episodes(tmp_path)
    assert [r["t"] for r in rows] == sorted(r["t"] for r in rows) and len(rows) == 11
    assert rows[-1]["t"] == 30.0 and rows[-2]["t"] == 17.0
    assert bench.last_tenth_success(rows) == 0.5
    assert bench.last_tenth_success([]) is None
    with pytest.raises(ValueError, match="not a registered id"):
        bench.run("TetherGymPreview/NoSuchTask-v2", 0, tmp_path, tmp_path, 1)


def test_bench_rl_zoo_names_and_loads_each_algorithm(tmp_path):
    """A PPO run keeps the ``<Task>_s<seed>`` folder, another algorithm's gets its name in
    it; each loads with its own class; the table names the algorithm of every row."""
    import json

    bench = _script("bench_rl_zoo")
    assert bench.run_dir_name("TetherGymPreview/HaloRetrieval-v2", 2) == "HaloRetrieval_s2"
    assert bench.run_dir_name("TetherGymPreview/HaloRetrieval-v2", 0, "tqc") == \
        "HaloRetrieval_tqc_s0"
    from sb3_contrib import TQC
    from stable_baselines3 import PPO

    assert bench.algo_class("ppo") is PPO and bench.algo_class("tqc") is TQC
    for name, algo in (("A_s0", "ppo"), ("A_tqc_s0", "tqc")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(dict(
            env_id="TetherGymPreview/HaloRetrieval-v2", seed=0, algo=algo, steps=1000,
            wall_s=60.0, load_avg_end=[1.0, 1.0, 1.0], success_last_tenth=0.5,
            held_out_success_final=1.0, held_out_success_best=None)))
    rows = bench.table(tmp_path, tmp_path).splitlines()[2:]
    assert [r.split(" | ")[1] for r in rows] == ["PPO", "TQC"]
    with pytest.raises(SystemExit):
        bench.main(["--algo", "sac", "--quick"])


def test_readme_rl_zoo_table_is_the_runs_summaries():
    """The README's RL Zoo table is what ``bench_rl_zoo.py table --readme`` writes from the
    committed runs' summaries, and each summary's training success is its episodes CSV's
    last tenth, recomputed."""
    import csv
    import json

    bench = _script("bench_rl_zoo")
    repo = _PATH.parents[1]
    out = repo / "results" / "benchmark" / "rl_zoo_v2"
    readme = (repo / "README.md").read_text(encoding="utf-8")
    start, end = bench.README_MARKERS
    block = readme.split(start, 1)[1].split(end, 1)[0].strip("\n") + "\n"
    assert block == bench.table(out, repo)
    summaries = sorted(out.glob("*/summary.json"))
    assert summaries
    for path in summaries:
        summary = json.loads(path.read_text(encoding="utf-8"))
        with open(path.with_name("episodes.csv"), encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == summary["episodes"]
        assert bench.last_tenth_success(rows) == pytest.approx(summary["success_last_tenth"])


def test_bench_shield_finds_the_slack_a_search_makes(tmp_path):
    """benchmarks/bench_shield.py on a cheap case (4 episodes, 2 CEM generations, 30 days of
    the static round trip): it writes the task's JSON and the README table from it, skips a
    task already done, and its counts are the episodes' ends.  With the governor off every
    search slackens every episode of the static round trip within 30 days (measured: 4 of 4,
    8 of 8 for the CEM, each ending with a cost of 1, the slack step's); with it on none."""
    bench = _script("bench_shield")
    res = bench.run_task("l2_static_reconfiguration_v2", 4, 2, 10, {"horizon_days": 30.0})
    on, off = res["searches"]["on"], res["searches"]["off"]
    assert set(on) == set(off) == set(bench.SEARCHES)
    assert on["cem"]["episodes"] == 8 and on["uniform"]["episodes"] == 4
    assert all(r["slack"] + r["collision"] == 0 for r in on.values())
    assert off["bang_1"]["slack"] >= 1 and off["bang_1"]["cost_mean"] > 0
    assert off["cem"]["slack"] >= 1
    bench.atomic_write_json(tmp_path / "l2_static_reconfiguration_v2.json", res)
    text = bench.table(tmp_path)
    assert "| l2_static_reconfiguration_v2 | on | 0/4 (0.0) |" in text
    assert bench.main(["--tasks", "l2_static_reconfiguration_v2", "--out", str(tmp_path)]) == 0


def test_readme_shield_table_is_the_searches_results():
    """The README's shield table is what ``bench_shield.py table --readme`` writes from the
    committed results, and each result holds every search of both settings, each row's
    counts within its episodes."""
    import json

    bench = _script("bench_shield")
    repo = _PATH.parents[1]
    out = repo / "results" / "benchmark" / "shield"
    readme = (repo / "README.md").read_text(encoding="utf-8")
    start, end = "<!-- shield:table start -->", "<!-- shield:table end -->"
    block = readme.split(start, 1)[1].split(end, 1)[0].strip("\n") + "\n"
    assert block == bench.table(out)
    files = sorted(out.glob("*.json"))
    assert {f.stem for f in files} == set(bench.TASKS)
    for f in files:
        res = json.loads(f.read_text(encoding="utf-8"))
        for setting in ("on", "off"):
            rows = res["searches"][setting]
            assert set(rows) == set(bench.SEARCHES)
            for name, r in rows.items():
                want = res["episodes_per_search"] * (res["cem_iterations"] if name == "cem"
                                                      else 1)
                assert r["episodes"] == want and 0 <= r["slack"] + r["collision"] <= want


def test_the_readmes_shield_claims_are_the_results():
    """The README says no search slackens or collides the retrieval or the station-keeping
    with the shield on, and that the static round trip and the deployment each have a search
    that does: the committed results of every search say the same."""
    import json

    out = _PATH.parents[1] / "results" / "benchmark" / "shield"
    readme = (_PATH.parents[1] / "README.md").read_text(encoding="utf-8")
    assert "no search slackens the retrieval or the station-keeping" in readme

    def broken(task):
        rows = json.loads((out / f"{task}.json").read_text(encoding="utf-8"))["searches"]["on"]
        return sum(r["slack"] + r["collision"] for r in rows.values())

    assert broken("halo_retrieval_v2") == 0 and broken("halo_stationkeeping_v2") == 0
    assert broken("l2_static_reconfiguration_v2") > 0 and broken("halo_deployment_v2") > 0


def test_the_docs_goal_distribution_is_the_committed_measurement():
    """docs/environments.md's statistics of the goal distribution are bench_goal.py's file,
    and the file is what the distribution draws now (3000 goals, seed 0)."""
    import importlib.util
    import json

    repo = _PATH.parents[1]
    doc = " ".join((repo / "docs" / "environments.md").read_text(encoding="utf-8").split())
    res = json.loads((repo / "results" / "benchmark" / "goal" / "distribution.json")
                     .read_text(encoding="utf-8"))
    q, sp, b, k = (res["mean_length_factor"], res["spin_over_natural"], res["budget_days"],
                   res["kinds"])
    for text in (f"percentiles are {q[1]:.2f}, {q[3]:.2f} and {q[5]:.2f} (extremes "
                 f"{q[0]:.2f} and {q[6]:.2f})",
                 f"{100 * res['share_payout_over_3x']:.1f} % of goals pay out and "
                 f"{100 * res['share_retrieval_over_3x']:.1f} % retrieve by more than 3x",
                 f"within {100 * (1 - sp[1]):.1f} % / {100 * (sp[5] - 1):.1f} % (5th / 95th",
                 f"{100 * res['share_spin_change_beyond_tolerance']:.2f} % of goals ask",
                 f"{b[1]:.0f}, {b[3]:.0f} and {b[5]:.0f} days",
                 f"{100 * k['deploy']:.0f} % deploy, {100 * k['retrieve']:.0f} % retrieve"):
        assert text in doc, text
    spec = importlib.util.spec_from_file_location("bench_goal", _PATH.with_name("bench_goal.py"))
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    again = bench.distribution(res["goals"], res["seed"])
    for key in ("mean_length_factor", "spin_over_natural", "budget_days", "length_range_m"):
        assert again[key] == pytest.approx(res[key], rel=1e-6), key
    assert again["kinds"] == pytest.approx(k, abs=2.0 / res["goals"])


def test_readme_goal_panel_is_the_committed_panel():
    """The README's goal panel is bench_goal.py panel's markdown, and in it the classical
    controller reaches at least 95 % of the held-out goals (the feasibility aim)."""
    import json

    repo = _PATH.parents[1]
    res = json.loads((repo / "results" / "benchmark" / "goal" / "panel.json")
                     .read_text(encoding="utf-8"))
    readme = (repo / "README.md").read_text(encoding="utf-8")
    start = readme.index("<!-- goal:goal-panel start -->")
    end = readme.index("<!-- goal:goal-panel end -->")
    assert readme[start:end].split("\n", 1)[1].strip() == res["markdown"].strip()
    assert res["policies"]["classical"]["success_rate"] >= 0.95
    assert res["episodes"] == 100 and res["seed"] == 10_000


def test_the_docs_goal_agent_numbers_are_the_runs_evaluations():
    """docs/environments.md's PPO results on the goal task are the committed run's
    evaluation.csv (final and best validation model, 100 held-out goals)."""
    import csv

    repo = _PATH.parents[1]
    doc = " ".join((repo / "docs" / "environments.md").read_text(encoding="utf-8").split())
    (run,) = (repo / "results" / "benchmark" / "runs_goal_history" / "ppo_flat_8e6").glob(
        "HaloReconfigurationFlat-v1__ppo__0__*")
    rows = {r["policy"]: r for r in csv.DictReader((run / "evaluation.csv").open())}
    final = round(100 * float(rows["ppo"]["success_rate"]))
    best = round(100 * float(rows["ppo-best"]["success_rate"]))
    assert f"seed 0: {final} % of the held-out goals after 8e6 steps" in doc
    assert f"its best validation model {best} %" in doc
    readme = " ".join((repo / "README.md").read_text(encoding="utf-8").split())
    assert (f"the v2 PPO recipe gets {final} % after 8e6 steps (its best validation model "
            f"{best} %") in readme
