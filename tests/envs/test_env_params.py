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
from tether_gym.physics import units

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


def test_decoder_from_params_reads_the_batch_state(cfg):
    """The decoder built from the params reads the reset formation's own state back (lengths
    and rates to float32 rounding, the clock at the start), and the schedule from the params
    starts and ends at the config's first and last waypoints."""
    p = core.env_params(cfg)
    b = core.FormationBatch(cfg, 1, parallel=False)
    b.reset_member(0, np.random.default_rng(0))
    d = ObservationDecoder.from_params(p).decode(b.obs.copy())
    np.testing.assert_allclose(d.tether_length_m[0], units.nd_to_m(b.l[0]), rtol=2e-6)
    assert d.time_days[0] == pytest.approx(0.0, abs=1e-9)
    first, last = cfg.task.length_schedule[0], cfg.task.length_schedule[-1]
    sched, _ = p.schedule_m(np.array([0]))
    np.testing.assert_allclose(sched[0], first[1], rtol=1e-12)
    if cfg.task.horizon_days >= last[0]:
        sched, _ = p.schedule_m(np.array([p.horizon_steps]))
        np.testing.assert_allclose(sched[0], last[1], rtol=1e-9)
