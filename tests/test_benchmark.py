"""tether_gym/training/benchmark.py: the table and the curves from train.py run directories."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from tether_gym.training import benchmark
from tether_gym.training.rllib import ray_available

HEADER = ("num_timesteps,time_s,success_rate,return_mean,return_std,ep_len_mean,slack_rate,"
          "failures")


def fake_run(root, task, algo, seed, success, ret, curve):
    d = root / f"{task}__{algo}__{seed}__20260101-000000"
    (d / "logs").mkdir(parents=True)
    (d / "config.yaml").write_text(yaml.safe_dump({"train": {
        "algo": algo, "scenario": f"TetherGym/{task}-v1", "seed": seed, "residual": "none"}}))
    (d / "model.json").write_text(json.dumps({"num_timesteps": curve[-1][0]}))
    lines = [HEADER] + [f"{n},{t},{s},{r},0.1,460.0,0.0,final length:3" for n, t, s, r in curve]
    (d / "logs" / "validation.csv").write_text("\n".join(lines) + "\n")
    (d / "evaluation.csv").write_text(
        "scenario,policy,episodes,success_rate,return_mean\n"
        f"x,{algo},100,{success},{ret}\nx,classical,100,1.0,10.5\n")
    return d


def test_table_aggregates_seeds_and_skips_unfinished_runs(tmp_path):
    for seed, (succ, ret) in enumerate([(0.9, 9.5), (0.7, 7.5), (0.8, 8.5)]):
        fake_run(tmp_path, "HaloRetrieval", "ppo", seed, succ, ret,
                 [(0, 0.5, 0.0, 0.2), (1_000_000, 600.0 + seed * 60, succ, ret)])
    unfinished = fake_run(tmp_path, "HaloRetrieval", "ppo", 3, 0.0, 0.1, [(0, 0.4, 0.0, 0.1)])
    (unfinished / "model.json").unlink()
    runs = benchmark.read_runs(tmp_path)
    assert [r.seed for r in runs] == [0, 1, 2, 3] and not runs[-1].finished
    (row,) = benchmark.agent_rows(runs)
    # mean and sample std of 90, 70, 80 % and of 9.5, 7.5, 8.5; wall time 10, 11, 12 min
    assert row["success"] == "80 ± 10 %"
    assert row["return"] == "8.500 ± 1.000"
    assert row["wall_time"] == "11 ± 1 min"
    assert row["seeds"] == "0, 1, 2" and row["env_steps"] == "1e+06"
    text = benchmark.table_markdown({"HaloRetrieval": [row]})
    assert "| ppo (from scratch) | 0, 1, 2 | 80 ± 10 % |" in text


def test_learning_curves_png(tmp_path):
    for seed in range(2):
        fake_run(tmp_path, "HaloRetrieval", "sac", seed, 0.5, 5.0,
                 [(0, 0.5, 0.0, 0.2), (500, 60.0, 0.25, 2.0), (1000, 120.0, 0.5, 5.0)])
    out = benchmark.plot_curves(benchmark.read_runs(tmp_path), "HaloRetrieval",
                                tmp_path / "curve.png", controller={"success": 1.0,
                                                                    "return": 10.5})
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
    assert benchmark.plot_curves([], "HaloRetrieval", tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()


def test_learning_curves_show_each_seed_the_mean_the_goal_and_the_controller(tmp_path):
    """Each seed's line and their mean against env steps; each seed against wall-clock
    minutes; the goal (90 % on the retrieval) and the controller as horizontal lines."""
    for seed in range(2):
        fake_run(tmp_path, "HaloRetrieval", "ppo", seed, 0.5, 5.0,
                 [(0, 0.5, 0.0, 0.2), (500, 60.0 * (seed + 1), 0.25 * seed, 2.0),
                  (1000, 120.0 * (seed + 1), 0.5, 5.0)])
    fig = benchmark.curves_figure(benchmark.read_runs(tmp_path), "HaloRetrieval",
                                  controller={"success": 1.0, "return": 10.5})
    steps_ax, minutes_ax = fig.axes[0], fig.axes[1]
    lines = {ln.get_label(): ln for ln in steps_ax.get_lines()}
    assert {"ppo, each seed", "ppo, mean of 2 seeds", "goal: 90 %",
            "classical controller"} <= set(lines)
    np.testing.assert_allclose(lines["ppo, mean of 2 seeds"].get_ydata(), [0.0, 12.5, 50.0])
    assert list(lines["goal: 90 %"].get_ydata()) == [90.0, 90.0]
    assert list(lines["classical controller"].get_ydata()) == [100.0, 100.0]
    seeds = [ln for ln in minutes_ax.get_lines() if ln.get_linestyle() == "-"]
    assert sorted(tuple(ln.get_xdata()) for ln in seeds) == [(0.5 / 60, 1.0, 2.0),
                                                             (0.5 / 60, 2.0, 4.0)]
    returns = {ln.get_label(): ln for ln in fig.axes[2].get_lines()}
    assert list(returns["classical controller"].get_ydata()) == [10.5, 10.5]


def test_report_writes_table_and_readme_section(tmp_path):
    fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 0, 1.0, 10.4,
             [(0, 0.5, 0.0, 0.2), (1000, 60.0, 1.0, 10.4)])
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- benchmark:table start -->\nold\n<!-- benchmark:table end -->"
                      "\nrest\n")
    benchmark.report(tmp_path / "runs", tmp_path / "out", tmp_path / "fig", readme,
                     tasks=["HaloRetrieval"], baselines=False)
    body = readme.read_text()
    assert "old" not in body and "| ppo (from scratch) | 0 | 100 % (1 seed) |" in body
    assert body.startswith("intro\n") and body.endswith("<!-- benchmark:table end -->\nrest\n")
    assert (tmp_path / "out" / "table.csv").read_text().splitlines()[1].startswith(
        "HaloRetrieval,ppo (from scratch),0,100 % (1 seed)")
    assert np.isfinite(benchmark.read_runs(tmp_path / "runs")[0].wall_seconds)


def _save_model(d, name="model", norm_obs=True, env_id="TetherGym/HaloRetrieval-v1", seed=0):
    """An untrained PPO model and its VecNormalize file, as train.py saves them."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from tether_gym.envs.sb3 import SB3VecEnv

    venv = VecNormalize(SB3VecEnv(env_id, 1), norm_obs=norm_obs)
    PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=seed, device="cpu").save(
        d / f"{name}.zip")
    venv.save(d / f"{name}.vecnormalize.pkl")


def test_ship_names_the_agent_by_task_and_algorithm(tmp_path):
    """A model with observation statistics (the v1 recipes): shipped with them, and its zip
    refuses plain ``PPO.load`` with an error naming the loader that applies them."""
    from stable_baselines3 import PPO

    from tether_gym.agents.sb3_policy import SB3Policy

    d = fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 2, 0.93, 9.8,
                 [(0, 0.5, 0.0, 0.2), (1000, 60.0, 0.9, 9.6)])
    _save_model(d)
    (d / "model.json").write_text(json.dumps({"num_timesteps": 1000, "residual": None,
                                              "vecnormalize": "model.vecnormalize.pkl"}))
    out = benchmark.ship(d, tmp_path / "pretrained")
    assert out.name == "halo_retrieval_ppo.zip"
    meta = json.loads((tmp_path / "pretrained" / "halo_retrieval_ppo.json").read_text())
    assert meta["vecnormalize"] == "halo_retrieval_ppo.vecnormalize.pkl"
    assert (tmp_path / "pretrained" / meta["vecnormalize"]).read_bytes() == \
        (d / "model.vecnormalize.pkl").read_bytes()
    assert meta["held_out_success_rate"] == 0.93 and meta["run"].endswith(d.name)
    with pytest.raises(RuntimeError, match=r"SB3Policy\.load\('<path of the \.zip>'\)"):
        PPO.load(out)
    obs = np.zeros((1, 30), np.float32)
    policy = SB3Policy.load(out)
    assert policy.predict(obs)[0].shape == (1, 5)


def test_ship_of_a_model_that_acts_on_the_env_alone_loads_the_standard_way(tmp_path):
    """No observation statistics and no action map (the v2 recipe): the zip ships alone
    (its reward statistics are not needed to act) and ``PPO.load(zip)`` predicts on
    ``gym.make(id)`` what the project's loader predicts."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from tether_gym.agents.sb3_policy import SB3Policy

    d = fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 0, 0.9, 9.6,
                 [(0, 0.5, 0.0, 0.2), (1000, 60.0, 0.9, 9.6)])
    _save_model(d, norm_obs=False, env_id="TetherGymPreview/HaloRetrieval-v2")
    (d / "model.json").write_text(json.dumps({
        "num_timesteps": 1000, "residual": None, "vecnormalize": "model.vecnormalize.pkl",
        "action_frame": "env", "reel_action": "rate", "reel_frame": "tether"}))
    (d / "model.json").write_text(json.dumps({
        **json.loads((d / "model.json").read_text()),
        "scenario": "TetherGymPreview/HaloRetrieval-v2"}))
    out = benchmark.ship(d, tmp_path / "pretrained")
    assert out.name == "halo_retrieval_v2_ppo.zip"  # beside the v1 agent, not over it
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["vecnormalize"] is None
    assert not list((tmp_path / "pretrained").glob("*.pkl"))
    obs, _ = gym.make("TetherGymPreview/HaloRetrieval-v2").reset(seed=10_000)
    plain = PPO.load(out, device="cpu").predict(obs, deterministic=True)[0]
    ours = SB3Policy.load(out).predict(obs, deterministic=True)[0]
    np.testing.assert_allclose(plain, ours, rtol=1e-6, atol=1e-7)


def test_ship_refuses_a_run_trained_through_a_removed_action_map(tmp_path):
    """A run whose sidecar names an agent-side action map (removed) is not shipped: no loader
    could make its model act right."""
    d = fake_run(tmp_path / "runs", "HaloStationkeeping", "ppo", 1, 1.0, 10.5,
                 [(0, 0.5, 0.0, 0.2), (1000, 60.0, 1.0, 10.5)])
    (d / "model.zip").write_bytes(b"zip")
    (d / "model.json").write_text(json.dumps({"num_timesteps": 1000, "residual": None,
                                              "action_frame": "project",
                                              "reel_action": "delta"}))
    with pytest.raises(ValueError, match="model.json: action_frame = 'project': the model "
                                         "acts through an agent-side action map"):
        benchmark.ship(d, tmp_path / "pretrained")
    assert not (tmp_path / "pretrained").exists()


def test_ship_writes_into_the_checkout_it_runs_in(tmp_path, monkeypatch):
    """``ship`` with no ``--dest`` writes into ``agents/pretrained/`` of the working
    directory's checkout, not into the installed package's (which an editable install may
    place in another clone); ``--dest`` overrides it, and a file there is refused."""
    import pytest

    from tether_gym.agents.evaluate import PRETRAINED_DIR

    d = fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 2, 0.93, 9.8,
                 [(0, 0.5, 0.0, 0.2), (1000, 60.0, 0.9, 9.6)])
    (d / "model.zip").write_bytes(b"zip")
    (d / "model.json").write_text(json.dumps({"num_timesteps": 1000, "residual": None}))
    checkout = tmp_path / "clone"
    (checkout / "agents" / "pretrained").mkdir(parents=True)
    monkeypatch.chdir(checkout)
    assert benchmark.ship_dest() == checkout / "agents" / "pretrained" != PRETRAINED_DIR
    assert benchmark.main(["ship", str(d)]) == 0
    assert (checkout / "agents" / "pretrained" / "halo_retrieval_ppo.zip").read_bytes() == b"zip"
    assert benchmark.main(["ship", str(d), "--dest", str(tmp_path / "elsewhere")]) == 0
    assert (tmp_path / "elsewhere" / "halo_retrieval_ppo.json").is_file()
    monkeypatch.chdir(tmp_path)  # not a checkout: the installed package's directory
    assert benchmark.ship_dest() == PRETRAINED_DIR
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ValueError, match="--dest"):
        benchmark.ship(d, tmp_path / "afile")


def test_ship_best_ships_the_best_validation_model(tmp_path):
    """``ship --best``: best_model.zip with its own statistics, the held-out rate of the
    "<algo>-best" row, the run's training config kept; a run without one is refused."""
    import pytest

    d = fake_run(tmp_path / "runs", "HaloStationkeeping", "ppo", 0, 0.54, 5.8,
                 [(0, 0.5, 0.0, 0.2), (1000, 60.0, 0.6, 6.0)])
    with (d / "evaluation.csv").open("a") as f:
        f.write("x,ppo-best,100,0.7,7.4\n")
    for seed, name in enumerate(("model", "best_model")):
        _save_model(d, name, seed=seed)
    (d / "model.json").write_text(json.dumps({
        "num_timesteps": 1000, "residual": None, "vecnormalize": "model.vecnormalize.pkl",
        "train_config": {"config_file": "configs/train/ppo.yaml"}}))
    with pytest.raises(ValueError, match="save_best"):
        benchmark.ship(d, tmp_path / "pretrained", best=True)
    (d / "best_model.json").write_text(json.dumps({
        "num_timesteps": 600, "model": "best_model.zip",
        "vecnormalize": "best_model.vecnormalize.pkl"}))
    out = benchmark.ship(d, tmp_path / "pretrained", best=True)
    assert out.name == "halo_stationkeeping_ppo.zip"
    from tether_gym.agents.sb3_policy import SB3Policy

    obs = np.full((1, 30), 0.1, np.float32)
    shipped = SB3Policy.load(out).predict(obs)[0]
    np.testing.assert_allclose(shipped, SB3Policy.load(d / "best_model.zip").predict(obs)[0])
    assert not np.allclose(shipped, SB3Policy.load(d / "model.zip").predict(obs)[0])
    meta = json.loads((tmp_path / "pretrained" / "halo_stationkeeping_ppo.json").read_text())
    assert (tmp_path / "pretrained" / meta["vecnormalize"]).read_bytes() == \
        (d / "best_model.vecnormalize.pkl").read_bytes()
    assert meta["held_out_success_rate"] == 0.7 and meta["num_timesteps"] == 600
    assert meta["model"] == "best_model.zip"
    assert meta["train_config"]["config_file"] == "configs/train/ppo.yaml"


def test_reevaluate_rewrites_the_evaluation_on_the_current_env(tmp_path):
    """A run dir holding the shipped from-scratch agent, with a short evaluation in its
    config: ``reevaluate`` writes the same numbers as evaluating that model directly."""
    import shutil

    import pytest

    from tether_gym.agents.evaluate import evaluate
    from tether_gym.agents.sb3_policy import SB3Policy
    from tether_gym.envs import ConfigError
    from tether_gym.resources import pretrained_dir
    from tether_gym.training.evaluation import reevaluate

    src = pretrained_dir()
    meta = json.loads((src / "halo_retrieval_ppo.json").read_text())
    d = tmp_path / "HaloRetrieval__ppo__0__20260101-000000"
    d.mkdir()
    shutil.copyfile(src / "halo_retrieval_ppo.zip", d / "model.zip")
    shutil.copyfile(src / "halo_retrieval_ppo.vecnormalize.pkl", d / "model.vecnormalize.pkl")
    (d / "model.json").write_text(json.dumps({**meta, "vecnormalize": "model.vecnormalize.pkl"}))
    train = {**meta["train_config"], "n_eval_episodes": 2,
             "env_overrides": {"horizon_days": 12.0}}
    (d / "config.yaml").write_text(yaml.safe_dump({"train": train}))
    reevaluate(d)
    assert "reevaluated" in json.loads((d / "model.json").read_text())
    assert (d / "episode.rrd").stat().st_size > 0
    direct = evaluate({"ppo": SB3Policy.load(d / "model.zip")}, "HaloRetrieval", n_episodes=2,
                      seed=train["eval_seed"], horizon_days=12.0)
    got = benchmark._read_evaluation(d / "evaluation.csv", "ppo")
    (tmp_path / "direct.csv").write_text(direct.to_csv())
    want = benchmark._read_evaluation(tmp_path / "direct.csv", "ppo")
    assert got == want and got[2] == 2
    with pytest.raises(ConfigError, match="not a finished train.py run"):
        reevaluate(tmp_path)


def test_study_jobs_skip_finished_runs_and_resume_cut_ones(tmp_path):
    """A finished run is skipped, a run cut short (a checkpoint, no model.json) continues with
    --resume, the rest start; every path absolute (Ray Tune trials run elsewhere)."""
    def run_dir(name, seed, finished):
        d = tmp_path / name
        (d / "checkpoints").mkdir(parents=True)
        (d / "config.yaml").write_text(yaml.safe_dump({"train": {
            "algo": "ppo", "scenario": "TetherGym/HaloRetrieval-v1", "seed": seed}}))
        (d / "checkpoints" / "model_1000_steps.json").write_text("{}")
        if finished:
            (d / "model.json").write_text(json.dumps({"num_timesteps": 1000}))
            (d / "evaluation.csv").write_text("policy,success_rate,return_mean,episodes\n"
                                              "ppo,0.5,5.0,100\n")
        return d

    run_dir("HaloRetrieval__ppo__0__x", 0, finished=True)
    cut = run_dir("HaloRetrieval__ppo__1__x", 1, finished=False)
    jobs = benchmark.study_jobs(["HaloRetrieval"], ["ppo"], [0, 1, 2], tmp_path)
    assert [j["argv"][:2] for j in jobs] == [["--resume", str(cut.resolve())],
                                             ["--algo", "ppo"]]
    assert jobs[1]["argv"][jobs[1]["argv"].index("--seed") + 1] == "2"
    assert jobs[1]["argv"][jobs[1]["argv"].index("--out") + 1] == str(tmp_path.resolve())
    assert jobs[0]["log"] == str(tmp_path.resolve() / "HaloRetrieval__ppo__1.log")


@pytest.mark.ray
@pytest.mark.skipif(not ray_available(),
                    reason='the [ray] extra is not installed: pip install -e ".[ray]"')
def test_benchmark_runs_as_ray_trials(tmp_path):
    """``benchmark train --ray``: the study's runs as Tune trials, into the same run
    directories and logs as the subprocess path, and a second call finds them finished."""
    extra = ["--total-timesteps", "512", "--set", "n_envs=2", "--set", "n_steps=256",
             "--set", "batch_size=256", "--set", "n_eval_episodes=2",
             "--set", "val_freq=100000000", "--env-override", "horizon_days=20"]
    codes = benchmark.train_study(["HaloRetrieval"], ["ppo"], [0, 1], tmp_path, extra=extra,
                                  ray=True)
    assert codes == [0, 0]
    runs = benchmark.read_runs(tmp_path)
    assert sorted(r.seed for r in runs if r.finished) == [0, 1]
    assert "running on Ray" in (tmp_path / "HaloRetrieval__ppo__1.log").read_text()
    assert benchmark.study_jobs(["HaloRetrieval"], ["ppo"], [0, 1], tmp_path) == []


def test_report_of_the_v2_runs_keeps_them_apart(tmp_path):
    """``report --version 2`` tables the runs on the v2 tasks only, with curves and a README
    section of their own; ``report`` (v1) leaves them out."""
    v1 = fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 0, 0.5, 5.0,
                  [(0, 0.5, 0.0, 0.2), (1000, 60.0, 0.5, 5.0)])
    v2 = fake_run(tmp_path / "runs", "HaloRetrieval", "ppo", 1, 1.0, 10.5,
                  [(0, 0.5, 0.0, 0.2), (1000, 60.0, 1.0, 10.5)])
    cfg = yaml.safe_load((v2 / "config.yaml").read_text())
    cfg["train"]["scenario"] = "TetherGymPreview/HaloRetrieval-v2"
    (v2 / "config.yaml").write_text(yaml.safe_dump(cfg))
    assert [r.version for r in benchmark.read_runs(tmp_path / "runs")] == [1, 2]
    assert benchmark.task_version("halo_retrieval_v2") == 2 == benchmark.task_version(
        "TetherGymPreview/HaloRetrieval-v2") and benchmark.task_version("HaloRetrieval") == 1
    readme = tmp_path / "README.md"
    readme.write_text("<!-- benchmark_v2:table start -->\n<!-- benchmark_v2:table end -->\n")
    text = benchmark.report(tmp_path / "runs", tmp_path / "out", tmp_path / "fig", readme,
                            tasks=["HaloRetrieval"], baselines=False, version=2)
    assert "| ppo (from scratch) | 1 | 100 % (1 seed) |" in text and "| 0 |" not in text
    assert "100 % (1 seed)" in readme.read_text()
    assert (tmp_path / "fig" / "benchmark_v2_HaloRetrieval.png").is_file()
    v1_text = benchmark.report(tmp_path / "runs", tmp_path / "out1", tmp_path / "fig",
                               None, tasks=["HaloRetrieval"], baselines=False)
    assert "| ppo (from scratch) | 0 | 50 % (1 seed) |" in v1_text
    assert v1.name in str(benchmark.read_runs(tmp_path / "runs")[0].path)
