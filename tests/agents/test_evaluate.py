"""Held-out evaluation on the vector env: success read from the env, the policies of the
panel, the tables, the CLI."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from tether_gym.agents.evaluate import (
    DEFAULT_SEED,
    EpisodeResult,
    NoisyPolicy,
    PolicyEvaluation,
    RandomPolicy,
    ZeroPolicy,
    describe_success,
    evaluate,
    main,
    make_policy,
    replace_between_markers,
    run_scalar_episode,
)
from tether_gym.agents.laws import ExponentialLawPolicy
from tether_gym.envs import TetherFormationEnv, load_scenario


def test_exponential_deployment_loses_the_spin():
    """The paper's law never succeeds on the deployment: the spin is lost (Fig. 11) and the
    final length is short of 500 m."""
    result = evaluate(["exponential"], "HaloDeployment", n_episodes=4)
    ev = result.policies["exponential"]
    assert [e.seed for e in ev.episodes] == [DEFAULT_SEED + i for i in range(4)]
    assert ev.success_rate == 0.0
    assert all("spin" in e.failures and "final length" in e.failures for e in ev.episodes)
    assert all(e.final_spin_nmean < 1.0 for e in ev.episodes)
    assert ev.summary()["most_common_failure_count"] == 4


def _ep(seed, failures):
    return EpisodeResult(seed=seed, episode_return=0.0, steps=1, end_reason="truncated",
                         time_days=1.0, final_length_error_m=0.0, final_target_error_m=0.0,
                         final_tether_length_m=(1.0,), min_tension_newton=1.0,
                         max_phi_deviation_deg=0.0, max_spacing_error_deg=0.0,
                         max_halo_deviation_km=0.0, delta_v_m_s=0.0, final_spin_nmean=1.0,
                         success=not failures, failures=failures)


@pytest.mark.parametrize("failures, expected", [
    ([(), ()], ("", 0)),
    ([("spin", "final length"), ("final length",), ()], ("final length", 2)),
    ([("spin",), ("plane",)], ("plane", 1)),  # a tie: the env's order of the conditions
    ([("halo",), ("ended: slack_tether", "final length")], ("ended: slack_tether", 1)),
])
def test_most_common_failure(failures, expected):
    s = PolicyEvaluation("p", [_ep(i, f) for i, f in enumerate(failures)]).summary()
    assert (s["most_common_failure"], s["most_common_failure_count"]) == expected
    assert s["success_rate"] == sum(not f for f in failures) / len(failures)


def test_exponential_retrieval_reaches_the_horizon_spun_up():
    """Retrieval keeps the plane (Fig. 12) and spins up ~100-fold by angular momentum."""
    result = evaluate({"exp": ExponentialLawPolicy(load_scenario("halo_retrieval"))},
                      "TetherGym/HaloRetrieval-v1", n_episodes=4)
    ev = result.policies["exp"]
    assert all(e.end_reason == "truncated" and e.time_days == 460.0 for e in ev.episodes)
    assert all(e.final_spin_nmean > 2000.0 for e in ev.episodes)
    assert all(e.final_target_error_m < 0.5 for e in ev.episodes)
    assert all(e.max_phi_deviation_deg < 10.0 for e in ev.episodes)
    assert ev.success_rate == 1.0
    assert all(e.failures == () for e in ev.episodes)
    assert ev.summary()["most_common_failure"] == ""


def _scalar_last_info(policy, env, seed):
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "seed_episodes"):
        policy.seed_episodes([seed])
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            return info


def test_success_and_failures_are_the_envs():
    """Each episode's success and failures are its last info's is_success and
    success_failures, and the scenario's success section is what decides them."""
    short = dict(horizon_days=30.0)
    res = evaluate(["classical", "random"], "HaloStationkeeping", n_episodes=2, seed=0, **short)
    env = TetherFormationEnv("halo_stationkeeping", **short)
    for name in ("classical", "random"):
        policy = make_policy(name, env.config)
        for i, ep in enumerate(res.policies[name].episodes):
            info = _scalar_last_info(policy, env, i)
            assert ep.success == info["is_success"]
            assert ", ".join(ep.failures) == info["success_failures"]
    assert res.policies["classical"].success_rate == 1.0
    assert res.policies["random"].success_rate == 0.0
    assert "plane" in res.policies["random"].episodes[0].failures
    # a stricter criterion through the config: the same episodes now fail on the plane
    strict = evaluate(["classical"], "HaloStationkeeping", n_episodes=2, seed=0,
                      success={"max_phi_deviation_deg": 1e-6}, **short)
    assert strict.policies["classical"].success_rate == 0.0
    assert all(e.failures == ("plane",) for e in strict.policies["classical"].episodes)
    assert "max |φ−90°| ≤ 1e-06°" in strict.caption()
    with pytest.raises(TypeError, match="is_success"):
        evaluate(["classical"], "HaloStationkeeping", n_episodes=1, criteria=None)


def test_describe_success_is_built_from_the_config():
    cfg = load_scenario("halo_deployment", success={"length_tolerance_fraction": 0.05,
                                                    "halo_tolerance_km": 500.0})
    text = describe_success(cfg.success, cfg)
    assert "max(1 m, 5 %)" in text and "≤ 500 km" in text and "spin at end ≥ 1 n" in text
    assert "turnaround" not in text  # one leg: no intermediate waypoint
    static = load_scenario("l2_static_reconfiguration")
    text = describe_success(static.success, static)
    assert "spin" not in text  # the static scenario asks for no spin
    assert "turnaround" in text


@pytest.mark.parametrize("spec, scenario", [("random", "halo_stationkeeping"),
                                            ("classical:noise=0.1", "l2_static_reconfiguration")])
def test_the_batch_gives_the_scalar_envs_episodes_exactly(spec, scenario):
    """Episodes of different lengths (the frozen rows of the batch; random actions leave the
    station-keeping's halo or slacken its tethers at different steps), and noise seeded per
    episode: each row of the batch is the scalar episode of its seed, bit for bit."""
    res = evaluate([spec], scenario, n_episodes=3, seed=0)
    batch = res.policies[spec].episodes
    env = TetherFormationEnv(scenario)
    policy = make_policy(spec, env.config)
    for i, ep in enumerate(batch):
        scalar = run_scalar_episode(policy, env, i)
        assert scalar.episode_return == ep.episode_return  # exact
        assert scalar == ep
    if spec == "random":
        assert len({e.steps for e in batch}) > 1  # rows ended at different steps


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
        assert max(ep.waypoint_lengths_m[0]) < 0.98 * 50_000.0
        assert "waypoint" in ep.failures


@pytest.mark.parametrize("horizon_days", [200.0, 30.0])
def test_round_trip_batch_equals_scalar(horizon_days):
    """With an intermediate waypoint, reached (200 d) or beyond the horizon (30 d): the batch
    and the scalar runners give equal results, and the env does not check a waypoint after
    the last step."""
    res = evaluate(["constant"], "L2StaticReconfiguration", n_episodes=2, seed=0,
                   horizon_days=horizon_days)
    env = TetherFormationEnv("l2_static_reconfiguration", horizon_days=horizon_days)
    policy = make_policy("constant", env.config)
    for i, ep in enumerate(res.policies["constant"].episodes):
        assert run_scalar_episode(policy, env, i) == ep
    fails = {f for ep in res.policies["constant"].episodes for f in ep.failures}
    assert ("waypoint" in fails) == (horizon_days > 51.79)


def test_zero_random_and_noisy_policies():
    env = TetherFormationEnv("halo_deployment")
    cfg = env.config
    obs1, _ = env.reset(seed=0)
    obs = np.tile(obs1, (5, 1))
    zero = make_policy("zero", cfg)
    assert isinstance(zero, ZeroPolicy)
    assert np.array_equal(zero.predict(obs)[0], np.zeros((5, 5), dtype=np.float32))
    rnd = make_policy("random", cfg)
    assert isinstance(rnd, RandomPolicy)
    rnd.seed_episodes([7, 8, 9, 10, 11])
    a = np.concatenate([rnd.predict(obs)[0] for _ in range(200)])
    assert a.dtype == np.float32 and a.min() >= -1.0 and a.max() <= 1.0
    assert a.min() < -0.99 and a.max() > 0.99 and abs(a.mean()) < 0.05
    rnd.seed_episodes([7, 8, 9, 10, 11])  # the same episodes: the same draws
    assert np.array_equal(np.concatenate([rnd.predict(obs)[0] for _ in range(200)]), a)
    # per episode: row 0 of episode seed 8 is row 1 of the batch above
    rnd.seed_episodes([8])
    assert np.array_equal(rnd.predict(obs[:1])[0][0], a[1])
    # seeded by noise_seed too
    other = make_policy("random:seed=1", cfg)
    other.seed_episodes([7, 8, 9, 10, 11])
    assert not np.array_equal(other.predict(obs)[0], a[:5])

    noisy = make_policy("classical:noise=0.01", cfg)
    assert isinstance(noisy, NoisyPolicy) and noisy.std == 0.01
    exp_noisy = make_policy("exponential:noise=0.1,lead_fraction=1.0,noise_seed=3", cfg)
    assert exp_noisy.base.lead_fraction == 1.0 and exp_noisy.noise_seed == 3
    base = make_policy("exponential:lead_fraction=1.0", cfg)
    obs_t = np.tile(obs1, (4000, 1))
    exp_noisy.seed_episodes(range(4000))
    diff = exp_noisy.predict(obs_t)[0].astype(np.float64) - base.predict(obs_t)[0]
    assert np.std(diff[:, -3:]) == pytest.approx(0.1, rel=0.05)  # thrust: base 0, unclipped
    assert np.all(np.abs(exp_noisy.predict(obs_t)[0]) <= 1.0)
    assert np.array_equal(make_policy("exponential:noise=0", cfg).predict(obs_t)[0],
                          make_policy("exponential", cfg).predict(obs_t)[0])
    with pytest.raises(ValueError, match="noise"):
        make_policy("classical:noise=-1", cfg)


def test_a_noisy_evaluation_regenerates_bit_for_bit():
    """The same policy object evaluated twice (and a fresh one) gives the same episodes."""
    cfg = load_scenario("halo_stationkeeping")
    policy = make_policy("classical:noise=0.1", cfg)
    runs = [evaluate({"p": p}, "HaloStationkeeping", n_episodes=3, horizon_days=20.0)
            for p in (policy, policy, make_policy("classical:noise=0.1", cfg))]
    eps = [r.policies["p"].episodes for r in runs]
    assert eps[0] == eps[1] == eps[2]
    clean = evaluate(["classical"], "HaloStationkeeping", n_episodes=3, horizon_days=20.0)
    assert clean.policies["classical"].episodes != eps[0]  # the noise is there


def test_tables_are_written(tmp_path):
    result = evaluate(["exponential", "constant"], "HaloRetrieval", n_episodes=3,
                      horizon_days=20.0)
    written = result.write(tmp_path / "out", markdown=tmp_path / "table.md")
    names = sorted(p.name for p in written)
    assert names == ["halo_retrieval.csv", "halo_retrieval_episodes.csv", "table.md"]
    md = (tmp_path / "table.md").read_text()
    assert md.startswith("| policy | success | return (mean ± std) | most common failure | "
                         "min tension (N) | Δv, mean (m/s) |\n")
    assert "| `exponential` | 0 % |" in md and "| `constant` | 0 % |" in md
    assert "final length (3/3)" in md
    assert "horizon_days = 20.0" in md
    wide = result.to_markdown(wide=True)
    assert wide.splitlines()[1].count("---") == 16 and md.splitlines()[1].count("---") == 6
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out/halo_retrieval.csv").read_text())))
    assert [r["policy"] for r in rows] == ["exponential", "constant"]
    assert float(rows[1]["final_target_error_m"]) == pytest.approx(450.0)  # never reeled
    episodes = (tmp_path / "out/halo_retrieval_episodes.csv").read_text().splitlines()
    assert len(episodes) == 1 + 6
    assert "is_success" not in episodes[0] and "failures" in episodes[0]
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
    assert "[HaloRetrieval-v1] exponential: 2 episodes ..." in out  # progress
    assert "| `exponential` | 0 % |" in out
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
    with pytest.raises(SystemExit):
        main(["--episodes", "1"])  # neither --scenario/--policies nor --panel
    assert "--scenario and --policies are required" in capsys.readouterr().err


def test_marker_replacement_accepts_the_short_name_and_a_prefix():
    text = "a\n<!-- eval:HaloRetrieval start -->\nx\n<!-- eval:HaloRetrieval end -->\nb"
    new = replace_between_markers(text, ["halo_retrieval", "HaloRetrieval"], "| t |\n")
    assert new == "a\n<!-- eval:HaloRetrieval start -->\n| t |\n<!-- eval:HaloRetrieval end -->\nb"
    with pytest.raises(ValueError, match="markers not found"):
        replace_between_markers("no markers", ["halo_retrieval"], "t")
    with pytest.raises(ValueError, match="panel:HaloRetrieval start"):
        replace_between_markers(text, ["HaloRetrieval"], "t", prefix="panel")
    panel = text.replace("eval:", "panel:")
    assert replace_between_markers(panel, ["HaloRetrieval"], "t", prefix="panel") == \
        "a\n<!-- panel:HaloRetrieval start -->\nt\n<!-- panel:HaloRetrieval end -->\nb"


def test_bad_policy_names_and_paths_are_clear_errors(tmp_path, capsys):
    cfg = load_scenario("halo_retrieval")
    with pytest.raises(ValueError, match=r"unknown policy 'expo'.*exponential.*classical.*zip"):
        make_policy("expo", cfg)
    with pytest.raises(FileNotFoundError, match="missing.zip"):
        make_policy(str(tmp_path / "missing.zip"), cfg)
    with pytest.raises(TypeError):
        make_policy("exponential:no_such_argument=1", cfg)
    with pytest.raises(TypeError):
        make_policy("zero:seed=1", cfg)
    assert make_policy("exponential:lead_fraction=1.0", cfg).lead_fraction == 1.0
    with pytest.raises(SystemExit) as exc:
        main(["--scenario", "HaloRetrieval", "--policies", "nope"])
    assert exc.value.code == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown scenario"):
        evaluate(["constant"], "NoSuchScenario", n_episodes=1)


def test_classical_controller_runs_through_the_evaluation():
    pytest.importorskip("tether_gym.agents.classical")
    result = evaluate(["classical", "constant"], "HaloStationkeeping", n_episodes=2,
                      horizon_days=5.0)
    ev = result.policies["classical"]
    assert len(ev.episodes) == 2
    assert all(np.isfinite(e.episode_return) for e in ev.episodes)
    assert all(e.min_separation_m > 5.0 for e in ev.episodes)
