"""train.py: a subprocess smoke run, determinism, resume from a checkpoint, flag errors.

Runs are tiny (2 envs, rollouts of 64 steps, 20-day episodes, 2 evaluation episodes) so that
the file takes well under a minute and a half on 2 cores.
"""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback

from tether_gym import training as train

REPO = Path(__file__).resolve().parents[1]

# settings of every test run: small and fast
#: a small retrieval run (the default task, `python train.py` with no flags, is
#: HaloStationkeeping: test_default_job_is_station_keeping)
SMALL = ["--scenario", "HaloRetrieval", "--set", "n_steps=64", "--set", "batch_size=64",
         "--set", "n_eval_episodes=2", "--env-override", "horizon_days=20", "--no-progress-bar"]


def test_default_job_is_station_keeping():
    """`python train.py` with no flags: PPO from scratch on HaloStationkeeping-v2 with the
    shared v2 recipe (configs/train/ppo_v2.yaml: 16 envs, no observation statistics, 1e6
    steps on this task), nothing agent-side."""
    from tether_gym.replay import resolve_env_id
    from tether_gym.training.config import REMOVED_KEYS

    args = train.parse_args([])
    env_id = resolve_env_id(args.scenario)
    assert env_id == "TetherGymPreview/HaloStationkeeping-v2" and args.algo == "ppo"
    cfg = train.resolve_train_config(args, env_id)
    assert cfg["config_file"] == "configs/train/ppo_v2.yaml"
    assert cfg["n_envs"] == 16 and cfg["norm_obs"] is False
    assert cfg["residual"] == "none" and cfg["total_timesteps"] == 1_000_000
    assert not cfg.get("train_reward") and not set(REMOVED_KEYS) & set(cfg)


def test_a_v1_task_takes_the_v1_recipe_by_default():
    """A v1 id with no --config: configs/train/ppo.yaml's block (gSDE, a KL target, 10x
    shaping in training, 1e7 steps on HaloStationkeeping-v1)."""
    args = train.parse_args(["--scenario", "HaloStationkeeping"])
    cfg = train.resolve_train_config(args, "TetherGym/HaloStationkeeping-v1")
    assert cfg["config_file"] == "configs/train/ppo.yaml"
    assert cfg["use_sde"] is True and cfg["target_kl"] == 0.03
    assert cfg["total_timesteps"] == 10_000_000
    assert cfg["train_reward"] == {"potential_budget": 1.0}


def small_args(out: Path, *extra: str, seed: int = 1) -> train.Args:
    return train.parse_args(["--total-timesteps", "2048", "--n-envs", "2", "--seed", str(seed),
                             "--out", str(out), *SMALL, *extra])


def fixed_observations(model, n: int = 32) -> np.ndarray:
    """A fixed batch of normalised-looking observations for ``model``."""
    rng = np.random.default_rng(0)
    return rng.normal(size=(n, *model.observation_space.shape)).astype(np.float32)


SMOKE = ["--total-timesteps", "2048", "--n-envs", "2", "--seed", "1", *SMALL]


@pytest.mark.slow
def test_smoke_subprocess(tmp_path):
    """``python train.py`` as a user runs it."""
    cmd = [sys.executable, str(REPO / "train.py"), "--out", str(tmp_path), *SMOKE]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    check_smoke_run(tmp_path)


def test_smoke_in_process(tmp_path):
    """The same run through :func:`tether_gym.training.main` (``tether-gym train``)."""
    from tether_gym.cli import main

    assert main(["train", "--out", str(tmp_path), *SMOKE]) == 0
    check_smoke_run(tmp_path)


def check_smoke_run(out: Path) -> None:
    (run_dir,) = out.iterdir()
    assert run_dir.name.startswith("HaloRetrieval__ppo__1__")
    expected = ["model.zip", "model.vecnormalize.pkl", "model.json", "config.yaml",
                "episode.rrd", "logs/progress.csv", "evaluation.md", "evaluation.csv"]
    for name in expected:
        assert (run_dir / name).is_file(), name
    assert not list(run_dir.rglob(".*.tmp*")), "a temporary file was left behind"

    meta = json.loads((run_dir / "model.json").read_text())
    assert meta["algo"] == "ppo" and meta["scenario"] == "TetherGym/HaloRetrieval-v1"
    assert meta["seed"] == 1 and meta["total_timesteps"] == 2048
    assert meta["residual"] is None and meta["sb3_version"]  # configs/train/ppo.yaml: scratch
    assert meta["train_config"]["n_steps"] == 64 and meta["train_config"]["n_envs"] == 2
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["train"] == meta["train_config"]
    assert config["scenario"]["name"] == "halo_retrieval"
    assert config["scenario"]["task"]["horizon_days"] == 20.0  # --env-override reached the env

    model = PPO.load(run_dir / "model.zip", device="cpu")
    assert model.num_timesteps == 2048
    actions, _ = model.predict(fixed_observations(model), deterministic=True)
    assert actions.shape == (32, 5) and np.all(np.isfinite(actions))
    table = (run_dir / "evaluation.md").read_text()
    assert "ppo" in table and "exponential" in table
    header = table.splitlines()[0]
    assert header.index("success") < header.index("final length error") \
        < header.index("smallest tension") < header.index("return")
    rows = list(csv.DictReader(io.StringIO((run_dir / "evaluation.csv").read_text())))
    assert [r["policy"] for r in rows] == ["ppo", "zero", "random", "exponential", "classical"]
    assert all(int(r["episodes"]) == 2 for r in rows)


@pytest.mark.slow  # default suite: about 2 minutes
@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_training_round_trip(tmp_path, algo):
    """``train.py --algo sac | td3`` with its committed config (a few hundred steps): the run
    writes the model, its sidecar and the held-out table, and the model loads as its own
    algorithm and acts inside the action box."""
    from stable_baselines3 import SAC, TD3

    from tether_gym.cli import main

    argv = ["train", "--algo", algo, "--scenario", "HaloRetrieval", "--total-timesteps", "400",
            "--n-envs", "2", "--seed", "3", "--out", str(tmp_path),
            "--set", "learning_starts=100", "--set", "gradient_steps=2", "--set", "train_freq=4",
            "--set", "n_eval_episodes=1", "--set", "val_freq=400", "--set", "val_episodes=1",
            "--env-override", "horizon_days=10", "--no-progress-bar"]
    assert main(argv) == 0
    (run_dir,) = tmp_path.iterdir()
    assert run_dir.name.startswith(f"HaloRetrieval__{algo}__3__")
    meta = json.loads((run_dir / "model.json").read_text())
    assert meta["algo"] == algo and meta["train_config"]["config_file"] == \
        f"configs/train/{algo}.yaml"
    model = {"sac": SAC, "td3": TD3}[algo].load(run_dir / "model.zip", device="cpu")
    assert model.num_timesteps == 400
    actions, _ = model.predict(fixed_observations(model), deterministic=True)
    assert actions.shape == (32, 5) and np.all(np.abs(actions) <= 1.0)
    rows = list(csv.DictReader(io.StringIO((run_dir / "evaluation.csv").read_text())))
    assert rows[0]["policy"] == algo and int(rows[0]["episodes"]) == 1


@pytest.mark.slow  # default suite: about 2 minutes
def test_same_seed_same_actions(tmp_path):
    actions = []
    for k in range(2):
        run_dir = train.train(small_args(tmp_path / str(k)))
        model = PPO.load(run_dir / "model.zip", device="cpu")
        obs = fixed_observations(model)
        actions.append(model.predict(obs, deterministic=True)[0])
    np.testing.assert_array_equal(actions[0], actions[1])
    # and the seed matters
    run_dir = train.train(small_args(tmp_path / "other", seed=2))
    other = PPO.load(run_dir / "model.zip", device="cpu").predict(obs, deterministic=True)[0]
    assert not np.array_equal(actions[0], other)


class InterruptAfterCheckpoints(BaseCallback):
    """Raise KeyboardInterrupt (as Ctrl-C would) once ``n`` checkpoints exist."""

    def __init__(self, directory: Path, n: int):
        super().__init__()
        self.directory, self.n = directory, n

    def _on_step(self) -> bool:
        if len(list(self.directory.glob("*/checkpoints/model_*_steps.json"))) >= self.n:
            raise KeyboardInterrupt
        return True


class RecordStart(BaseCallback):
    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True


@pytest.mark.slow  # default suite: about 2 minutes
def test_resume_from_checkpoint(tmp_path):
    args = small_args(tmp_path, "--set", "checkpoint_freq=512")
    with pytest.raises(KeyboardInterrupt):
        train.train(args, callbacks=[InterruptAfterCheckpoints(tmp_path, 2)])
    (run_dir,) = tmp_path.iterdir()
    ckpt = run_dir / "checkpoints"
    assert sorted(p.name for p in ckpt.glob("*.json")) == ["model_1024_steps.json",
                                                           "model_512_steps.json"]
    assert not (run_dir / "model.zip").exists()  # the interrupted run did not finish

    start = RecordStart()
    assert train.train(train.parse_args(["--resume", str(run_dir), "--no-progress-bar"]),
                       callbacks=[start]) == run_dir
    assert start.start == 1024  # continued from the last checkpoint
    meta = json.loads((run_dir / "model.json").read_text())
    assert meta["num_timesteps"] == 2048 and meta["total_timesteps"] == 2048
    assert PPO.load(run_dir / "model.zip", device="cpu").num_timesteps == 2048
    # the last 3 checkpoints are kept, each complete and loadable
    names = sorted(ckpt.glob("*.json"), key=lambda p: json.loads(p.read_text())["num_timesteps"])
    assert [json.loads(p.read_text())["num_timesteps"] for p in names] == [1024, 1536, 2048]
    for p in names:
        info = json.loads(p.read_text())
        assert PPO.load(ckpt / info["model"], device="cpu").num_timesteps == info["num_timesteps"]
        assert (ckpt / info["vecnormalize"]).is_file()
    assert len(list(ckpt.glob("*.zip"))) == 3
    assert list((run_dir / "logs").glob("resume-*/progress.csv"))

    # --resume with a larger total extends the run
    train.train(train.parse_args(["--resume", str(run_dir), "--total-timesteps", "2560",
                                  "--no-progress-bar"]))
    meta = json.loads((run_dir / "model.json").read_text())
    assert meta["num_timesteps"] == 2560 and meta["total_timesteps"] == 2560
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["train"]["total_timesteps"] == 2560


def _first_obs(cfg, seed):
    from tether_gym.envs import TetherFormationEnv

    return TetherFormationEnv(config=cfg).reset(seed=seed)[0]


def test_residual_run(tmp_path):
    config = REPO / "configs" / "train" / "ppo_residual.yaml"
    run_dir = train.train(small_args(tmp_path, "--total-timesteps", "512", "--config",
                                     str(config), "--scenario", "HaloDeployment"))
    meta = json.loads((run_dir / "model.json").read_text())
    committed = yaml.safe_load(config.read_text())
    assert meta["residual"] == "classical"
    assert meta["residual_scale"] == committed["HaloDeployment"]["residual_scale"]
    assert meta["train_config"]["residual"] == "classical"
    # a checkpoint of a residual run loads as the residual policy it is, and acts as the
    # final model (the last checkpoint is the final model)
    from tether_gym.agents.sb3_policy import SB3Policy

    (last,) = sorted((run_dir / "checkpoints").glob("model_*_steps.zip"))
    final, ckpt = SB3Policy.load(run_dir / "model.zip"), SB3Policy.load(last)
    assert ckpt.is_residual and ckpt.residual_scale == meta["residual_scale"]
    obs = np.stack([_first_obs(ckpt.cfg, seed) for seed in (0, 1)])
    assert np.array_equal(ckpt.predict(obs)[0], final.predict(obs)[0])
    assert (run_dir / "episode.rrd").is_file()


@pytest.mark.slow  # default suite: about 2 minutes
def test_validation_curve_is_logged_and_matches_an_independent_evaluation(tmp_path):
    """val_freq: the deterministic policy on validation seeds during training, appended to
    logs/validation.csv; the last row is what the evaluator gives the final model."""
    from tether_gym.agents.evaluate import evaluate

    args = small_args(tmp_path, "--set", "val_freq=1024", "--set", "val_episodes=3",
                      "--set", "checkpoint_freq=1024")
    with pytest.raises(KeyboardInterrupt):
        train.train(args, callbacks=[InterruptAfterCheckpoints(tmp_path, 1)])
    (run_dir,) = tmp_path.iterdir()
    rows = train.read_validation_csv(run_dir / "logs" / "validation.csv")
    # interrupted in the rollout that crossed 1024: that point is evaluated on resuming,
    # with the checkpoint's weights
    assert [r["num_timesteps"] for r in rows] == [0]
    train.train(train.parse_args(["--resume", str(run_dir), "--no-progress-bar"]))
    rows = train.read_validation_csv(run_dir / "logs" / "validation.csv")
    assert [r["num_timesteps"] for r in rows] == [0, 1024, 2048]  # no row twice
    assert rows[-1]["time_s"] >= rows[1]["time_s"]
    result = evaluate({"final": str(run_dir / "model.zip")}, "HaloRetrieval", n_episodes=3,
                      seed=5000, horizon_days=20)
    final = result.policies["final"]
    assert rows[-1]["success_rate"] == final.success_rate
    assert rows[-1]["return_mean"] == pytest.approx(float(np.mean(
        final.values("episode_return"))), rel=1e-9)


@pytest.mark.parametrize("argv, message", [
    (["--set", "val_seed=9990"], "val_seed = 9990 with val_episodes = 32: allowed val_seed"),
    (["--set", "val_freq=-1"], "val_freq = -1: allowed an integer >= 0"),
    (["--set", "n_stepz=64"], "unknown key 'n_stepz'.*allowed keys: .*n_steps"),
    (["--set", "n_steps=abc"], "n_steps = 'abc' has the wrong type: expected an integer"),
    (["--set", "policy_kwargs.activation_fn=sigmoid"], "activation_fn = 'sigmoid': allowed"),
    (["--set", "residual=pid"], "residual = 'pid': allowed none, classical"),
    (["--scenario", "HaloDeploy"], "--scenario: unknown scenario 'HaloDeploy' \\(did you "
                                   "mean 'HaloDeployment'\\?\\): allowed HaloStationkeeping, "
                                   "HaloDeployment"),
    (["--config", "nonexistent.yaml"], "no such file, nor a shipped training config"),
])
def test_bad_values_name_the_setting(tmp_path, argv, message):
    with pytest.raises(train.TrainConfigError, match=message):
        train.train(train.parse_args([*argv, "--out", str(tmp_path)]))
    assert not list(tmp_path.iterdir())  # nothing was started


def test_unknown_yaml_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("default:\n  learning_rate: 1.0e-3\nHaloDeployment:\n  gama: 0.99\n")
    with pytest.raises(train.TrainConfigError, match="unknown key 'gama'.*allowed keys: .*gamma"):
        train.train(train.parse_args(["--config", str(bad), "--out", str(tmp_path)]))
    bad.write_text("HaloDeploy:\n  gamma: 0.99\n")
    with pytest.raises(train.TrainConfigError, match="unknown block 'HaloDeploy'"):
        train.train(train.parse_args(["--config", str(bad), "--out", str(tmp_path)]))


@pytest.mark.parametrize("argv, message", [
    (["--algo", "a2c"], "argument --algo: invalid choice: 'a2c'"),
    (["--residual", "pid"], "argument --residual: invalid choice: 'pid'"),
    (["--total-timesteps", "-5"], "--total-timesteps = '-5': allowed a positive integer"),
    (["--n-envs", "two"], "--n-envs = 'two': allowed a positive integer"),
    (["--set", "n_steps"], "--set 'n_steps': expected KEY=VALUE"),
    (["--resume", "runs/x", "--algo", "sac"], "--algo cannot be given with it"),
])
def test_bad_flags(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        train.parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_committed_configs_are_valid():
    for path in train.CONFIG_DIR.glob("*.yaml"):
        if path.stem.startswith("rllib_"):  # the RLlib backend's: tests/test_rllib.py
            continue
        algo = path.stem.split("_")[0]
        blocks = train.load_train_yaml(path, algo)
        assert set(blocks) >= {"default", "HaloDeployment"}
        args = train.Args(algo=algo, config=str(path))
        cfg = train.resolve_train_config(args, "TetherGym/HaloDeployment-v1")
        assert 0.99 <= cfg["gamma"] <= 0.995  # episodes are ~460 steps
        kwargs = train.sb3_kwargs(cfg, n_actions=5)
        assert set(kwargs) <= set(train.sb3_defaults(algo))
    ppo = train.resolve_train_config(train.Args(), "TetherGym/HaloDeployment-v1")
    assert ppo["norm_obs"] and ppo["norm_reward"] and ppo["n_envs"] == 16


def test_the_v2_recipe_is_one_block_and_its_ids_find_their_blocks():
    """configs/train/ppo_v2.yaml: each task's block sets total_timesteps only, and a preview
    id (``TetherGymPreview/<Task>-v2``) reads its task's block, as a v1 id does."""
    from tether_gym.registration import PREVIEW_NAMESPACE, short_name

    path = train.CONFIG_DIR / "ppo_v2.yaml"
    raw = yaml.safe_load(path.read_text())
    assert all(set(block) == {"total_timesteps"} for name, block in raw.items()
               if name != "default")
    assert short_name(f"{PREVIEW_NAMESPACE}/HaloRetrieval-v2") == "HaloRetrieval"
    args = train.Args(algo="ppo", config=str(path))
    cfg = train.resolve_train_config(args, f"{PREVIEW_NAMESPACE}/HaloStationkeeping-v2")
    assert cfg["total_timesteps"] == raw["HaloStationkeeping"]["total_timesteps"]
    assert cfg["norm_obs"] is False and cfg["residual"] == "none"


def test_linear_schedule_as_in_the_zoo(tmp_path):
    """``learning_rate: lin_3e-4`` (rl-baselines3-zoo's notation) decays linearly to 0 over
    the run; a malformed one names the key."""
    cfg = train.resolve_train_config(train.parse_args(["--set", "learning_rate=lin_3e-4"]),
                                     "TetherGym/HaloRetrieval-v1")
    assert cfg["learning_rate"] == "lin_0.0003"  # stays readable in config.yaml
    schedule = train.sb3_kwargs(cfg, 5)["learning_rate"]
    assert schedule(1.0) == pytest.approx(3e-4) and schedule(0.25) == pytest.approx(7.5e-5)
    with pytest.raises(train.TrainConfigError, match="learning_rate"):
        train.resolve_train_config(train.parse_args(["--set", "learning_rate=lin_fast"]),
                                   "TetherGym/HaloRetrieval-v1")
    with pytest.raises(train.TrainConfigError, match="start > 0"):
        train.resolve_train_config(train.parse_args(["--set", "learning_rate=lin_0"]),
                                   "TetherGym/HaloRetrieval-v1")


def test_held_linear_schedule():
    """``learning_rate: lin_3e-4_from_0.6`` holds 3e-4 for the first 60 % of the run, then
    decays linearly to 0 at its end (by hand: at 80 % of the run, half of the decay is
    done); ``_from_0`` is the zoo's ``lin_``; a fraction outside [0, 1) names the key; and
    the schedule pickles (SB3 saves a model's schedules with cloudpickle)."""
    cfg = train.resolve_train_config(
        train.parse_args(["--set", "learning_rate=lin_3e-4_from_0.6"]),
        "TetherGym/HaloRetrieval-v1")
    assert cfg["learning_rate"] == "lin_0.0003_from_0.6"
    held = train.sb3_kwargs(cfg, 5)["learning_rate"]
    assert held(1.0) == held(0.5) == held(0.4) == pytest.approx(3e-4)
    assert held(0.2) == pytest.approx(1.5e-4) and held(0.0) == pytest.approx(0.0)
    zoo = train.sb3_kwargs(train.resolve_train_config(
        train.parse_args(["--set", "learning_rate=lin_3e-4_from_0"]),
        "TetherGym/HaloRetrieval-v1"), 5)["learning_rate"]
    for p in (1.0, 0.7, 0.25, 0.0):
        assert zoo(p) == pytest.approx(3e-4 * p)
    for bad in ("lin_3e-4_from_1", "lin_3e-4_from_-0.1", "lin_3e-4_from_late"):
        with pytest.raises(train.TrainConfigError, match="learning_rate"):
            train.resolve_train_config(train.parse_args(["--set", f"learning_rate={bad}"]),
                                       "TetherGym/HaloRetrieval-v1")
    import pickle

    back = pickle.loads(pickle.dumps(held))
    assert back(0.2) == pytest.approx(1.5e-4)


def test_train_reward_reaches_the_training_envs_only():
    """``train_reward`` (reward keys for training) changes the reward of the training envs;
    the validation and held-out evaluations build their envs from ``env_overrides`` alone,
    so a run's returns stay on the scenario's own reward; an unknown key is named."""
    from tether_gym.training.env import make_env

    args = train.parse_args(["--set", "train_reward.final_length_budget=3.0",
                             "--env-override", "horizon_days=20", "--n-envs", "2"])
    cfg = train.resolve_train_config(args, "TetherGym/HaloRetrieval-v1")
    default = train.resolve_train_config(train.parse_args([]), "TetherGym/HaloRetrieval-v1")
    # the --set key joins the block's own training reward (the retrieval's schedule tracking)
    assert default["train_reward"] == {"quality_budget": 5.0, "length_weight": 1.0}
    assert cfg["train_reward"] == {**default["train_reward"], "final_length_budget": 3.0}
    assert "final_length_budget" not in cfg["env_overrides"]
    _, base = make_env(cfg, seed=0)
    assert base.config.reward.final_length_budget == 3.0
    assert base.config.reward.quality_budget == 5.0
    assert base.config.task.horizon_days == 20.0
    assert make_env(default, seed=0)[1].config.reward.final_length_budget == 0.1
    # the validation and held-out envs: the scenario's own reward
    from tether_gym.envs import load_scenario

    own = load_scenario("halo_retrieval", **cfg["env_overrides"]).reward
    assert (own.quality_budget, own.length_weight, own.final_length_budget) == (0.5, 0.2, 0.1)
    with pytest.raises(train.TrainConfigError, match="'final_budget'.*final_length_budget"):
        train.resolve_train_config(train.parse_args(["--set", "train_reward.final_budget=3"]),
                                   "TetherGym/HaloRetrieval-v1")
    with pytest.raises(train.TrainConfigError, match="final_length_budget"):
        make_env(train.resolve_train_config(train.parse_args(
            ["--set", "train_reward.final_length_budget=-1.0"]),
            "TetherGym/HaloRetrieval-v1"), seed=0)


def test_training_config_is_one_pydantic_model_per_algorithm():
    """Frozen, extra keys forbidden, SB3's bounds in the field metadata; the cross-field rules
    (policy_kwargs against the policy, validation seeds below the held-out ones) are
    validators."""
    from pydantic import ValidationError

    from tether_gym.training.config import train_model

    ppo = train_model("ppo")
    cfg = ppo()
    with pytest.raises(ValidationError, match="frozen"):
        cfg.gamma = 0.5
    with pytest.raises(ValidationError, match="extra"):
        ppo(gama=0.99)
    assert any(getattr(m, "le", None) == 1.0 for m in ppo.model_fields["gamma"].metadata)
    assert ppo.model_fields["checkpoint_freq"].json_schema_extra["x-unit"] == "env steps"
    assert "target_kl" in ppo.model_fields and "target_kl" not in train_model("sac").model_fields
    with pytest.raises(ValidationError, match="val_seed = 9990"):
        ppo(val_seed=9990)
    with pytest.raises(ValidationError, match="unknown key 'foo'"):
        ppo(policy_kwargs={"foo": 1})


@pytest.mark.parametrize("algo, setting, message", [
    ("ppo", "gamma=1.5", "gamma = 1.5: allowed a number > 0 and <= 1"),
    ("sac", "ent_coef=-1", "ent_coef = -1: allowed a number >= 0"),
    ("ppo", "batch_size=2.5", "batch_size = 2.5 has the wrong type: expected an integer"),
    ("ppo", "learning_rate=fast", "learning_rate = 'fast' has the wrong type"),
    ("sac", "action_noise={type: pink}", "action_noise.type = 'pink'"),
    ("ppo", "action_noise={type: normal}", "unknown key 'action_noise'"),
    ("sac", "train_freq=[1, hour]", "train_freq = [1, 'hour'] has the wrong type: expected an "
                                    "integer or [n, 'step' | 'episode']"),
    ("sac", "action_noise={sigma: 0.1}", "action_noise.type is missing"),
])
def test_bad_sb3_values_name_the_setting(algo, setting, message):
    with pytest.raises(train.TrainConfigError) as err:
        train.resolve_train_config(train.Args(algo=algo, set=[setting]),
                                   "TetherGym/HaloRetrieval-v1")
    assert message in str(err.value)


def test_value_function_clip_schedule_reaches_sb3_as_a_schedule():
    cfg = train.resolve_train_config(train.Args(set=["clip_range_vf=lin_0.2"]),
                                     "TetherGym/HaloRetrieval-v1")
    schedule = train.sb3_kwargs(cfg, 5)["clip_range_vf"]
    assert schedule(1.0) == pytest.approx(0.2) and schedule(0.5) == pytest.approx(0.1)


def test_numbers_as_yaml_writes_them():
    cfg = train.resolve_train_config(
        train.Args(algo="sac", set=["learning_rate=3e-4", "total_timesteps=1e5",
                                    "ent_coef=auto_0.1", "train_freq=[1, step]"]),
        "TetherGym/HaloRetrieval-v1")
    assert cfg["learning_rate"] == 3e-4 and cfg["total_timesteps"] == 100_000
    assert isinstance(cfg["total_timesteps"], int)
    assert cfg["ent_coef"] == "auto_0.1" and cfg["train_freq"] == [1, "step"]


def test_training_json_schemas_are_current_and_accept_the_committed_configs():
    import jsonschema

    from tether_gym.training.config import json_schema, schema_path

    for algo in train.ALGOS:
        assert schema_path(algo).read_text() == json_schema(algo)
    for path in train.CONFIG_DIR.glob("*.yaml"):
        if path.stem.startswith("rllib_"):
            continue
        algo = path.stem.split("_")[0]
        validator = jsonschema.Draft202012Validator(json.loads(schema_path(algo).read_text()))
        data = yaml.safe_load(path.read_text())
        errors = [e.message for e in validator.iter_errors(data)]
        assert not errors, (path.name, errors)
        assert list(validator.iter_errors({"default": {"gamma": 2.0}}))
        assert list(validator.iter_errors({"HaloDeploy": {}}))


@pytest.mark.slow
def test_best_validation_model_is_kept_and_evaluated(tmp_path):
    """save_best: the model of the best validation row (success, then return) is kept as
    best_model.zip with its sidecar, loads as a policy that reproduces its validation row,
    and is evaluated beside the final model (row ``ppo-best``)."""
    from tether_gym.agents.evaluate import evaluate
    from tether_gym.agents.sb3_policy import SB3Policy
    from tether_gym.training.benchmark import _read_evaluation, read_run

    args = small_args(tmp_path, "--set", "val_freq=512", "--set", "val_episodes=3",
                      "--set", "save_best=true")
    run_dir = train.train(args)
    rows = train.read_validation_csv(run_dir / "logs" / "validation.csv")
    assert [r["num_timesteps"] for r in rows] == [0, 512, 1024, 1536, 2048]
    trained = [r for r in rows if r["num_timesteps"] > 0]  # the untrained row is no candidate
    best_row = max(trained, key=lambda r: (r["success_rate"], r["return_mean"]))
    first_best = next(r for r in trained if (r["success_rate"], r["return_mean"])
                      == (best_row["success_rate"], best_row["return_mean"]))
    meta = json.loads((run_dir / "best_model.json").read_text())
    assert meta["num_timesteps"] == first_best["num_timesteps"]  # ties keep the earlier one
    assert meta["validation"]["return_mean"] == first_best["return_mean"]
    policy = SB3Policy.load(run_dir / "best_model.zip")
    again = evaluate({"best": policy}, "HaloRetrieval", n_episodes=3, seed=5000,
                     horizon_days=20).policies["best"]
    assert float(np.mean(again.values("episode_return"))) == pytest.approx(
        first_best["return_mean"], rel=1e-9)
    assert _read_evaluation(run_dir / "evaluation.csv", "ppo") is not None
    # evaluated beside the final model, unless it is the final model (then once, as "ppo")
    is_final = first_best["num_timesteps"] == 2048
    assert (_read_evaluation(run_dir / "evaluation.csv", "ppo-best") is None) == is_final
    run = read_run(run_dir)
    assert np.isfinite(run.best_success)
    if is_final:
        assert (run.best_success, run.best_ret) == (run.success, run.ret)


@pytest.mark.parametrize("setting", [
    "action_frame=project", "action_frame=env", "reel_action=delta", "reel_delta_scale=1.0",
    "reel_delta_inward=3", "reel_in_pace=0.5", "reel_frame=modes",
    "reel_differential_scale=0.1"])
def test_removed_action_map_keys_are_refused_by_name(setting, tmp_path):
    """The training keys of the agent-side action maps, removed with them, are refused by
    name with the reason, from --set and from a training YAML, whatever their value."""
    key = setting.split("=")[0]
    reason = (f"'{key}' is no longer a training key: it belonged to the agent-side action "
              "maps, which were removed because the v2 tasks")
    with pytest.raises(train.TrainConfigError, match=f"--set {setting}: {reason}"):
        train.resolve_train_config(train.Args(set=[setting]), "TetherGym/HaloRetrieval-v1")
    path = tmp_path / "old.yaml"
    path.write_text(f"HaloRetrieval:\n  {key}: {setting.split('=')[1]}\n")
    with pytest.raises(train.TrainConfigError, match=f"old.yaml: HaloRetrieval: {reason}"):
        train.resolve_train_config(train.Args(config=str(path)), "TetherGym/HaloRetrieval-v1")


def test_a_run_saved_before_the_maps_were_removed_resumes_only_without_a_map(tmp_path):
    """--resume of a run whose config.yaml records the removed map keys: at their "no map"
    values they are dropped (the run goes on to look for its checkpoint), a map is refused
    naming the key."""
    cfg = train.resolve_train_config(train.Args(), "TetherGym/HaloRetrieval-v1")
    old = {**cfg, "action_frame": "env", "reel_action": "rate", "reel_delta_scale": 1.0,
           "reel_delta_inward": 1.0, "reel_in_pace": None, "reel_frame": "tether",
           "reel_differential_scale": 1.0}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"train": old}))
    with pytest.raises(train.TrainConfigError, match="no complete checkpoint"):
        train.train(train.Args(resume=str(tmp_path)))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"train": {**old,
                                                                    "reel_frame": "modes"}}))
    with pytest.raises(train.TrainConfigError, match="reel_frame = 'modes': the run was "
                                                     "trained through an agent-side action map"):
        train.train(train.Args(resume=str(tmp_path)))


def test_runs_started_together_get_their_own_directories(tmp_path):
    """Parallel runs (Tune trials) of one scenario, algorithm and seed started in the same
    second: each gets its own run directory (the name is claimed by an atomic mkdir; a check
    before creating it let two trials collide in CI)."""
    from concurrent.futures import ThreadPoolExecutor

    from tether_gym.training.run import _new_run_dir

    with ThreadPoolExecutor(8) as pool:
        dirs = list(pool.map(lambda _: _new_run_dir(tmp_path / "runs", "TetherGym/HaloRetrieval-v1",
                                                     "ppo", 0), range(8)))
    assert len(set(dirs)) == 8 and all(d.is_dir() for d in dirs)
    assert all(d.name.startswith("HaloRetrieval__ppo__0__") for d in dirs)


def test_env_side_actions_refuse_a_residual():
    """A scenario whose env shapes its actions (target reels, line thrust: the v2 tasks'
    actuators) takes no residual on the classical controller's rate commands."""
    from tether_gym.training.args import parse_args
    from tether_gym.training.config import resolve_train_config

    for side in (["--env-override", "reel_command=target"],
                 ["--env-override", "thrust_frame=tether_line"]):
        base = ["--scenario", "HaloStationkeeping", *side]
        cfg = resolve_train_config(parse_args(base), "TetherGym/HaloStationkeeping-v1")
        assert cfg["residual"] == "none"
        with pytest.raises(train.TrainConfigError, match="residual = 'classical' on TetherGym/"
                           "HaloStationkeeping-v1: its env shapes these actions itself"):
            resolve_train_config(parse_args([*base, "--residual", "classical"]),
                                 "TetherGym/HaloStationkeeping-v1")
