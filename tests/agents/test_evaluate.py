"""Held-out evaluation on the vector env: the paper's laws, the tables, the CLI."""

from __future__ import annotations

import csv
import io
from dataclasses import replace

import numpy as np
import pytest

from agents.evaluate import (
    DEFAULT_SEED,
    EpisodeResult,
    SuccessCriteria,
    evaluate,
    main,
    make_policy,
    replace_between_markers,
    run_scalar_episode,
)
from agents.laws import ExponentialLawPolicy
from tether_gym.envs import TetherFormationEnv, load_scenario


def test_exponential_deployment_fails_on_slack_as_in_the_paper():
    result = evaluate(["exponential"], "HaloDeployment", n_episodes=4)
    ev = result.policies["exponential"]
    assert [e.seed for e in ev.episodes] == [DEFAULT_SEED + i for i in range(4)]
    assert ev.success_rate == 0.0
    s = ev.summary()
    assert s["most_common_end"] == "slack_tether"
    assert all(e.end_reason == "slack_tether" for e in ev.episodes)
    assert all(e.time_days < 446.18 and e.min_tension_n <= 0.0 for e in ev.episodes)


def test_exponential_retrieval_reaches_the_horizon_spun_up():
    """Retrieval keeps the plane (Fig. 12) and spins up ~100-fold by angular momentum."""
    result = evaluate({"exp": ExponentialLawPolicy(load_scenario("halo_retrieval"))},
                      "TetherGym/HaloRetrieval-v1", n_episodes=4)
    ev = result.policies["exp"]
    print("\n" + result.to_markdown())
    assert all(e.end_reason == "truncated" and e.time_days == 460.0 for e in ev.episodes)
    assert all(e.final_spin_n > 2000.0 for e in ev.episodes)
    assert all(e.final_target_error_m < 0.5 for e in ev.episodes)
    assert all(e.max_phi_deviation_deg < 10.0 for e in ev.episodes)
    assert ev.success_rate == 1.0


def test_the_batch_gives_the_scalar_envs_episodes_exactly():
    """Two seeds: one slackens at ~185 d, the other runs to the 200 d horizon (its row keeps
    stepping after the first has ended and been reset)."""
    overrides = dict(horizon_days=200.0)
    result = evaluate(["exponential"], "halo_deployment", n_episodes=2, seed=DEFAULT_SEED,
                      **overrides)
    batch = result.policies["exponential"].episodes
    assert {e.end_reason for e in batch} == {"slack_tether", "truncated"}
    env = TetherFormationEnv("halo_deployment", **overrides)
    policy = ExponentialLawPolicy(env.config)
    for i, ep in enumerate(batch):
        scalar = run_scalar_episode(policy, env, DEFAULT_SEED + i)
        assert scalar.episode_return == ep.episode_return  # exact
        assert scalar == ep


def test_success_criteria():
    cfg = load_scenario("halo_retrieval")
    good = EpisodeResult(seed=0, episode_return=1.0, steps=460, end_reason="truncated",
                         time_days=460.0, final_length_error_m=0.1, final_target_error_m=0.1,
                         final_tether_length_m=(50.9, 49.1), min_tension_n=1e-7,
                         max_phi_deviation_deg=19.0, max_spacing_error_deg=19.0,
                         max_halo_deviation_km=999.0, delta_v_m_s=0.0, final_spin_n=2.0)
    c = SuccessCriteria()
    assert c.failures(good, cfg) == ()
    assert c.failures(replace(good, end_reason="slack_tether"), cfg) == ("ended: slack_tether",)
    assert c.failures(replace(good, final_tether_length_m=(51.1, 50.0)), cfg) == \
        ("final length",)
    assert c.failures(replace(good, max_phi_deviation_deg=21.0), cfg) == ("plane",)
    assert c.failures(replace(good, max_spacing_error_deg=21.0), cfg) == ("spacing",)
    assert c.failures(replace(good, final_spin_n=0.9), cfg) == ("spin",)
    assert c.failures(replace(good, max_halo_deviation_km=1001.0), cfg) == ("halo",)
    # 2 % of a 500 m target is 10 m; the static scenario asks for no spin
    static = load_scenario("l2_static_reconfiguration")
    back = replace(good, final_tether_length_m=(10_150.0, 9_850.0), final_spin_n=0.0,
                   waypoint_lengths_m=((49_100.0, 50_900.0),))
    assert c.failures(back, static) == ()
    # the round trip's turnaround (50 km at 51.79 days) is a waypoint too: staying at 10 km
    # (the constant law) or ending before it fails
    assert c.failures(replace(back, waypoint_lengths_m=((10_000.0, 10_000.0),)), static) == \
        ("waypoint 1",)
    assert c.failures(replace(back, waypoint_lengths_m=((np.nan, np.nan),)), static) == \
        ("waypoint 1",)
    assert c.failures(replace(back, waypoint_lengths_m=()), static) == ("waypoint 1",)


def test_waypoints_are_probed_at_their_time():
    """The linear law on the round trip: its lengths at the turnaround are the scalar env's
    at the first step at or after 51.79 days (step 104 of 0.5 days), and it fails there."""
    res = evaluate(["linear"], "L2StaticReconfiguration", n_episodes=2, seed=0)
    env = TetherFormationEnv("l2_static_reconfiguration")
    policy = make_policy("linear", env.config)
    t_k = env.config.task.length_schedule[1][0]
    for i, ep in enumerate(res.policies["linear"].episodes):
        obs, _ = env.reset(seed=i)
        while True:
            obs, _, _, _, info = env.step(policy.predict(obs)[0])
            if info["time_days"] >= t_k:
                break
        assert info["time_days"] == 52.0
        assert ep.waypoint_lengths_m == (tuple(float(x) for x in info["tether_length_m"]),)
        assert "waypoint 1" in ep.failures  # 30 km, not 50 km


@pytest.mark.parametrize("horizon_days", [200.0, 30.0])
def test_round_trip_batch_equals_scalar(horizon_days):
    """With an intermediate waypoint, reached (200 d) or beyond the horizon (30 d): the batch
    and the scalar runners give equal results, and a waypoint after the last step is not
    checked."""
    res = evaluate(["constant"], "L2StaticReconfiguration", n_episodes=2, seed=0,
                   horizon_days=horizon_days)
    env = TetherFormationEnv("l2_static_reconfiguration", horizon_days=horizon_days)
    policy = make_policy("constant", env.config)
    for i, ep in enumerate(res.policies["constant"].episodes):
        assert run_scalar_episode(policy, env, i) == ep
    fails = {f for ep in res.policies["constant"].episodes for f in ep.failures}
    assert ("waypoint 1" in fails) == (horizon_days > 51.79)

def test_tables_are_written(tmp_path):
    result = evaluate(["exponential", "constant"], "HaloRetrieval", n_episodes=3,
                      horizon_days=20.0)
    written = result.write(tmp_path / "out", markdown=tmp_path / "table.md")
    names = sorted(p.name for p in written)
    assert names == ["halo_retrieval.csv", "halo_retrieval_episodes.csv", "table.md"]
    md = (tmp_path / "table.md").read_text()
    assert md.startswith("| policy | episodes | success |")
    assert "`exponential` | 3 |" in md and "`constant` | 3 |" in md
    assert "horizon_days = 20.0" in md
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out/halo_retrieval.csv").read_text())))
    assert [r["policy"] for r in rows] == ["exponential", "constant"]
    assert float(rows[1]["final_target_error_m"]) == pytest.approx(450.0)  # never reeled
    episodes = (tmp_path / "out/halo_retrieval_episodes.csv").read_text().splitlines()
    assert len(episodes) == 1 + 6
    assert not list(tmp_path.glob("**/*.tmp"))


def test_cli_writes_the_tables_and_replaces_the_readme_section(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# title\n\n<!-- eval:halo_retrieval start -->\nold table\n"
                      "<!-- eval:halo_retrieval end -->\n\nafter\n")
    code = main(["--scenario", "HaloRetrieval", "--policies", "exponential", "--episodes", "2",
                 "--seed", "10000", "--out", str(tmp_path / "out"), "--csv",
                 str(tmp_path / "t.csv"), "--readme", str(readme), "--set",
                 "horizon_days=10"])
    assert code == 0
    out = capsys.readouterr().out
    assert "| `exponential` | 2 |" in out
    text = readme.read_text()
    assert "old table" not in text
    assert text.startswith("# title\n\n<!-- eval:halo_retrieval start -->\n| policy |")
    assert text.endswith("<!-- eval:halo_retrieval end -->\n\nafter\n")
    assert (tmp_path / "t.csv").is_file() and (tmp_path / "out/halo_retrieval.md").is_file()
    assert not (tmp_path / "out/halo_retrieval.csv").exists()  # --csv put it elsewhere
    # markers of another scenario: a clear error, the file untouched
    before = readme.read_text()
    with pytest.raises(SystemExit) as exc:
        main(["--scenario", "HaloDeployment", "--policies", "constant", "--episodes", "1",
              "--set", "horizon_days=2", "--readme", str(readme)])
    assert exc.value.code == 2
    assert "<!-- eval:halo_deployment start -->" in capsys.readouterr().err
    assert readme.read_text() == before


def test_marker_replacement_accepts_the_short_name():
    text = "a\n<!-- eval:HaloRetrieval start -->\nx\n<!-- eval:HaloRetrieval end -->\nb"
    new = replace_between_markers(text, ["halo_retrieval", "HaloRetrieval"], "| t |\n")
    assert new == "a\n<!-- eval:HaloRetrieval start -->\n| t |\n<!-- eval:HaloRetrieval end -->\nb"
    with pytest.raises(ValueError, match="markers not found"):
        replace_between_markers("no markers", ["halo_retrieval"], "t")


def test_bad_policy_names_and_paths_are_clear_errors(tmp_path, capsys):
    cfg = load_scenario("halo_retrieval")
    with pytest.raises(ValueError, match=r"unknown policy 'expo'.*exponential.*classical.*zip"):
        make_policy("expo", cfg)
    with pytest.raises(FileNotFoundError, match="missing.zip"):
        make_policy(str(tmp_path / "missing.zip"), cfg)
    with pytest.raises(TypeError):
        make_policy("exponential:no_such_argument=1", cfg)
    assert make_policy("exponential:lead_fraction=1.0", cfg).lead_fraction == 1.0
    with pytest.raises(SystemExit) as exc:
        main(["--scenario", "HaloRetrieval", "--policies", "nope"])
    assert exc.value.code == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown scenario"):
        evaluate(["constant"], "NoSuchScenario", n_episodes=1)


def test_classical_controller_runs_through_the_evaluation():
    pytest.importorskip("agents.classical")
    result = evaluate(["classical", "constant"], "HaloStationkeeping", n_episodes=2,
                      horizon_days=5.0)
    ev = result.policies["classical"]
    assert len(ev.episodes) == 2
    assert all(np.isfinite(e.episode_return) for e in ev.episodes)
