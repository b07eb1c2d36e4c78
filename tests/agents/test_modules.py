"""The evaluation's modules: ``agents.evaluate`` is the command and re-exports, as the same
objects, every public name of the modules it was split into."""

from __future__ import annotations

import pytest

from tether_gym.agents import evaluate, panel, policies, readme, results, runner, simple
from tether_gym.registration import task_stem

OWNERS = (simple, policies, runner, results, panel, readme)

#: The names other code imports from agents.evaluate (tether_gym/, agents/, tests/).
IMPORTED = ("DEFAULT_SEED", "EpisodeResult", "NoisyPolicy", "ObservationNoisePolicy",
            "PANEL_TASKS", "PAPER_LAW", "PRETRAINED_DIR", "PolicyEvaluation", "RandomPolicy",
            "ZeroPolicy", "describe_success", "evaluate", "main", "make_policy",
            "panel_policies", "replace_between_markers", "run_policy_batch",
            "run_scalar_episode", "task_stem", "update_readme_panel")


@pytest.mark.parametrize("owner", OWNERS, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_command_reexports_the_same_objects(owner):
    for name in owner.__all__:
        assert name in evaluate.__all__, name
        assert getattr(evaluate, name) is getattr(owner, name), name


def test_every_name_of_the_old_module_is_still_there():
    assert set(IMPORTED) <= set(evaluate.__all__)
    for name in evaluate.__all__:
        assert hasattr(evaluate, name), name
    assert evaluate.task_stem is task_stem
    assert evaluate.evaluate is runner.evaluate and evaluate.make_policy is policies.make_policy


def test_usage_names_the_console_command():
    assert evaluate.build_parser().prog == "tether-gym evaluate"
