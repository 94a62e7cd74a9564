"""Files written whole or not at all (:mod:`ins_testbed.report.atomic`): figures as tables."""

import pytest

from ins_testbed.report import plots


def _figure():
    fig = plots._figure((2, 2), 50)
    fig.subplots().plot([0, 1], [1, 0])
    return fig


def test_a_figure_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """A PNG interrupted half-way leaves the file that was there, and no temporary file beside it."""
    png = tmp_path / "f.png"
    plots.save(_figure(), png)
    first = png.read_bytes()
    assert first.startswith(b"\x89PNG") and len(first) > 100
    fig = _figure()

    def broken(fh, **kwargs):
        fh.write(b"\x89PNG half a picture")
        raise KeyboardInterrupt  # as a Ctrl-C would, mid-write

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(KeyboardInterrupt):
        plots.save(fig, png)
    assert png.read_bytes() == first
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]
