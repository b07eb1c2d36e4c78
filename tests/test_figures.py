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
    assert paths == [tmp_path / "out" / "fig04.png", tmp_path / "out" / "fig08.png"]
    for path in paths:
        _check_png(path)


def test_quick_figure_with_printed_equations(tmp_path):
    (path,) = figures.write_figures(tmp_path, equations="paper", figures=["fig12"], quick=True)
    _check_png(path)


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
