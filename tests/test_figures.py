"""The paper's figures as PNGs: ``tether_gym.figures.write_figures`` (headless, quick mode)."""

import pytest

pytest.importorskip("matplotlib")

from tether_gym import figures, reproduce  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _check_png(path):
    assert path.is_file()
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    # a real plot: well above an empty canvas, and under the docs' 200 KB budget
    assert 5_000 < len(data) < 200_000


def test_quick_figures_written_as_png(tmp_path):
    paths = figures.write_figures(tmp_path / "out", figures=["fig04", 8], quick=True)
    out = tmp_path / "out"
    assert paths == [out / "fig04.png", out / "fig08.png", out / "fig08_d.png"]
    for path in paths:
        _check_png(path)
        pdf = path.with_suffix(".pdf").read_bytes()  # a vector copy beside each PNG
        assert pdf[:5] == b"%PDF-" and len(pdf) > 5_000
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [p.name for p in paths] + [p.with_suffix(".pdf").name for p in paths])


@pytest.mark.slow  # the whole spans (~15 s): the quick ones end before the marks
def test_every_mark_is_named_and_angles_have_no_offset():
    """Each panel that draws the end of the law, the first slack and the shade after it names
    them in its own legend (a panel shown alone explains its marks), and no degree axis
    carries an offset or an exponent (fig11 and fig12; fig11 has all three marks in four
    panels, fig12 the law's end in four)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = figures._Runs("corrected", False)
    for name, slack in (("fig11", True), ("fig12", False)):
        fig = figures.FIGURES[name](plt, runs)
        try:
            fig.canvas.draw()
            marked = [ax for ax in fig.axes
                      if "end of the length law" in ax.get_legend_handles_labels()[1]]
            assert len(marked) == 4, name
            assert all(("first slack" in ax.get_legend_handles_labels()[1]) == slack
                       for ax in marked), name
            for ax in fig.axes:
                labels = ax.get_legend_handles_labels()[1]
                lines = [ln for ln in ax.get_lines() if ln.get_linestyle() in ("--", ":")
                         and ln.get_xdata()[0] == ln.get_xdata()[-1]]  # vertical marks
                if any(ln.get_linestyle() == "--" for ln in lines):
                    assert "end of the length law" in labels, (name, ax.get_title())
                if any(ln.get_linestyle() == ":" for ln in lines):
                    assert {"first slack", "after it: the taut model does not hold"} \
                        <= set(labels), (name, ax.get_title())
                for axis, label in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
                    if "[deg]" in label:
                        assert axis.get_major_formatter().get_offset() == "", (name, label)
        finally:
            plt.close(fig)


@pytest.mark.slow  # default suite: about 2 minutes
def test_quick_figure_with_printed_equations(tmp_path):
    paths = figures.write_figures(tmp_path, equations="paper", figures=["fig12"], quick=True)
    assert [p.name for p in paths] == ["fig12.png", "fig12_b.png", "fig12_d.png"]
    _check_png(paths[0])


@pytest.mark.slow  # default suite: about 2 minutes
def test_readme_panels_are_shown_at_their_own_size_with_readme_sized_text(tmp_path):
    """Issue 13: in the README (~830 px wide, 16 px text) a panel is shown unscaled when it is
    at most 830 px wide, and its smallest text (8 pt at 150 dpi) is then 16.7 px high."""
    from PIL import Image

    paths = figures.write_figures(tmp_path, figures=["fig11"], quick=True)
    assert [p.name for p in paths] == ["fig11.png", "fig11_b.png", "fig11_c.png", "fig11_d.png",
                                    "fig11_f.png"]
    for panel in paths[1:]:
        _check_png(panel)
        width, height = Image.open(panel).size
        assert 500 < width <= 830 and 400 < height < 900, (panel.name, width, height)
    assert min(figures.FONT.values()) * figures.DPI / 72.0 >= 16.0
    assert Image.open(paths[0]).size[0] > 2000  # the whole figure would be shrunk ~3x


def test_every_paper_figure_has_a_builder():
    assert list(figures.FIGURES) == [f"fig{k:02d}" for k in range(2, 13)]


@pytest.mark.parametrize("name", ["fig01", "fig13", "halo", 99])
def test_unknown_figure_name(tmp_path, name):
    with pytest.raises(ValueError, match="unknown figure"):
        figures.write_figures(tmp_path, figures=[name], quick=True)
    assert not any(tmp_path.iterdir())  # rejected before anything is written


def test_unknown_equation_set(tmp_path):
    with pytest.raises(ValueError, match="equations must be one of"):
        figures.write_figures(tmp_path, equations="errata", figures=["fig04"], quick=True)


def test_reproduce_cli_figures_option(tmp_path, monkeypatch, capsys):
    calls = []

    def fake(outdir, equations="corrected", figures=None, quick=False):
        calls.append((outdir, equations))
        return [tmp_path / "fig02.png"]

    monkeypatch.setattr(reproduce, "write_figures", fake)  # the CLI imports it
    assert reproduce.main(["--figures", str(tmp_path), "--equations", "paper"]) == 0
    out, _ = capsys.readouterr()
    assert calls == [(str(tmp_path), "paper")]
    assert "fig02.png" in out and "figures written" in out
    assert "paper value" not in out  # the table is skipped
    with pytest.raises(SystemExit):
        reproduce.main(["--figures", str(tmp_path), "--reference"])
