"""The reproduction table: ``python -m tether_gym.reproduce``."""

import io

import numpy as np
import pytest

from tether_gym import reproduce
from tether_gym.physics import integrate


def _run_main(capsys, argv):
    assert reproduce.main(argv) == 0
    out, err = capsys.readouterr()
    return out, err


def test_fast_sections_printed(capsys):
    out, err = _run_main(capsys, ["--sections", "units,halo,statics,modes", "--quiet"])
    assert err == ""  # --quiet: no progress
    # header names the equation set and the propagator
    assert "equations:  corrected" in out
    assert "propagator: fast compiled DOP853" in out
    for title in ("1. Units", "2. Halo orbits", "3. Equilibrium x_e", "4. Libration"):
        assert title in out
    assert "5. Exponential retrieval" not in out  # not selected
    assert "quantity" in out and "paper value" in out and "this model" in out and "note" in out
    # units and reconfiguration times
    assert "2,158,406.33" in out and "1,496,555.36" in out and "0.0172021536" in out
    assert "297.9627" in out
    assert "0.8909 tau (51.79 d)" in out and "51.6 d" in out
    assert "7.6753 tau (446.2 d)" in out
    # halo orbits: printed vs corrected, eigenvalue of order 1e3
    assert "-0.177286392" in out and "179.0188" in out
    assert "178.8586" in out and "1502.3" in out
    # x_e and modes
    assert "2.976618e-11 (Eq. 23)" in out
    assert "-8.661067e-07" in out and "1.113748e-06" in out
    assert "3.46410 n" in out and "3.60555 n" in out and "+-2.50829" in out


def test_section_values_units_statics_modes():
    secs = {s.key: s for s in reproduce.compute_all(sections=["units", "statics", "modes"])}
    assert set(secs) == {"units", "statics", "modes"}
    u = secs["units"].values
    assert u["t_linear"] == pytest.approx(0.8909, abs=1e-4)
    assert u["days_linear"] == pytest.approx(51.8, abs=0.05)
    assert u["t_exp"] == pytest.approx(np.log(10) / 0.3, rel=1e-12)
    st = secs["statics"].values
    for case, v in st.items():
        if case != "asymmetric":
            assert v["root"] == pytest.approx(v["eq23"], rel=2e-3, abs=2e-16)
    asym = st["asymmetric"]
    assert asym["root_corrected"] == pytest.approx(asym["corrected_22"], rel=1e-5)
    assert asym["printed_22"] < 0 < asym["root_corrected"]
    m = secs["modes"].values["1/3"]
    assert m["in_plane"] == pytest.approx(np.sqrt(12), rel=1e-6)
    assert m["out_of_plane"] == pytest.approx(np.sqrt(13), rel=1e-6)
    assert m["saddle"] == pytest.approx(np.sqrt(1 + np.sqrt(28)), rel=1e-5)


def test_retrieval_numbers():
    (sec,) = reproduce.compute_all(sections=["retrieval"])
    v = sec.values
    # paper: about 3000 n; angular momentum: 31 * 100 - 1 = 3099
    assert v["spin_estimate"] == pytest.approx(3099.0)
    assert v["spin_end"] == pytest.approx(3100.0, rel=0.05)
    # paper: phi within +-6 deg of 90 deg
    assert 5.0 <= v["phi_max_dev_deg"] <= 6.5
    assert v["slack_time"] is None and v["tension_min"] > 0
    # the parent leaves the halo after ~4 periods, growing ~1e3 per period
    dev = v["deviation_periods_km"]
    assert dev[0] < 1e-2 and dev[-1] > 1e4
    assert any("failed" in r.model for r in sec.rows) is False


def test_failed_run_is_reported_not_raised(monkeypatch):
    def boom(*args, **kwargs):
        raise FloatingPointError("fast propagator failed at tau=1 with status 1")

    monkeypatch.setattr(integrate, "propagate_fast", boom)
    secs = reproduce.compute_all(equations="paper", sections=["deployment", "linear"])
    rows = [r for s in secs for r in s.rows]
    assert rows and all(r.model.startswith("failed: fast propagator failed") for r in rows)
    text = reproduce.render(secs, "paper")
    assert "equations:  paper" in text and "failed: fast propagator failed" in text


def test_cli_help_and_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        reproduce.main(["--help"])
    assert exc.value.code == 0
    out, _ = capsys.readouterr()
    assert "--equations" in out and "--reference" in out and "--sections" in out
    with pytest.raises(SystemExit) as exc:
        reproduce.main(["--sections", "units,nonsense"])
    assert exc.value.code == 2
    with pytest.raises(ValueError, match="sections"):
        reproduce.compute_all(sections=["nonsense"])
    with pytest.raises(ValueError, match="equations"):
        reproduce.compute_all(equations="paper-errata")


def test_progress_display():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    pipe = io.StringIO()
    show = reproduce._StderrProgress(pipe)
    for f in (0.0, 0.5, 1.0, 1.0):
        show("run", f)
    assert pipe.getvalue().count("[run] done in") == 1
    tty = Tty()
    show = reproduce._StderrProgress(tty)
    for f in (0.0, 0.5, 1.0, 1.0):
        show("run", f)
    text = tty.getvalue()
    assert text.startswith("\r[run]") and text.endswith("100%    0.0 s\n")
    assert text.count("\n") == 1


@pytest.mark.slow
@pytest.mark.parametrize("equations", ["corrected", "paper"])
def test_full_table(capsys, equations):
    out, err = _run_main(capsys, ["--equations", equations])
    assert f"equations:  {equations}" in out
    for k in range(1, 8):
        assert f"== {k}. " in out
    assert "done in" in err  # progress shown (stderr is not a terminal here)
    assert "failed:" not in out
    secs = {s.key: s for s in reproduce.compute_all(equations=equations)}
    ret = secs["retrieval"].values
    assert ret["spin_end"] == pytest.approx(3100.0, rel=0.05)
    assert ret["phi_max_dev_deg"] <= 6.5
    dep = secs["deployment"].values
    # notes: the deployment goes slack before it ends; its spin falls through zero
    assert dep["slack_time"] is not None and dep["slack_time"] < dep["t_switch"]
    assert min(dep["spin_end_of_law"]) < 5.0
    assert dep["phi_max_dev_deg"] > 20.0
    lin = secs["linear"].values
    if equations == "corrected":
        # notes: corrected equations keep Delta theta at 180 deg to a few thousandths of a degree
        assert lin["retrieval"]["dtheta_max_deg"] < 0.01
        assert lin["deployment"]["dtheta_max_deg"] < 0.01
    else:
        # the printed equations reproduce the paper's Fig. 6c swing (+-6 deg read off the plot)
        assert 3.0 < lin["retrieval"]["dtheta_max_deg"] < 8.0
        assert lin["deployment"]["dtheta_max_deg"] < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("equations, expected", [
    # issue 14's independent numbers: max |Delta theta - 180| before the first slack from
    # a 0.1 and a 1 deg asymmetric start (corrected) and from 0.1 deg (printed)
    ("corrected", {0.1: 0.46, 1.0: 4.7}),
    ("paper", {0.1: 8.3}),
])
def test_deployment_amplifies_an_asymmetric_start(equations, expected):
    (dep,) = reproduce.compute_all(equations=equations, sections=["deployment"])
    asym = dep.values["dtheta_asymmetric"]
    for delta, peak in expected.items():
        assert asym[delta]["before_slack_deg"] == pytest.approx(peak, rel=0.03), (delta, asym)
        assert asym[delta]["before_slack_deg"] > 4.0 * delta  # amplified, not just carried
    # the symmetric start keeps the pair collinear (corrected: by symmetry; printed: the
    # amplified round-off, issue 14's 0.2 deg)
    limit = 1e-3 if equations == "corrected" else 0.3
    assert dep.values["dtheta_max_deg"] < limit


def test_srp_section_answers_with_the_closed_form():
    """Issue 14, part 4: the differential SRP against the spin that carries it
    (l (theta'+1)^2 n^2 = delta a): the 200 m, 10 n station-keeping formation holds a 1 %
    area-to-mass difference (7.5 n needed) and not 10 % (26 n); the retrieval, whose spin only
    grows from 30 n at 500 m (16 n needed for 10 %), holds both; the deployment, whose spin
    falls through zero, slackens earlier with any."""
    (sec,) = reproduce.compute_all(sections=["srp"])
    v = sec.values
    assert v["a_m_s2"] == pytest.approx(1.3 * 4.45e-6 / 100.0, rel=1e-3)
    assert v["spin_needed_0.01"][200.0] < 10.0 < v["spin_needed_0.1"][200.0]
    assert v["spin_needed_0.1"][500.0] < 30.0
    runs = v["runs"]
    sk = runs["station-keeping 200 m, 10 n, 2 T (Figs. 7-8)"]
    assert sk[0.0] is None and sk[0.01] is None and sk[0.1] is not None
    ret = runs["retrieval 500 -> 50 m, 30 n (Fig. 12)"]
    assert all(t is None for t in ret.values())
    dep = runs["deployment 50 -> 500 m, 30 n (Fig. 11)"]
    assert dep[0.01] < dep[0.0] and dep[0.1] < dep[0.01]
    assert v["shift_km"] == pytest.approx(-162.0, rel=0.01)  # -a/9 in km (closed form)
