"""Scenario configs: shipped files load, bad settings give errors naming key, value, range."""

from __future__ import annotations

import json

import gymnasium as gym
import pytest
import yaml
from pydantic import ValidationError

from tether_gym.envs import config as C
from tether_gym.envs.config import ConfigError, load_scenario


def test_every_shipped_scenario_loads_and_round_trips():
    for name in C.scenario_names():
        cfg = load_scenario(name)
        assert cfg.n_tethers == 2
        assert load_scenario(config=cfg.to_dict()) == cfg
        assert load_scenario(config=yaml.safe_load(cfg.to_yaml())) == cfg


def test_formation_yaml_is_the_generated_template():
    assert (C.SCENARIO_DIR / "formation.yaml").read_text() == C.template_yaml()
    assert load_scenario("formation").replace(description="") == C.build_config({})


def test_paper_parameters_of_the_scenarios():
    dep = load_scenario("halo_deployment")
    assert dep.orbit.reference == "genesis_south"
    assert dep.formation.spin_nmean == 30.0
    # Eq. 27 with lambda_e = 0.3 from 50 to 500 m lasts ln(10)/0.3 tau = 446.18 days
    (t0, l0), (t1, l1) = dep.task.length_schedule
    assert (l0, l1) == ((50.0, 50.0), (500.0, 500.0))
    assert t1 == pytest.approx(446.18, abs=0.01)
    static = load_scenario("l2_static_reconfiguration")
    # Eq. 26 with lambda_C = 3e-5: 40 km in 51.79 days (physics notes)
    assert static.task.length_schedule[1][0] == pytest.approx(51.79, abs=0.01)
    assert static.orbit.reference == "l2_point"


@pytest.mark.parametrize(
    "overrides, fragments",
    [
        (dict(horizon_days=-5.0), ["task.horizon_days", "-5.0", "(0, 10000] days"]),
        (dict(spin_wieght=1.0), ["spin_wieght", "did you mean 'spin_weight'"]),
        (dict(max_thrust_newton="big"),
         ["actuators.max_thrust_newton", "'big'", "wrong type", "[0, 10] N"]),
        (dict(reference="moon"), ["orbit.reference", "'moon'", "'genesis_south'"]),
        (dict(tether_length_m=[100.0, 200.0, 300.0]), ["formation.tether_length_m", "N = 2"]),
        (dict(tether_length_m=5000.0), ["formation.tether_length_m[0]", "5000.0",
                                        "[150, 250] m"]),
        (dict(phi_deg=180.0), ["formation.phi_deg[0]", "180.0", "(0, 180) deg"]),
        (dict(length_schedule=[[0.0, 200.0], [0.0, 210.0]]), ["strictly increasing"]),
        (dict(mass_ratio_range=[0.2, 0.6]), ["randomization.mass_ratio_range", "1/N"]),
        (dict(max_steps_per_interval=1.5), ["physics.max_steps_per_interval", "1.5",
                                            "integer"]),
        (dict(equations="printed"), ["physics.equations", "'paper'"]),
        (dict(reward={"succes_bonus": 1.0}), ["reward.succes_bonus", "success_bonus"]),
        (dict(reel_governor="yes"), ["actuators.reel_governor", "'yes'", "true or false"]),
        (dict(governor_max_length_ratio=0.5),
         ["actuators.governor_max_length_ratio", "0.5", "[1, 1e+06]"]),
        (dict(alive_reward=1.0), ["alive_reward", "unknown setting"]),
        (dict(spin_range_nmean=[5.0, 1.0]), ["randomization.spin_range_nmean", "lo <= hi"]),
    ],
)
def test_bad_settings_name_key_value_and_range(overrides, fragments):
    with pytest.raises(ConfigError) as err:
        load_scenario("halo_stationkeeping", **overrides)
    for frag in fragments:
        assert frag in str(err.value), (frag, str(err.value))


def test_bad_yaml_file(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("task:\n  horizon_dayz: 10\n")
    with pytest.raises(ConfigError, match=r"unknown key task\.horizon_dayz .*horizon_days"):
        gym.make("TetherGym/Formation-v1", config=str(path))
    path.write_text("tasks:\n  horizon_days: 10\n")
    with pytest.raises(ConfigError, match=r"unknown section 'tasks'.*did you mean 'task'"):
        load_scenario(config=path)
    path.write_text("task: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(config=path)
    with pytest.raises(ConfigError, match="unknown scenario 'halo_deploy'"):
        load_scenario("halo_deploy")


def test_user_file_through_formation_v0(tmp_path):
    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump({
        "formation": {"sub_masses_kg": [50.0, 50.0, 50.0], "tether_length_m": 300.0},
        "task": {"length_schedule": [[0.0, 300.0]], "horizon_days": 20.0},
    }))
    env = gym.make("TetherGym/Formation-v1", config=str(path), control_interval_days=2.0)
    assert env.action_space.shape == (6,)
    assert env.observation_space.shape == (6 + 2 + 1 + 10 * 3 + 1,)
    cfg = env.unwrapped.config
    assert cfg.task.control_interval_days == 2.0
    assert cfg.formation.theta_deg is None  # evenly spaced
    obs, info = env.reset(seed=0)
    assert info["tether_length_m"].tolist() == pytest.approx([300.0] * 3)
    # evenly spaced at 120 deg: spacing errors zero
    assert max(abs(info["spacing_error_deg"])) < 1e-9


def test_section_and_leaf_overrides_are_typed():
    cfg = load_scenario("halo_deployment", reward={"spin_weight": 3}, horizon_days=10)
    assert cfg.reward.spin_weight == 3.0 and isinstance(cfg.reward.spin_weight, float)
    assert cfg.task.horizon_days == 10.0
    with pytest.raises(ConfigError, match="wrong type"):
        load_scenario("halo_deployment", spin_weight=True)


def test_describe_lists_every_key():
    table = C.describe()
    for sec, cls in C.SECTIONS.items():
        for key in cls.model_fields:
            assert f"`{sec}.{key}`" in table


def test_models_are_frozen_and_forbid_extra_keys():
    cfg = load_scenario("halo_retrieval")
    with pytest.raises(ValidationError, match="frozen"):
        cfg.task.horizon_days = 1.0
    with pytest.raises(ValidationError, match="extra"):
        C.TaskConfig(horizon_dayz=1.0)
    # the bounds are pydantic constraints in the field metadata, from the one declaration
    meta = C.TaskConfig.model_fields["horizon_days"].metadata
    assert any(getattr(m, "gt", None) == 0.0 for m in meta)
    assert any(getattr(m, "le", None) == 10_000.0 for m in meta)
    assert C.TaskConfig.model_fields["horizon_days"].json_schema_extra["x-unit"] == "days"


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(horizon_days=float("inf")), "task.horizon_days = inf is out of range: allowed "
                                          "(0, 10000] days"),
        (dict(sub_masses_kg=[]), "formation.sub_masses_kg = [] is empty"),
        (dict(sub_masses_kg=[1.0] * 9), "formation.sub_masses_kg has 9 entries: allowed 1..8"),
        (dict(length_schedule=[[-1.0, 200.0]]),
         "task.length_schedule[0][0] = -1.0 is out of range: allowed [0, 1e+05] days"),
        (dict(length_schedule=[[0.0, 200.0], [5.0, [200.0, -3.0]]]),
         "task.length_schedule[1][1][1] = -3.0 is out of range: allowed (0, 1e+09] m"),
        (dict(max_steps_per_interval="10"),
         "physics.max_steps_per_interval = '10' has the wrong type: expected an integer"),
        (dict(spin_range_nmean=[1.0]), "randomization.spin_range_nmean = [1.0] has the wrong "
                                       "type: expected [lo, hi]"),
        (dict(spin_weight=None), "reward.spin_weight = null is not allowed"),
        (dict(name=3), "name = 3 has the wrong type"),
        (dict(spin_nmen=3.0), "did you mean 'spin_nmean'"),
        (dict(spin_n=3.0), "'spin_n' was renamed 'spin_nmean'"),
    ],
)
def test_more_bad_settings(overrides, message):
    with pytest.raises(ConfigError) as err:
        load_scenario("halo_stationkeeping", **overrides)
    assert message in str(err.value)


def test_numpy_arrays_are_lists():
    """An array of N values is N values, as a list is (N from the masses included)."""
    import numpy as np

    cfg = C.build_config({"formation": {"sub_masses_kg": np.array([100.0, 100.0, 100.0])}})
    assert cfg.n_tethers == 3 and cfg.formation.tether_length_m == (200.0, 200.0, 200.0)
    with pytest.raises(ConfigError, match="formation.tether_length_m has 3 entries"):
        C.build_config({"formation": {"tether_length_m": np.array([200.0, 300.0, 400.0])}})


def test_integral_floats_are_integers():
    cfg = load_scenario("halo_retrieval", max_steps_per_interval=2.0e6)
    assert cfg.physics.max_steps_per_interval == 2_000_000
    assert isinstance(cfg.physics.max_steps_per_interval, int)


def test_json_schema_file_is_current_and_accepts_every_shipped_scenario():
    import jsonschema

    assert C.SCHEMA_PATH.read_text() == C.json_schema()
    schema = json.loads(C.SCHEMA_PATH.read_text())
    validator = jsonschema.Draft202012Validator(schema)
    for name in C.scenario_names():
        data = yaml.safe_load((C.SCENARIO_DIR / f"{name}.yaml").read_text())
        errors = list(validator.iter_errors(data))
        assert not errors, (name, [e.message for e in errors])
    # and it rejects what the models reject, with the unit in the field
    assert list(validator.iter_errors({"task": {"horizon_days": -5.0}}))
    assert list(validator.iter_errors({"task": {"horizon_dayz": 5.0}}))
    assert list(validator.iter_errors({"orbit": {"reference": "moon"}}))
    props = schema["$defs"]["TaskConfig"]["properties"]
    assert props["horizon_days"]["x-unit"] == "days"


def test_docs_table_is_current():
    from pathlib import Path

    doc = (Path(C.__file__).resolve().parents[2] / "docs" / "environments.md").read_text()
    assert C.describe() in doc


def test_a_scenario_file_may_build_on_a_base(tmp_path):
    """``base:`` names a shipped scenario or a file relative to this one; its settings come
    first.  The v2 tasks are their v1 files with other actuators."""
    v1, v2 = C.load_scenario("halo_retrieval"), C.load_scenario("halo_retrieval_v2")
    assert v2.name == "halo_retrieval_v2" and v2.actuators.reel_command == "schedule"
    assert v2.task == v1.task and v2.reward == v1.reward and v2.formation == v1.formation
    (tmp_path / "a.yaml").write_text("base: halo_retrieval\nname: a\ntask:\n"
                                     "  horizon_days: 100.0\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.yaml").write_text("base: ../a.yaml\nname: b\n")
    b = C.load_scenario(tmp_path / "sub" / "b.yaml")
    assert (b.name, b.task.horizon_days, b.formation) == ("b", 100.0, v1.formation)
    (tmp_path / "c.yaml").write_text("base: d.yaml\n")
    (tmp_path / "d.yaml").write_text("base: c.yaml\n")
    with pytest.raises(ConfigError, match="a cycle of base files"):
        C.load_scenario(tmp_path / "c.yaml")
    (tmp_path / "e.yaml").write_text("base: nowhere.yaml\n")
    with pytest.raises(ConfigError, match="base = 'nowhere.yaml'.*no such file"):
        C.load_scenario(tmp_path / "e.yaml")
    (tmp_path / "f.yaml").write_text("base: halo_retreival\n")
    with pytest.raises(ConfigError, match="unknown scenario 'halo_retreival'"):
        C.load_scenario(tmp_path / "f.yaml")
