"""The panel: zero, random, the paper's law, classical, noisy classical and the shipped agents
on every task; its ranking (success and return agree) and its README tables."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

from tether_gym.agents.evaluate import (
    PANEL_TASKS,
    PRETRAINED_DIR,
    evaluate_panel,
    main,
    panel_policies,
    panel_task_id,
    task_stem,
    update_readme_panel,
)

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"

#: The README's panel: 100 held-out episodes (seeds 10000-10099) per policy and task; the
#: whole panel takes about 3 minutes on 2 cores.
EPISODES = 100
SEED = 10_000


def _readme(tasks, filler="old table", prefix="panel"):
    return "# t\n\n" + "".join(f"<!-- {prefix}:{t} start -->\n{filler}\n<!-- {prefix}:{t} end -->"
                               "\n\n" for t in tasks) + "after\n"


def test_panel_policies_cover_every_task():
    for task in PANEL_TASKS:
        labels = list(panel_policies(task))
        assert labels[:2] == ["zero", "random"] and "classical" in labels
        assert {"classical:noise=0.01", "classical:noise=0.1"} <= set(labels)
        shipped = [f"pretrained/{p.stem}" for p in PRETRAINED_DIR.glob("*.zip")
                   if p.stem.startswith(task_stem(task) + "_") and "_v2_" not in p.stem]
        assert sorted(label for label in labels if label.startswith("pretrained/")) \
            == sorted(shipped)
    assert "exponential" in panel_policies("HaloDeployment")
    assert "linear" in panel_policies("L2StaticReconfiguration")
    assert "constant" in panel_policies("HaloStationkeeping")
    assert "constant" in panel_policies("HaloStationkeepingSRP")  # every registered task
    with pytest.raises(ValueError, match="unknown panel task"):
        panel_policies("Formation")


def test_the_v2_panel_runs_the_v2_tasks_with_the_v2_agents():
    for task in PANEL_TASKS:
        assert panel_task_id(task, 2) == f"TetherGymPreview/{task}-v2"
        assert panel_task_id(task) == f"TetherGym/{task}-v1"
        v1, v2 = panel_policies(task), panel_policies(task, 2)
        assert [k for k in v2 if not k.startswith("pretrained/")] \
            == [k for k in v1 if not k.startswith("pretrained/")]
        shipped = [f"pretrained/{p.stem}"
                   for p in PRETRAINED_DIR.glob(f"{task_stem(task)}_v2_*.zip")]
        assert sorted(k for k in v2 if k.startswith("pretrained/")) == sorted(shipped)
    assert "pretrained/halo_retrieval_v2_ppo" in panel_policies("HaloRetrieval", 2)
    assert "pretrained/halo_retrieval_ppo" not in panel_policies("HaloRetrieval", 2)
    with pytest.raises(ValueError, match="panel version = 3: allowed 1, 2"):
        panel_policies("HaloRetrieval", 3)


def test_the_v2_panel_writes_its_own_markers(tmp_path, capsys):
    """``--panel --version 2`` fills the ``panel_v2:<Task>`` sections from the v2 id and
    leaves the v1 panel's alone (the static round trip, 2 episodes of 5 days)."""
    readme = tmp_path / "README.md"
    task = "L2StaticReconfiguration"
    readme.write_text(_readme([task]) + _readme([task], prefix="panel_v2"))
    argv = ["--panel", "--version", "2", "--tasks", task, "--episodes", "2", "--readme",
            str(readme), "--set", "horizon_days=5"]
    assert main(argv) == 0
    text = readme.read_text()
    v1 = re.search(rf"panel:{task} start -->\n(.*?)<!-- panel:{task} end", text, re.S).group(1)
    v2 = re.search(rf"panel_v2:{task} start -->\n(.*?)<!-- panel_v2:{task} end", text,
                   re.S).group(1)
    assert v1 == "old table\n"
    rows = [line.split("`")[1] for line in v2.splitlines() if line.startswith("| `")]
    assert rows == list(panel_policies(task, 2))
    assert f"`TetherGymPreview/{task}-v2`, 2 episodes per policy" in v2
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["--version", "2", "--scenario", task, "--policies", "zero"])
    assert "--version chooses the panel's tasks: it needs --panel" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the v2 markers are checked before the run
        main(["--panel", "--version", "2", "--readme", str(tmp_path / "none.md")])


@pytest.mark.slow  # default suite: about 2 minutes
def test_tiny_panel_regenerates_bit_for_bit(tmp_path, capsys):
    """Every task, 3 episodes of 10 days: a rerun of the command rewrites the README's panel
    sections with the same bytes, and leaves the rest of the file alone."""
    readme = tmp_path / "README.md"
    readme.write_text(_readme(PANEL_TASKS))
    argv = ["--panel", "--episodes", "3", "--readme", str(readme), "--out",
            str(tmp_path / "out"), "--set", "horizon_days=10"]
    assert main(argv) == 0
    first = readme.read_bytes()
    out = capsys.readouterr().out
    assert "[HaloDeployment-v1] pretrained/halo_deployment_ppo_residual: 3 episodes ..." in out
    assert "old table" not in first.decode()
    assert first.decode().startswith("# t\n\n<!-- panel:HaloStationkeeping start -->\n"
                                     "| policy | success | return (mean ± std) |")
    assert first.decode().endswith(f"<!-- panel:{PANEL_TASKS[-1]} end -->\n\nafter\n")
    for task in PANEL_TASKS:
        section = re.search(rf"panel:{task} start -->\n(.*?)<!-- panel:{task} end", first.decode(),
                            re.DOTALL).group(1)
        rows = [line for line in section.splitlines() if line.startswith("| `")]
        assert [r.split("`")[1] for r in rows] == list(panel_policies(task))
        assert f"TetherGym/{task}-v1`, 3 episodes per policy (seeds 10000–10002" in section
    md = (tmp_path / "out/panel.md").read_bytes()
    assert main(argv) == 0
    assert readme.read_bytes() == first
    assert (tmp_path / "out/panel.md").read_bytes() == md
    csv_lines = (tmp_path / "out/panel.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + sum(len(panel_policies(t)) for t in PANEL_TASKS)


def test_panel_checks_the_markers_before_running(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(_readme(["HaloDeployment"]))
    before = readme.read_bytes()
    with pytest.raises(SystemExit) as exc:
        main(["--panel", "--readme", str(readme)])  # 100 episodes, if it did not stop first
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "<!-- panel:HaloStationkeeping start -->" in err
    assert readme.read_bytes() == before
    with pytest.raises(SystemExit):
        main(["--panel", "--scenario", "HaloDeployment"])
    assert "--panel takes" in capsys.readouterr().err


_RESULTS: dict = {}


def _panel(task, version=1):
    if (task, version) not in _RESULTS:
        _RESULTS[task, version] = evaluate_panel([task], EPISODES, SEED, version=version)[task]
    return _RESULTS[task, version]


@pytest.mark.slow
@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("task", PANEL_TASKS)
def test_success_and_return_rank_the_panel_alike(task, version):
    """On 100 held-out episodes of the task's v1 and v2: of two panel policies whose success
    rates differ by 10 points or more, the more successful has the higher mean return; and
    doing nothing (``zero``) returns less than every other policy that succeeds at least half
    the time, where it does not itself (on the station-keeping v2, whose halo the env holds,
    it wins)."""
    result = _panel(task, version)
    print("\n" + result.to_markdown())
    rate = {n: p.success_rate for n, p in result.policies.items()}
    ret = {n: float(p.values("episode_return").mean()) for n, p in result.policies.items()}
    bad = [(a, b) for a, b in itertools.permutations(rate, 2)
           if rate[a] - rate[b] >= 0.10 - 1e-12 and not ret[a] > ret[b]]
    assert not bad, f"{task}: more successful but not higher return: {bad} ({rate}, {ret})"
    strong = [n for n in rate if rate[n] >= 0.5]
    assert strong, f"{task}: no policy of the panel succeeds half the time ({rate})"
    assert max(rate.values()) >= 0.95, f"{task}: no panel policy at 95 % ({rate})"
    if rate["zero"] < 0.5:
        assert all(ret["zero"] < ret[n] for n in strong), (task, ret)


#: How far a row of the README's panel may move on another machine, in episodes of 100 (the
#: success count, and the count of its most common failure).  The physics kernel, the laws and
#: the controller are deterministic on one machine, but the last bits of libm, numba's code and
#: torch's kernels differ between CPUs, and a chaotic episode amplifies them.  Measured against
#: the README's rows (made on another x86-64 machine) on an AMD EPYC without AVX-512: every law,
#: controller and residual row kept its success count (returns moved by at most 0.004), while
#: the from-scratch agents moved by 1 to 20 episodes (the one still shipped, the v1 retrieval's,
#: 98 -> 92 %).  They are
#: marginal policies: where an episode ends on the edge of a success condition, a last-bit
#: difference decides it.
SPREAD_EPISODES = 3
#: per from-scratch agent: the measured move plus a margin (about half of it, at least 4).  The
#: v2 agents' moves are not yet measured on another machine: they take the v1 agent's.
SCRATCH_SPREAD_EPISODES = {"halo_retrieval_ppo": 10, "halo_retrieval_v2_ppo": 10,
                           "halo_stationkeeping_v2_ppo": 10, "halo_deployment_v2_ppo": 10,
                           "l2_static_reconfiguration_v2_ppo": 10}


def _cells(table: str) -> dict[str, list[str]]:
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    return {r.split("|")[1].strip().strip("`"): [c.strip() for c in r.split("|")[2:-1]]
            for r in rows}


def _failure(cell: str) -> tuple[str, int]:
    if cell == "—":
        return "—", 0
    m = re.fullmatch(r"(.+) \((\d+)/\d+\)", cell)
    assert m, cell
    return m.group(1), int(m.group(2))


def assert_panel_rows_agree(expected: str, fresh: str, scratch: dict[str, int]) -> None:
    """The panel table ``fresh`` agrees with ``expected`` row by row within the spread the
    module's constants state: success and failure counts within their episodes, returns
    within 0.01 (an agent of ``scratch``, label -> its spread in episodes: 10.5 per episode of
    it, what a success flip moves), min tension within 10 % (or 1e-12 N) and delta-v within
    30 % (or 1e-8 m/s: the controller's near-zero thrust moves by a quarter between machines,
    2.94e-9 against 3.66e-9 m/s).  Everything outside the table (the caption) is equal."""
    strip = re.compile(r"^\| `.*$", re.M)
    assert strip.sub("", fresh) == strip.sub("", expected), "the text around the rows differs"
    old, new = _cells(expected), _cells(fresh)
    assert list(old) == list(new), (list(old), list(new))
    for name in old:
        spread = scratch.get(name, SPREAD_EPISODES)
        (s0, r0, f0, t0, v0), (s1, r1, f1, t1, v1) = old[name], new[name]
        where = f"{name}: {old[name]} against {new[name]}"
        assert abs(int(s0.rstrip(" %")) - int(s1.rstrip(" %"))) <= spread, where
        m0, sd0 = map(float, r0.split(" ± "))
        m1, sd1 = map(float, r1.split(" ± "))
        if name in scratch:
            assert abs(m0 - m1) <= 10.5 * spread / 100, where
        else:
            assert abs(m0 - m1) <= 0.01 and abs(sd0 - sd1) <= 0.01, where
        (n0, k0), (n1, k1) = _failure(f0), _failure(f1)
        assert abs(k0 - k1) <= spread, where
        if name not in scratch and k0 > spread:
            assert n0 == n1, where
        assert float(t1) == pytest.approx(float(t0), rel=0.1, abs=1e-12), where
        assert float(v1) == pytest.approx(float(v0), rel=0.3, abs=1e-8), where


def _scratch_rows() -> dict[str, int]:
    """The panels' from-scratch agents (every shipped v1 and v2 agent but the residuals) and
    their spreads; a new one needs its spread measured first."""
    from tether_gym.agents import panel

    stems = {stem for task in PANEL_TASKS for version in (1, 2)
             for stem in panel.shipped_agents(task, version) if not stem.endswith("_residual")}
    assert set(stems) == set(SCRATCH_SPREAD_EPISODES), stems
    return {f"pretrained/{stem}": SCRATCH_SPREAD_EPISODES[stem] for stem in stems}


@pytest.mark.slow
@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("task", PANEL_TASKS)
def test_readme_panel_is_regenerated_by_its_command(task, version, tmp_path):
    """The README's panel table of ``task`` is what ``tether-gym evaluate --panel [--version
    2] --readme README.md`` writes: the same text, and every row within the cross-machine
    spread of :data:`SPREAD_EPISODES` (:data:`SCRATCH_SPREAD_EPISODES` for the from-scratch
    agents).  On the machine that wrote the README the rows are equal bit for bit (the test
    of the tiny panel above checks the regeneration itself)."""
    prefix = "panel" if version == 1 else "panel_v2"
    text = README.read_text(encoding="utf-8")
    assert f"<!-- {prefix}:{task} start -->" in text, f"README.md has no {prefix}:{task} markers"
    copy = tmp_path / "README.md"
    copy.write_text(text, encoding="utf-8")
    update_readme_panel(copy, {task: _panel(task, version)}, prefix=prefix)
    section = re.compile(rf"<!-- {prefix}:{task} start -->\n(.*?)<!-- {prefix}:{task} end -->",
                         re.S)
    assert section.sub("", copy.read_text(encoding="utf-8")) == section.sub("", text)
    assert_panel_rows_agree(section.search(text).group(1),
                            section.search(copy.read_text(encoding="utf-8")).group(1),
                            _scratch_rows())


def test_panel_comparison_catches_what_moves_too_far():
    """The tolerant comparison is no blank cheque: a success count, a return or a failure
    moved beyond the stated spread fails it."""
    head = ("| policy | success | return (mean ± std) | most common failure | min tension (N) "
            "| Δv, mean (m/s) |\n|---|---|---|---|---|---|\n")
    base = head + ("| `classical` | 100 % | 10.437 ± 0.003 | — | 1.02e-11 | 2.94e-09 |\n"
                   "| `pretrained/a` | 57 % | 6.133 ± 4.986 | final length (36/100) | 1e-11 "
                   "| 0 |\n\ncaption\n")
    agent = {"pretrained/a": 25}
    assert_panel_rows_agree(base, base.replace("57 %", "37 %").replace("6.133", "4.131")
                            .replace("(36/100)", "(56/100)"), agent)
    assert_panel_rows_agree(base, base.replace("2.94e-09", "3.66e-09"), agent)
    for bad in (base.replace("100 %", "96 %"), base.replace("10.437", "10.45"),
                base.replace("57 %", "31 %"), base.replace("caption", "other caption"),
                base.replace("1.02e-11", "1.2e-11"), base.replace("2.94e-09", "2e-08")):
        with pytest.raises(AssertionError):
            assert_panel_rows_agree(base, bad, agent)
    with pytest.raises(AssertionError):  # a tighter spread for another agent
        assert_panel_rows_agree(base, base.replace("57 %", "47 %").replace("6.133", "5.1"),
                                {"pretrained/a": 5})


def test_every_registered_task_is_in_the_panel():
    """Issue 10: every registered task shows a policy at >= 95 % in the README's panel (the
    generic Formation env has no mission of its own)."""
    from tether_gym.envs import SCENARIOS
    from tether_gym.registration import short_name

    tasks = {short_name(i) for i in SCENARIOS if short_name(i) != "Formation"}
    assert tasks == set(PANEL_TASKS)


def test_a_task_s_v2_agents_are_apart_from_its_v1_agents(tmp_path, monkeypatch):
    from tether_gym.agents import panel

    for stem in ("halo_retrieval_ppo", "halo_retrieval_ppo_residual", "halo_retrieval_v2_ppo",
                 "halo_deployment_ppo"):
        (tmp_path / f"{stem}.zip").write_bytes(b"")
    monkeypatch.setattr(panel, "PRETRAINED_DIR", tmp_path)
    assert panel.shipped_agents("HaloRetrieval") == ["halo_retrieval_ppo",
                                                     "halo_retrieval_ppo_residual"]
    assert panel.shipped_agents("HaloRetrieval", version=2) == ["halo_retrieval_v2_ppo"]
