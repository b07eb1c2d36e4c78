"""tether_gym.replay: an episode written as a rerun recording and read back."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from tether_gym.envs import core  # noqa: E402
from tether_gym.replay import RecordEpisodes, record_episode, resolve_env_id  # noqa: E402

ENV_ID = "TetherGym/HaloDeployment-v1"
N_TETHERS = 2


class ZeroPolicy:
    """Hold every reel and never thrust."""

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return np.zeros(N_TETHERS + 3, dtype=np.float32), state


INDEX_COLUMNS = ("day", "step", "mission_time")


def read_series(path) -> dict[str, dict[str, list]]:
    """{entity path: {column name: values ordered by step}} of every temporal chunk.  An
    entity may have several chunks (its data, its transform): each column is ordered by the
    steps of the chunk that holds it, rows of one step in their order, and the index columns
    (``step``, ``mission_time``) list each step as often as its fullest chunk has it.  An
    entity's static components (colours, names, labels) are under ``"static"``, and an
    entity with static data only is its static columns."""
    import collections

    temporal: dict[str, dict[str, list]] = {}
    index: dict[str, dict[str, dict]] = {}
    static: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(path).stream():
        table = chunk.to_record_batch().to_pydict()
        if "step" in table:
            cols = temporal.setdefault(chunk.entity_path, {})
            steps = table["step"]
            for name, values in table.items():
                if name in INDEX_COLUMNS:
                    rows = collections.defaultdict(list)
                    for step, value in zip(steps, values, strict=True):
                        rows[step].append(value)
                    best = index.setdefault(chunk.entity_path, {}).setdefault(name, {})
                    for step, vals in rows.items():
                        if len(vals) > len(best.get(step, [])):
                            best[step] = vals
                else:
                    cols.setdefault(name, []).extend(
                        (step, k, value) for k, (step, value) in enumerate(
                            zip(steps, values, strict=True)))
        else:
            cols = static.setdefault(chunk.entity_path, {})
            for name, values in table.items():
                cols.setdefault(name, []).extend(values)
    series: dict[str, dict] = {}
    for entity in set(temporal) | set(static):
        if entity in temporal:
            out = {name: [v for _, _, v in sorted(rows, key=lambda r: (r[0], r[1]))]
                   for name, rows in temporal[entity].items()}
            for name, by_step in index.get(entity, {}).items():
                out[name] = [v for step in sorted(by_step) for v in by_step[step]]
            out["static"] = static.get(entity, {})
            series[entity] = out
        else:
            series[entity] = static[entity]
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
    expected = {"/series/tether_spin_nmean/mean", "/series/halo_deviation_km",
                "/series/delta_v_mm_per_s", "/series/thrust_nanonewton", "/series/return",
                "/events/termination", "/orbit/reference", "/orbit/parent",
                "/orbit/parent_trail", "/orbit/L2", "/orbit/earth_direction", "/orbit/scale",
                "/formation/parent", "/formation/subsatellites", "/formation/tethers",
                "/formation/spin_plane", "/formation/scale", "/formation/axes"}
    for key in ("tether_length_m", "reel_rate_m_per_day", "tension_nanonewton",
                "tether_spin_nmean", "phi_deviation_deg", "spacing_error_deg"):
        expected |= {f"/series/{key}/tether_{i + 1}" for i in range(N_TETHERS)}
    terms = [k.removeprefix("reward_") for k in core.REWARD_KEYS]
    events = ("alive", "termination", "success")
    expected |= {f"/series/reward/shaping/{t}" for t in terms if t not in events}
    expected |= {f"/series/reward/events/{t}" for t in events}
    assert expected <= entities, expected - entities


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
        logged = series[f"/series/tension_nanonewton/tether_{i + 1}"]
        assert logged["step"] == list(range(6))  # the reset state, then one row per step
        np.testing.assert_allclose([v[0] for v in logged["Scalars:scalars"]],
                                   [1e9 * inf["tension_newton"][i] for inf in infos],
                                   rtol=1e-15)  # displayed in nN
        lengths = series[f"/series/tether_length_m/tether_{i + 1}"]["Scalars:scalars"]
        np.testing.assert_array_equal([v[0] for v in lengths],
                                      [inf["tether_length_m"][i] for inf in infos])
    halo = series["/series/halo_deviation_km"]
    assert halo["step"] == list(range(6))
    np.testing.assert_array_equal([v[0] for v in halo["Scalars:scalars"]],
                                  [inf["halo_deviation_km"] for inf in infos])
    for key, name, factor in (("tether_rate_m_s", "reel_rate_m_per_day", 86_400.0),
                              ("tether_spin_nmean", "tether_spin_nmean", 1.0),
                              ("spacing_error_deg", "spacing_error_deg", 1.0)):
        for i in range(N_TETHERS):
            logged = series[f"/series/{name}/tether_{i + 1}"]["Scalars:scalars"]
            np.testing.assert_allclose([v[0] for v in logged],
                                       [factor * inf[key][i] for inf in infos], rtol=1e-15)
    thrust_series = series["/series/thrust_nanonewton"]["Scalars:scalars"]
    np.testing.assert_allclose([v[0] for v in thrust_series],
                               [1e9 * inf["thrust_newton"] for inf in infos], rtol=1e-15)
    ret = series["/series/return"]
    np.testing.assert_allclose([v[0] for v in ret["Scalars:scalars"]],
                               np.cumsum([sum(inf[k] for k in core.REWARD_KEYS)
                                          for inf in infos[1:]]), rtol=1e-12, atol=1e-15)
    spin = series["/series/reward/shaping/spin"]
    assert spin["step"] == list(range(1, 6))
    np.testing.assert_array_equal([v[0] for v in spin["Scalars:scalars"]],
                                  [inf["reward_spin"] for inf in infos[1:]])
    # mission time in seconds on a duration timeline, 1 day per step
    days = np.array(series["/series/tether_spin_nmean/mean"]["mission_time"],
                    dtype="timedelta64[ns]")
    np.testing.assert_allclose(days / np.timedelta64(86_400, "s"), np.arange(6.0))
    # and the whole days on the day timeline, which the viewer opens on (1-day steps)
    assert series["/series/tether_spin_nmean/mean"]["day"] == list(range(6))
    assert series["/events/termination"]["day"] == [5, 5]
    text = [str(t[0]) for t in series["/events/termination"]["TextLog:text"]]
    assert text == ["reached the horizon at day 5 (step 5)", "failed: final length"]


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
    np.testing.assert_allclose(track, env.unwrapped.reference_halo.track_km() / 1000.0,
                               rtol=1e-6)  # float32 in the file
    logged = np.array([p[0] for p in series["/orbit/parent"]["Points3D:positions"]])
    np.testing.assert_allclose(logged, np.array(parent) / 1000.0, rtol=1e-6)
    trail = np.asarray(series["/orbit/parent_trail"]["LineStrips3D:strips"][-1][0], dtype=float)
    np.testing.assert_allclose(trail, np.array(parent) / 1000.0, rtol=1e-6)
    arrow = np.asarray(series["/orbit/earth_direction"]["Arrows3D:vectors"][-1][0])
    assert arrow[0] < 0 and arrow[1] == arrow[2] == 0  # toward the Earth, -x


def test_formation(recording):
    path, _ = recording
    series = read_series(path)
    env = gym.make(ENV_ID, horizon_days=5.0)
    env.reset(seed=3)
    expected = []
    for k in range(6):
        if k:
            env.step(np.zeros(N_TETHERS + 3))
        y = env.unwrapped.state
        u = np.array([y[6 + 6 * i:9 + 6 * i] for i in range(N_TETHERS)])
        expected.append(u * env.unwrapped.tether_length_m[:, None])
    sub = series["/formation/subsatellites"]
    assert sub["step"] == list(range(6))
    np.testing.assert_allclose(np.array([np.asarray(p, dtype=float)
                                         for p in sub["Points3D:positions"]]),
                               np.array(expected), rtol=1e-6, atol=1e-6)
    strips = series["/formation/tethers"]["LineStrips3D:strips"]
    last = np.array([np.asarray(s, dtype=float) for s in strips[-1]])  # (N, 2, 3)
    np.testing.assert_allclose(last[:, 0], 0.0)
    np.testing.assert_allclose(last[:, 1], expected[-1], rtol=1e-6, atol=1e-6)
    # the view follows the current size: at each step the circle's radius is the longest
    # length now, and every formation entity's transform scales metres by its inverse
    circles = series["/formation/spin_plane"]["LineStrips3D:strips"]
    scales = series["/formation/subsatellites"]["Transform3D:scale"]
    assert len(circles) == len(scales) == 6
    for k in range(6):
        circle = np.asarray(circles[k][0], dtype=float)
        np.testing.assert_allclose(circle[:, 2], 0.0)  # the x-y plane
        longest = np.linalg.norm(expected[k], axis=1).max()
        assert np.max(np.linalg.norm(circle, axis=1)) == pytest.approx(longest, rel=1e-5)
        np.testing.assert_allclose(np.asarray(scales[k][0], dtype=float), 1.0 / longest,
                                   rtol=1e-5)
    label = series["/formation/scale/label"]["Points3D:labels"]
    assert len(label) == 6 and str(label[0][0]).endswith(" m")


def test_blueprint(recording):
    path, _ = recording
    reader = RrdReader(path)
    blueprints = reader.blueprints()
    assert len(blueprints) == 1 and blueprints[0].application_id == "tether_gym"
    entities = {chunk.entity_path for chunk in reader.stream(store=blueprints[0])}
    assert sum(e.startswith("/view/") for e in entities) >= 4  # 2 spatial, series, text


def _blueprint_columns(path) -> dict[str, dict]:
    """{blueprint entity: {column name: pyarrow array}} of the recording's default blueprint."""
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    out: dict[str, dict] = {}
    for chunk in reader.stream(store=bp):
        batch = chunk.to_record_batch()
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            out.setdefault(chunk.entity_path, {})[name] = column
    return out


def test_blueprint_opens_on_the_day_timeline_over_the_whole_episode(recording):
    """The default timeline is the mission day (a person reads days, not seconds; the task's
    steps are whole days, so the plots' time axes count days), Play runs
    the episode in about 20 s (here 5 steps: the 1 frame/s floor), and every time-series
    view's x range is the whole episode (both boundaries the ``Infinite`` variant), not a
    sliver at the cursor."""
    path, _ = recording
    bp = _blueprint_columns(path)
    assert bp["/time_panel"]["TimePanelBlueprint:timeline"].to_pylist() == [["day"]]
    assert bp["/time_panel"]["TimePanelBlueprint:fps"].to_pylist() == [[1.0]]
    views = [e for e, cols in bp.items() if "ViewBlueprint:class_identifier" in cols
             and cols["ViewBlueprint:class_identifier"].to_pylist() == [["TimeSeries"]]]
    assert len(views) >= 10  # one quantity per plot
    for view in views:
        ranges = bp[f"{view}/TimeAxis"]["TimeAxis:view_range"].values
        for side in ("start", "end"):
            union = ranges.field(side)
            names = [union.type.field(k).name for k in range(union.type.num_fields)]
            infinite = union.type.type_codes[names.index("Infinite")]
            assert union.type_codes.to_pylist() == [infinite], (view, side)


def test_series_carry_units_and_tethers_one_name_and_colour(recording):
    """Every series has its unit in its entity name (or is a reward term, unitless); each
    tether is "tether k" with one colour in every plot, and its subsatellite and tether
    segment in the formation view have the same colour."""
    from tether_gym.replay import TETHER_COLORS

    path, _ = recording
    series = read_series(path)
    units = ("_m", "_m_per_day", "_nanonewton", "_nmean", "_deg", "_km", "_mm_per_s")
    colours: dict[str, set] = {}
    for entity, cols in series.items():
        if not entity.startswith("/series/"):
            continue
        parts = entity.split("/")
        if parts[2] in ("reward", "return", "cost", "governor_engaged"):
            continue  # unitless: reward terms, a count of violations, a 0/1 flag
        assert parts[2].endswith(units), entity
        static = cols["static"]
        names = static["SeriesLines:names"][0]
        if parts[-1].startswith("tether_"):
            k = int(parts[-1].removeprefix("tether_"))
            assert names == [f"tether {k}"], (entity, names)
            colours.setdefault(names[0], set()).add(int(static["SeriesLines:colors"][0][0]))
    assert sorted(colours) == [f"tether {k + 1}" for k in range(N_TETHERS)]
    assert all(len(c) == 1 for c in colours.values()), colours  # one colour per tether
    assert len({next(iter(c)) for c in colours.values()}) == N_TETHERS  # distinct
    packed = [int.from_bytes(bytes((*TETHER_COLORS[k], 255)), "big") for k in range(N_TETHERS)]
    assert [next(iter(colours[f"tether {k + 1}"])) for k in range(N_TETHERS)] == packed
    sub = series["/formation/subsatellites"]["static"]
    tethers = series["/formation/tethers"]["static"]
    assert [int(c) for c in sub["Points3D:colors"][0]] == packed
    assert [int(c) for c in tethers["LineStrips3D:colors"][0]] == packed
    assert [str(x) for x in sub["Points3D:labels"][0]] == [f"sub {k + 1}"
                                                          for k in range(N_TETHERS)]


def run_wrapped(folder, trigger, episodes=3, horizon=2.0, **kwargs):
    env = RecordEpisodes(gym.make(ENV_ID, horizon_days=horizon), folder, episode_trigger=trigger,
                         **kwargs)
    infos = []
    for k in range(episodes):
        _, info = env.reset(seed=k)
        episode = [info]
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(np.zeros(N_TETHERS + 3))
            episode.append(info)
            done = terminated or truncated
        infos.append(episode)
    env.close()
    return env, infos


def test_wrapper_trigger(tmp_path):
    env, infos = run_wrapped(tmp_path, lambda k: k % 2 == 0, name_prefix="run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run-episode-0.rrd",
                                                          "run-episode-2.rrd"]
    assert [r["steps"] for r in env.recorded] == [2, 2]
    series = read_series(tmp_path / "run-episode-2.rrd")
    for i in range(N_TETHERS):
        np.testing.assert_array_equal(
            [v[0] for v in series[f"/series/tether_length_m/tether_{i + 1}"]["Scalars:scalars"]],
            [inf["tether_length_m"][i] for inf in infos[2]])


def test_wrapper_default_and_off(tmp_path):
    on, off = tmp_path / "on", tmp_path / "off"
    run_wrapped(on, None, episodes=2, horizon=1.0)
    assert sorted(p.name for p in on.iterdir()) == ["episode-episode-0.rrd",
                                                    "episode-episode-1.rrd"]
    env, _ = run_wrapped(off, lambda k: False, episodes=2, horizon=1.0)
    assert env.recorded == [] and (not off.exists() or not any(off.iterdir()))


def test_wrapper_cut_short(tmp_path):
    env = RecordEpisodes(gym.make(ENV_ID, horizon_days=5.0), tmp_path)
    env.reset(seed=0)
    env.step(np.zeros(N_TETHERS + 3))
    env.reset(seed=1)  # the first episode is written, cut short
    env.step(np.zeros(N_TETHERS + 3))
    env.close()  # so is the second
    assert [(r["steps"], r["termination_reason"]) for r in env.recorded] == [(1, "reset"),
                                                                            (1, "closed")]
    text = read_series(tmp_path / "episode-episode-1.rrd")["/events/termination"]["TextLog:text"]
    assert "closed" in str(text[0])


def test_max_steps_and_names(tmp_path):
    summary = record_episode(ZeroPolicy(), "halo_deployment", tmp_path / "sub" / "ep.rrd",
                             seed=0, max_steps=2)
    assert summary["steps"] == 2 and summary["termination_reason"] == "max_steps"
    assert resolve_env_id("HaloRetrieval") == "TetherGym/HaloRetrieval-v1"
    assert resolve_env_id("TetherGym/HaloRetrieval-v1") == "TetherGym/HaloRetrieval-v1"
    with pytest.raises(ValueError, match="HaloDeployment"):
        resolve_env_id("HaloDeploy")


def test_bench_replay_quick_runs(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_replay.py"
    spec = importlib.util.spec_from_file_location("bench_replay", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.main(["--quick", "--repeats", "1"])
    out = capsys.readouterr().out
    assert "recording on / bare env" in out and ("PASS" in out or "MISS" in out)


def _end_lines(path) -> list[tuple[str, str]]:
    cols = read_series(path)["/events/termination"]
    return [(str(lv[0]), str(t[0])) for lv, t in zip(cols["TextLog:level"],
                                                     cols["TextLog:text"], strict=True)]


@pytest.mark.parametrize("policy, task, horizon", [
    ("classical", "HaloRetrieval", None),
    ("zero", "L2StaticReconfiguration", None),
    ("random", "HaloDeployment", 120.0),
])
def test_the_events_carry_the_envs_verdict(tmp_path, policy, task, horizon):
    """The end of the story is the env's own: success, or one line per failed criterion of
    ``info["success_failures"]``, and an early end names ``info["termination_reason"]``;
    waypoints reached or missed agree with the env's waypoint criterion."""
    from tether_gym.agents.evaluate import make_policy

    overrides = {} if horizon is None else {"horizon_days": horizon}
    env = gym.make(resolve_env_id(task), **overrides)
    pol = make_policy(policy, env.unwrapped.config)
    if hasattr(pol, "seed"):
        pol.seed(10_000)
    summary = record_episode(pol, task, tmp_path / "e.rrd", seed=10_000, **overrides)
    # the same episode, to read the env's verdict
    obs, info = env.reset(seed=10_000)
    pol = make_policy(policy, env.unwrapped.config)
    if hasattr(pol, "seed"):
        pol.seed(10_000)
    done = False
    while not done:
        action, _ = pol.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    lines = _end_lines(tmp_path / "e.rrd")
    texts = [t for _, t in lines]
    if terminated:
        assert texts[0].startswith(f"ended early: {info['termination_reason']}"), texts
        assert lines[0][0] == "ERROR" and summary["termination_reason"] != "truncated"
    else:
        assert texts[0].startswith("reached the horizon")
    failures = [f.strip() for f in info["success_failures"].split(",") if f.strip()]
    if info["is_success"]:
        assert texts[1:] == ["success: every criterion of the task met"]
    else:
        assert texts[1:] == [f"failed: {f}" for f in failures] and failures
        assert all(level == "WARN" for level, _ in lines[1:])
    cfg = env.unwrapped.config
    if len(cfg.task.length_schedule) > 2:
        story = [str(t[0]) for t in read_series(tmp_path / "e.rrd")["/events/story"]
                 ["TextLog:text"]]
        waypoint = [t for t in story if t.startswith("waypoint")]
        assert waypoint, story
        assert any("missed" in t for t in waypoint) == ("waypoint" in failures), (waypoint,
                                                                                 failures)


def test_the_l2_recording_frames_its_orbit_and_keeps_the_panels_that_apply(tmp_path):
    """At the L2 point the reference is a point and the parent stays within metres of it: the
    orbit is drawn in km, and the camera, the arrow and the scale bar are sized from the
    parent's path with a 1 km floor (not from the degenerate track); the distance panel is
    from the equilibrium, with its success limit in the title and no line 10,000 times above
    the data; a static formation has no spin panel; the length plot has the schedule."""
    path = tmp_path / "l2.rrd"
    record_episode(ZeroPolicy(), "L2StaticReconfiguration", path, seed=10_000,
                   horizon_days=20.0)
    series = read_series(path)
    env = gym.make(resolve_env_id("L2StaticReconfiguration"), horizon_days=20.0)
    env.reset(seed=10_000)
    start_km = env.unwrapped.parent_position_km.copy()
    parent = np.array([p[0] for p in series["/orbit/parent"]["Points3D:positions"]])
    np.testing.assert_allclose(parent[0], start_km, rtol=1e-6)  # in km here
    extent = max(float(np.max(np.abs(parent))), 1.0)
    arrow = np.asarray(series["/orbit/earth_direction"]["Arrows3D:vectors"][-1][0])
    assert arrow[0] == pytest.approx(-0.5 * extent, rel=1e-6)
    bar = np.asarray(series["/orbit/scale"]["LineStrips3D:strips"][-1][0], dtype=float)
    assert 0.1 * extent < bar[1, 0] - bar[0, 0] < extent
    label = str(series["/orbit/scale/label"]["Points3D:labels"][-1][0])
    assert label.endswith(" m") and not label.startswith("0 ")
    bp = _blueprint_columns(path)
    names = [str(cols["ViewBlueprint:display_name"].to_pylist()[0][0])
             for cols in bp.values() if "ViewBlueprint:display_name" in cols]
    assert "distance from the equilibrium x_e [km]; success: ≤ 1,000 km" in names
    assert any(n.startswith("orbit [1 km]") for n in names)
    assert not any("halo" in n for n in names) and not any("spin" in n for n in names)
    assert "/series/halo_deviation_km/success_limit" not in series
    # the orbit camera stands about 2.6 extents from L2, in the view's units (km here)
    eyes = sorted(np.linalg.norm(cols["EyeControls3D:position"].to_pylist()[0][0])
                  for cols in bp.values() if "EyeControls3D:position" in cols)
    assert any(e == pytest.approx(2.62 * extent, rel=0.01) for e in eyes), (eyes, extent)
    assert extent >= 1.0  # never the centimetres of the track
    schedule = [v[0] for v in series["/series/tether_length_m/schedule"]["Scalars:scalars"]]
    assert schedule[0] == pytest.approx(10_000.0) and schedule[-1] > schedule[0]


def test_a_halo_recording_keeps_every_panel(recording):
    path, _ = recording
    bp = _blueprint_columns(path)
    names = [str(cols["ViewBlueprint:display_name"].to_pylist()[0][0])
             for cols in bp.values() if "ViewBlueprint:display_name" in cols]
    assert "distance from the halo [km]; success: ≤ 1,000 km" in names
    assert "in-plane spin θ' [n]; success: mean ≥ 1 n at the end" in names
    assert any(n.startswith("orbit [1,000 km]") for n in names)
    series = read_series(path)
    limit = series["/series/phi_deviation_deg/success_limit_upper"]["Scalars:scalars"]
    assert [v[0] for v in limit] == [20.0] * 6  # the task's max |phi - 90 deg|


def test_the_tension_plot_clips_spikes_so_slack_stays_visible(tmp_path):
    """A tension spike (the deployment starts at ~11 times its median tension under the
    controller, 182 nN against 16) would flatten the rest: the plot's range stops at 3 x the
    90th percentile and starts a little below zero, and its title says so."""
    from tether_gym.agents.evaluate import make_policy
    from tether_gym.replay import tension_view_range

    assert tension_view_range(np.array([[1.0, 2.0], [3.0, 4.0]])) is None  # no spike
    lo, hi = tension_view_range(np.r_[np.linspace(10.0, 20.0, 99), 1000.0])
    assert hi == pytest.approx(3.0 * np.percentile(np.r_[np.linspace(10.0, 20.0, 99), 1000.0],
                                                   90)) and lo == pytest.approx(-0.05 * hi)
    env = gym.make(resolve_env_id("HaloDeployment"))
    path = tmp_path / "deploy.rrd"
    record_episode(make_policy("classical", env.unwrapped.config), "HaloDeployment", path,
                   seed=10_000)
    tension = np.array([v[0] for v in read_series(path)[
        "/series/tension_nanonewton/tether_1"]["Scalars:scalars"]])
    bp = _blueprint_columns(path)
    views = {str(cols["ViewBlueprint:display_name"].to_pylist()[0][0]): e
             for e, cols in bp.items() if "ViewBlueprint:display_name" in cols}
    (name,) = [n for n in views if n.startswith("tension [nN]")]
    assert "clipped" in name
    (rng,) = bp[f"{views[name]}/ScalarAxis"]["ScalarAxis:range"].to_pylist()
    assert tension.max() > rng[0][1] > 4 * np.median(tension) and rng[0][0] < 0.0


def test_legends_go_where_the_data_is_not(recording):
    """The viewer draws a legend inside its plot: each goes to the corner whose legend-sized
    box holds the fewest points (a rising line: top left; a falling one: top right)."""
    from tether_gym.replay import free_corner

    rising = np.linspace(0.0, 1.0, 100)
    assert free_corner(rising) == "LeftTop"
    assert free_corner(rising[::-1]) == "RightTop"
    assert free_corner(np.column_stack([rising, rising[::-1]])) in ("LeftTop", "RightTop")
    assert free_corner(np.full(10, np.nan)) == "RightTop"
    # the recording's length plot (the deployment's lengths rise): its legend at top left
    path, _ = recording
    bp = _blueprint_columns(path)
    views = {str(cols["ViewBlueprint:display_name"].to_pylist()[0][0]): e
             for e, cols in bp.items() if "ViewBlueprint:display_name" in cols}
    legend = bp[f"{views['tether length [m]']}/PlotLegend"]
    from rerun.blueprint.components import Corner2D

    corner = legend["PlotLegend:corner"].to_pylist()[0][0]
    assert corner == Corner2D.LeftTop.value, corner


def test_the_day_timeline_needs_whole_day_steps():
    """``day_index``: whole days become the day sequence; a sample between days (a control
    interval of half a day) leaves only the step and mission-time timelines."""
    from tether_gym.replay import day_index

    assert day_index([0.0, 1.0, 2.0]).tolist() == [0, 1, 2]
    assert day_index([0.0, 0.5, 1.0]) is None


def test_a_goal_episode_draws_its_goal(tmp_path):
    """A goal-conditioned episode's recording draws each tether's goal length beside its
    length and the goal spin with its band beside the spins, read from the info."""
    from tether_gym.agents.goal import GoalController
    from tether_gym.envs import load_scenario

    path = tmp_path / "goal.rrd"
    cfg = load_scenario("halo_reconfiguration")
    summary = record_episode(GoalController(cfg), "TetherGymPreview/HaloReconfiguration-v1",
                             path, seed=10003, max_steps=20)
    series = read_series(path)
    env = gym.make("TetherGymPreview/HaloReconfiguration-v1")
    _, info = env.reset(seed=10003)
    for i in range(2):
        goal = [v[0] for v in series[f"/series/tether_length_m/goal_{i + 1}"]["Scalars:scalars"]]
        assert len(goal) == summary["steps"] + 1
        np.testing.assert_allclose(goal, info["goal_lengths_m"][i])
    spin = [v[0] for v in series["/series/tether_spin_nmean/goal"]["Scalars:scalars"]]
    np.testing.assert_allclose(spin, info["goal_spin_nmean"])
    tol = cfg.goal.goal_spin_tolerance
    upper = series["/series/tether_spin_nmean/goal_band_upper"]["Scalars:scalars"]
    assert upper[0][0] == pytest.approx((info["goal_spin_nmean"] + 1.0) * (1.0 + tol) - 1.0)
    assert "/series/tether_length_m/schedule" not in series
