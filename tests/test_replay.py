"""tether_gym.replay: an episode written as a rerun recording and read back."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from tether_gym.envs import core  # noqa: E402
from tether_gym.replay import record_episode, resolve_env_id  # noqa: E402

ENV_ID = "TetherGym/HaloDeployment-v0"
N_TETHERS = 2


class ZeroPolicy:
    """Hold every reel and never thrust."""

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros(N_TETHERS + 3, dtype=np.float32), state


def read_series(path) -> dict[str, dict[str, np.ndarray]]:
    """{entity path: {column name: values ordered by step}} of every temporal chunk."""
    out: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(path).stream():
        table = chunk.to_record_batch().to_pydict()
        cols = out.setdefault(chunk.entity_path, {})
        for name, values in table.items():
            cols.setdefault(name, []).extend(values)
    series = {}
    for entity, cols in out.items():
        if "step" in cols:
            order = np.argsort(cols["step"])
            series[entity] = {k: [v[i] for i in order] for k, v in cols.items()}
        else:
            series[entity] = cols
    return series


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "episode.rrd"
    summary = record_episode(ZeroPolicy(), "HaloDeployment", path, seed=3, horizon_days=5.0)
    return path, summary


def test_summary(recording):
    path, summary = recording
    assert summary["steps"] == 5  # 5 days at one-day control intervals
    assert summary["termination_reason"] == "truncated"
    assert summary["path"] == str(path)
    # the return is the sum of the env's rewards for the same seed
    env = gym.make(ENV_ID, horizon_days=5.0)
    env.reset(seed=3)
    total = sum(env.step(np.zeros(N_TETHERS + 3))[1] for _ in range(5))
    assert summary["return"] == pytest.approx(total, rel=0, abs=1e-12)
    # written atomically: only the file itself is left in the directory
    assert sorted(p.name for p in path.parent.iterdir()) == ["episode.rrd"]


def test_entity_paths(recording):
    path, _ = recording
    entities = set(read_series(path))
    expected = {"/series/spin_n", "/series/halo_deviation_km", "/series/delta_v_m_s",
                "/events/termination", "/orbit/reference", "/orbit/parent"}
    for key in ("tether_length_m", "tension_n", "phi_deviation_deg"):
        expected |= {f"/series/{key}/{i}" for i in range(N_TETHERS)}
    expected |= {f"/series/reward/{k.removeprefix('reward_')}" for k in core.REWARD_KEYS}
    assert expected <= entities


def test_series_equal_the_episode(recording):
    path, _ = recording
    series = read_series(path)
    # the same episode again: reset with the same seed, zero actions
    env = gym.make(ENV_ID, horizon_days=5.0)
    _, info = env.reset(seed=3)
    infos = [info]
    for _ in range(5):
        infos.append(env.step(np.zeros(N_TETHERS + 3))[4])
    for i in range(N_TETHERS):
        logged = series[f"/series/tension_n/{i}"]
        assert logged["step"] == list(range(6))  # the reset state, then one row per step
        np.testing.assert_array_equal([v[0] for v in logged["Scalars:scalars"]],
                                      [inf["tension_n"][i] for inf in infos])
        lengths = series[f"/series/tether_length_m/{i}"]["Scalars:scalars"]
        np.testing.assert_array_equal([v[0] for v in lengths],
                                      [inf["tether_length_m"][i] for inf in infos])
    spin = series["/series/reward/spin"]
    assert spin["step"] == list(range(1, 6))
    np.testing.assert_array_equal([v[0] for v in spin["Scalars:scalars"]],
                                  [inf["reward_spin"] for inf in infos[1:]])
    # mission time in seconds on a duration timeline, 1 day per step
    days = np.array(series["/series/spin_n"]["mission_time_days"], dtype="timedelta64[ns]")
    np.testing.assert_allclose(days / np.timedelta64(86_400, "s"), np.arange(6.0))
    text = series["/events/termination"]["TextLog:text"]
    assert len(text) == 1 and "truncated" in str(text[0])


def test_orbit(recording):
    path, _ = recording
    series = read_series(path)
    env = gym.make(ENV_ID, horizon_days=5.0)
    env.reset(seed=3)
    parent = [env.unwrapped.parent_position_km.copy()]
    for _ in range(5):
        env.step(np.zeros(N_TETHERS + 3))
        parent.append(env.unwrapped.parent_position_km.copy())
    strips = series["/orbit/reference"]["LineStrips3D:strips"]
    track = np.asarray(strips[-1][0], dtype=float)
    np.testing.assert_allclose(track, env.unwrapped._batch.reference.track_km() / 1000.0,
                               rtol=1e-6)  # float32 in the file
    logged = np.array([p[0] for p in series["/orbit/parent"]["Points3D:positions"]])
    np.testing.assert_allclose(logged, np.array(parent) / 1000.0, rtol=1e-6)


def test_max_steps_and_names(tmp_path):
    summary = record_episode(ZeroPolicy(), "halo_deployment", tmp_path / "sub" / "ep.rrd",
                             seed=0, max_steps=2)
    assert summary["steps"] == 2 and summary["termination_reason"] == "max_steps"
    assert resolve_env_id("HaloRetrieval") == "TetherGym/HaloRetrieval-v0"
    assert resolve_env_id("TetherGym/HaloRetrieval-v0") == "TetherGym/HaloRetrieval-v0"
    with pytest.raises(ValueError, match="HaloDeployment"):
        resolve_env_id("HaloDeploy")
