"""``core.env_params``: the scenario's numbers as a pure function of the config.

Equal configs give one (cached) :class:`~tether_gym.envs.core.EnvParams`, which an uncached
call reproduces field by field; it builds no batch, every array in it is read-only, and the
batch's own attributes are its fields.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tether_gym.envs import SCENARIOS, core, load_scenario
from tether_gym.envs.observation import ObservationDecoder

from .conftest import ENV_IDS


def _arrays(x, path="params"):
    """(path, array) of every array reachable from x (tuples and dataclasses, recursively)."""
    if isinstance(x, np.ndarray):
        yield path, x
    elif isinstance(x, tuple):
        names = getattr(x, "_fields", range(len(x)))
        for name, v in zip(names, x, strict=True):
            yield from _arrays(v, f"{path}.{name}")
    elif dataclasses.is_dataclass(x):
        for f in dataclasses.fields(x):
            yield from _arrays(getattr(x, f.name), f"{path}.{f.name}")


@pytest.fixture(params=ENV_IDS)
def cfg(request):
    return load_scenario(SCENARIOS[request.param])


def test_env_params_is_pure_and_cached(cfg):
    p = core.env_params(cfg)
    assert core.env_params(cfg) is p
    assert core.env_params(load_scenario(cfg.name)) is p  # an equal config: the same instance
    fresh = core.env_params.__wrapped__(cfg)  # uncached: recomputed from the config alone
    assert fresh is not p
    assert fresh == p
    assert fresh.params == p.params
    changed = core.env_params(cfg.model_copy(update={"task": cfg.task.model_copy(
        update={"control_interval_days": 2.0 * cfg.task.control_interval_days})}))
    assert changed != p


def test_env_params_builds_no_batch(cfg, monkeypatch):
    def no_batch(*args, **kwargs):
        raise AssertionError("env_params built a FormationBatch")

    monkeypatch.setattr(core.FormationBatch, "__init__", no_batch)
    p = core.env_params.__wrapped__(cfg)
    p.observation_decoder().schedule_m(np.arange(3))


def test_env_params_is_immutable(cfg):
    p = core.env_params(cfg)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.dt = 1.0
    with pytest.raises(TypeError):
        hash(p)
    arrays = dict(_arrays(p))
    assert {"params.l0", "params.task.wl", "params.task.ref_states", "params.obs_low",
            "params.obs_scales.lscale", "params.reference.mode.vectors"} <= set(arrays)
    for path, a in arrays.items():
        assert not a.flags.writeable, path
    with pytest.raises(ValueError):
        p.task.wl[0, 0] = 0.0


def test_batch_takes_its_numbers_from_env_params(cfg):
    p = core.env_params(cfg)
    b = core.FormationBatch(cfg, 2, parallel=False)
    assert b.env_params is p
    assert b.params == p.params
    for name in ("task", "obs_scales", "reference", "l0", "nominal_mass_ratios", "obs_low",
                 "obs_high"):
        assert getattr(b, name) is getattr(p, name), name
    assert (b.dt, b.horizon_steps, b.n_tethers, b.total_mass_kg, b.obs_size, b.model) == (
        p.dt, p.horizon_steps, p.n_tethers, p.total_mass_kg, p.obs_size, p.model)
    assert p.params.dt == p.dt and p.params.horizon == p.horizon_steps
    assert p.horizon_steps == core.horizon_steps(cfg.task)
    assert p.obs_size == core.observation_size(cfg.n_tethers) == p.obs_low.size


def test_decoder_from_params_is_the_batch_decoder(cfg):
    p = core.env_params(cfg)
    b = core.FormationBatch(cfg, 1, parallel=False)
    b.reset_member(0, np.random.default_rng(0))
    obs = b.obs.copy()
    ours = ObservationDecoder.from_params(p).decode(obs)
    theirs = b.observation_decoder().decode(obs)
    for f in dataclasses.fields(ours):
        np.testing.assert_array_equal(getattr(ours, f.name), getattr(theirs, f.name), f.name)
    steps = np.array([0, 1, p.horizon_steps])
    for x, y in zip(p.schedule_m(steps), b.schedule_m(steps), strict=True):
        np.testing.assert_array_equal(x, y)
