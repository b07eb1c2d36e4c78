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
