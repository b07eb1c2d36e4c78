"""The policies read a scenario's numbers from ``core.env_params``: none builds a batch."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents import base
from tether_gym.agents.classical import ClassicalController
from tether_gym.envs import core, load_scenario


@pytest.mark.parametrize("scenario", ["halo_deployment", "l2_static_reconfiguration"])
def test_policies_build_no_batch(scenario, monkeypatch):
    cfg = load_scenario(scenario)
    p = core.env_params(cfg)

    def no_batch(*args, **kwargs):
        raise AssertionError("a policy built a FormationBatch")

    monkeypatch.setattr(core.FormationBatch, "__init__", no_batch)
    decoder = base.observation_decoder.__wrapped__(cfg)
    assert decoder.scales is p.obs_scales
    ctrl = ClassicalController(cfg)
    assert ctrl.dt_tau == p.dt and ctrl.total_mass == p.total_mass_kg
    assert ctrl.mu is p.nominal_mass_ratios
    obs = np.zeros((1, p.obs_size))
    obs[0, -1] = 1.0
    assert ctrl.predict(obs)[0].shape == (1, cfg.n_tethers + 3)
