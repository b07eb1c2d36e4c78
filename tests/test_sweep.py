"""``tether-gym sweep`` (issue 15): a grid x seeds on Ray Tune, its tables and best.yaml.

The Ray test is marked ``ray`` (CI runs it in the [ray] environment); the grid parsing and the
split of keys between training and scenario settings are tested everywhere."""

from __future__ import annotations

import csv

import pytest

from tether_gym.envs import ConfigError
from tether_gym.training import Args, resolve_train_config, sweep
from tether_gym.training import rllib as rl


def test_grid_is_the_product_and_keys_go_where_they_belong():
    points = sweep.grid_points(["reward.spin_weight=0.2,2.0", "ent_coef=0.0,0.01"])
    assert points == [{"reward.spin_weight": 0.2, "ent_coef": 0.0},
                      {"reward.spin_weight": 0.2, "ent_coef": 0.01},
                      {"reward.spin_weight": 2.0, "ent_coef": 0.0},
                      {"reward.spin_weight": 2.0, "ent_coef": 0.01}]
    assert sweep._split_key("reward.spin_weight") == ("env", "spin_weight")
    assert sweep._split_key("horizon_days") == ("env", "horizon_days")
    assert sweep._split_key("ent_coef") == ("train", "ent_coef")
    argv = sweep._trial_argv(points[1], 3, "TetherGym/HaloRetrieval-v1", "ppo", 4096,
                             sweep.Path("out"), [])
    assert ["--env-override", "spin_weight=0.2"] == argv[argv.index("--env-override"):][:2]
    assert "ent_coef=0.01" in argv and "eval_seed=5000" in argv  # validation, not held-out
    with pytest.raises(ConfigError, match="--grid"):
        sweep.grid_points(["spin_weight"])


@pytest.mark.ray
@pytest.mark.skipif(not rl.ray_available(),
                    reason='the [ray] extra is not installed: pip install -e ".[ray]"')
def test_two_trial_sweep_writes_its_table_and_a_best_yaml_train_accepts(tmp_path):
    out = tmp_path / "demo"
    result = sweep.run_sweep(
        "HaloRetrieval", "ppo", ["reward.spin_weight=0.2,2.0"], [0], 1024, out,
        extra_sets=["n_envs=2", "n_steps=512", "batch_size=256", "val_freq=100000000"],
        env_overrides=["horizon_days=20"])
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [float(r["reward.spin_weight"]) for r in rows] == [0.2, 2.0]
    for r in rows:
        assert 0.0 <= float(r["success_rate"]) <= 1.0
        assert (sweep.Path(r["run_dir"]) / "evaluation.csv").is_file()  # a train.py run dir
    assert "Mean over seeds" in (out / "results.md").read_text()
    best = result["best"]["reward.spin_weight"]
    cfg = resolve_train_config(Args(config=str(out / "best.yaml")),
                               "TetherGym/HaloRetrieval-v1")
    assert cfg["env_overrides"] == {"horizon_days": 20, "spin_weight": best}
    assert cfg["n_envs"] == 2 and cfg["total_timesteps"] == 1024
    assert cfg["ent_coef"] == 0.005  # the shipped ppo.yaml's value the trials ran with
    assert cfg["eval_seed"] == 10000  # best.yaml evaluates held-out again


def test_trial_values_read_back_as_themselves():
    """A sampled 1e-07 reaches the trial as a number (a bare 1e-07 is a string in YAML 1.1)."""
    from tether_gym.overrides import parse_assignment

    argv = sweep._trial_argv({"max_thrust_newton": 1e-07, "ent_coef": 0.005}, 0,
                             "TetherGym/HaloRetrieval-v1", "ppo", 64, sweep.Path("o"), [])
    env = argv[argv.index("--env-override") + 1]
    assert parse_assignment(env, "--env-override") == ("max_thrust_newton", 1e-07)
    assert "ent_coef=0.005" in argv


def test_search_space_flags_are_checked():
    space = sweep.search_space(["learning_rate=loguniform:1e-5,1e-3", "n_steps=choice:256,512",
                                "reward.spin_weight=uniform:0.1,2", "n_epochs=randint:5,20"])
    assert space == {"learning_rate": ("loguniform", [1e-5, 1e-3]),
                     "n_steps": ("choice", [256, 512]),
                     "reward.spin_weight": ("uniform", [0.1, 2]),
                     "n_epochs": ("randint", [5, 20])}
    for bad, message in [("learning_rate=normal:0,1", "DIST one of"),
                         ("learning_rate=loguniform:0,1e-3", "LO > 0"),
                         ("ent_coef=uniform:0.1", "two numbers"),
                         ("ent_coef=uniform:0.2,0.1", "LO < HI"),
                         ("n_epochs=randint:1.5,4", "integers")]:
        with pytest.raises(ConfigError, match=message):
            sweep.search_space([bad])
    with pytest.raises(ConfigError, match="cannot be combined"):
        sweep.run_sweep("HaloRetrieval", "ppo", ["ent_coef=0,0.01"], [0], 64, sweep.Path("x"),
                        search=["learning_rate=loguniform:1e-5,1e-3"])
    with pytest.raises(ConfigError, match="PPO only"):
        sweep.run_sweep("HaloRetrieval", "sac", [], [0], 64, sweep.Path("x"), backend="rllib")
    argv = sweep._trial_argv({}, 0, "TetherGym/HaloRetrieval-v1", "ppo", 64, sweep.Path("o"),
                             [], backend="rllib")
    assert argv[argv.index("--backend") + 1] == "rllib" and "num_env_runners=0" in argv


@pytest.mark.ray
@pytest.mark.skipif(not rl.ray_available(),
                    reason='the [ray] extra is not installed: pip install -e ".[ray]"')
def test_optuna_search_and_rllib_trials(tmp_path):
    """Two Optuna samples of an SB3 setting, each on two seeds (every run in the table, the
    best by mean); then a one-point RLlib grid whose best.yaml the RLlib backend reads."""
    out = tmp_path / "optuna"
    result = sweep.run_sweep(
        "HaloRetrieval", "ppo", [], [0, 1], 512, out, search=["ent_coef=uniform:0.0,0.01"],
        num_samples=2,
        extra_sets=["n_envs=2", "n_steps=256", "batch_size=256", "val_freq=100000000",
                    "n_eval_episodes=2"],
        env_overrides=["horizon_days=20"])
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 4 and sorted({r["seed"] for r in rows}) == ["0", "1"]
    assert all(0.0 <= float(r["ent_coef"]) <= 0.01 for r in rows)
    assert len(result["summary"]) == 2 and all(s["seeds"] == 2 for s in result["summary"])
    cfg = resolve_train_config(Args(config=str(out / "best.yaml")),
                               "TetherGym/HaloRetrieval-v1")
    assert cfg["ent_coef"] == pytest.approx(result["best"]["ent_coef"])

    out = tmp_path / "rllib"
    result = sweep.run_sweep(
        "HaloRetrieval", "ppo", ["lr=1e-4"], [0], 320, out, backend="rllib",
        extra_sets=["num_envs_per_env_runner=4", "train_batch_size_per_learner=320",
                    "minibatch_size=64", "num_epochs=1"],
        env_overrides=["horizon_days=20"])
    (row,) = list(csv.DictReader((out / "results.csv").open()))
    assert (sweep.Path(row["run_dir"]) / "checkpoint").is_dir()
    best = rl.resolve_config("HaloRetrieval", str(out / "best.yaml"), [], [])
    assert best["lr"] == 1e-4 and best["num_env_runners"] == 0
    assert best["env_overrides"] == {"horizon_days": 20}


def test_default_scenario_is_train_py_s():
    """A bare ``tether-gym sweep`` sweeps the task ``python train.py`` trains."""
    assert sweep.build_parser().parse_args([]).scenario == Args().scenario


def test_a_bare_exponent_on_the_command_line_is_a_number():
    """``--set max_reel_inward_accel_m_s2=2e-10``: YAML 1.1 reads a number with an exponent
    and no dot as a string; the flag reads it as the number, and leaves words alone."""
    from tether_gym.overrides import parse_assignment

    assert parse_assignment("max_reel_inward_accel_m_s2=2e-10") == \
        ("max_reel_inward_accel_m_s2", 2e-10)
    assert parse_assignment("horizon_days=1E2") == ("horizon_days", 100.0)
    assert parse_assignment("reference=genesis_south") == ("reference", "genesis_south")
    assert parse_assignment("name=e5") == ("name", "e5")
    assert parse_assignment("x=2.0e-10") == ("x", 2e-10)
