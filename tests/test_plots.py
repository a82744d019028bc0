"""The hydraulics figures (weirsph.plots: head_history, nappe_profiles, weir_profiles, streamlines,
discharges), draw_figures (what `weirsph plot` draws, skipping what a run cannot show), the units
on every axis, the GIF animation (`weirsph animate`), and the run measurements they draw.

The runs are short and coarse (a few seconds in all): they check that every figure is drawn
from real run files and reads as a picture, not that the physics has converged.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image, ImageSequence

import weirsph
from helpers import PNG_MAGIC, run_cli
from weirsph import hydraulics, plots
from weirsph.analysis import measures
from weirsph.io.output import RunFileError


def assert_image(path: Path, min_size: int = 300) -> np.ndarray:
    """A valid PNG that PIL opens, of a sensible size, and not a blank canvas."""
    path = Path(path)
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC, path
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert min(im.size) >= min_size, (path, im.size)
        a = np.asarray(im.convert("RGB"), dtype=float) / 255.0
    assert a.std() > 0.05, f"{path}: blank"
    # more than a frame and a title: a good share of the pixels are not background white
    assert (a.min(axis=2) < 0.9).mean() > 0.02, f"{path}: nearly empty"
    return a


# ---------------------------------------------------------------------------- runs
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Short coarse runs of the four hydraulics scenes (the tank twice: correction on and off)
    and of a closed tank (the hydrostatic tank: no inflow, outflow or sink)."""
    root = tmp_path_factory.mktemp("figs")
    out = {}
    specs = {
        "tank_on": ("draining_tank", dict(resolution=10, t_end=0.3)),
        "tank_off": ("draining_tank", dict(resolution=10, t_end=0.3, hydrostatic_correction=False)),
        "gate": ("weir_gate", dict(resolution=20, t_end=0.1)),
        "weir": ("sharp_crested_weir", dict(resolution=20, t_end=0.3)),
        "channel": ("open_channel", dict(resolution=10, t_end=0.3)),
        "closed": ("hydrostatic_tank", dict(resolution=10, t_end=0.1, output_interval=0.05)),
    }
    for tag, (name, values) in specs.items():
        out[tag] = weirsph.run(weirsph.load_scene(name, **values), out=root / tag, quiet=True)
    return out


# ---------------------------------------------------------------------------- helpers
def test_color_limits_are_robust():
    v = np.concatenate([np.linspace(0.0, 1.0, 1000), [50.0, -40.0]])  # two splashes
    lo, hi = plots.color_limits(v)
    assert -0.05 < lo <= 0.0 and 0.95 < hi < 1.05
    assert plots.color_limits([]) == (0.0, 1.0)
    lo, hi = plots.color_limits([2.0, 2.0])
    assert hi > lo


# ---------------------------------------------------------------------------- series attributes
def test_result_series_attrs(runs):
    r = runs["weir"]
    X = r.series_attrs["nappe_X"]
    assert X.ndim == 1 and X.size == r.series["nappe_upper"].shape[1] == r.series["nappe_lower"].shape[1]
    assert X[0] == pytest.approx(-1.0) and X[-1] == pytest.approx(2.0)
    for name in ("u_apex", "p_crest"):
        assert r.series_attrs[f"{name}_z"].size == r.series[name].shape[1]
    assert runs["tank_on"].series_attrs == {}  # no probe constants in the tank


# ---------------------------------------------------------------------------- figures
def test_head_history(runs, tmp_path):
    on, off = runs["tank_on"], runs["tank_off"]
    info = measures.head_times(on)
    assert info["L"] == pytest.approx(1.0) and info["w"] == pytest.approx(0.4)
    assert info["delta"] == pytest.approx(0.1, abs=1e-9)
    assert info["h_target"] == pytest.approx(0.02, abs=1e-9)
    assert info["t_gamma"] == pytest.approx(hydraulics.draining_tank_time(0.02, 1.0, 0.4, 0.1), rel=1e-6)
    assert math.isnan(info["t_sph"])  # 0.3 s is far too short to drain to 0.2 delta
    np.testing.assert_allclose(info["h"], on.series["level"] - 0.4)
    paths = plots.head_history([on, off], out_dir=tmp_path)
    assert paths == [tmp_path / "head_history.png"]
    assert_image(paths[0])
    assert plots.head_history(on, out_dir=tmp_path, filename="one.png") == [tmp_path / "one.png"]


def test_nappe_and_weir_profiles(runs, tmp_path):
    r = runs["weir"]
    paths = plots.nappe_profiles(r, out_dir=tmp_path)
    assert paths == [tmp_path / "nappe_profiles.png"]
    assert_image(paths[0])
    paths = plots.weir_profiles(r, out_dir=tmp_path, prefix="w_")
    assert paths == [tmp_path / "w_weir_profiles.png"]
    assert_image(paths[0])


def test_streamlines(runs, tmp_path):
    paths = plots.streamlines(runs["weir"], out_dir=tmp_path)
    assert paths == [tmp_path / "streamlines.png", tmp_path / "streamlines_weir.png"]  # with a weir: a zoom too
    for p in paths:
        assert_image(p)
    paths = plots.streamlines(runs["gate"], out_dir=tmp_path, prefix="gate_")
    assert paths == [tmp_path / "gate_streamlines.png"]
    assert_image(paths[0])


def test_discharges(runs, tmp_path):
    for tag in ("gate", "weir", "channel"):
        paths = plots.discharges(runs[tag], out_dir=tmp_path, prefix=f"{tag}_")
        assert paths == [tmp_path / f"{tag}_discharges.png"]
        assert_image(paths[0])


def test_figures_refuse_scenes_without_their_probes(runs, tmp_path):
    tank = runs["tank_on"]
    with pytest.raises(RunFileError, match="nappe probe"):
        plots.nappe_profiles(tank, out_dir=tmp_path)
    with pytest.raises(RunFileError, match="discharge probe"):
        plots.discharges(tank, out_dir=tmp_path)
    with pytest.raises(RunFileError, match="weir"):
        plots.head_history(runs["channel"], out_dir=tmp_path)
    with pytest.raises(RunFileError, match="profile probe"):
        plots.weir_profiles(tank, out_dir=tmp_path)


def test_scene_figures_are_known_and_plot_draws_them(runs, tmp_path):
    from weirsph.scene import FIGURES

    assert set(FIGURES) == set(plots.FIGURES)
    for name in ("draining_tank", "weir_gate", "sharp_crested_weir", "open_channel"):
        figs = weirsph.load_scene(name)["figures"]
        assert set(figs) <= set(FIGURES) and len(figs) > 2, (name, figs)
    # the CLI draws every listed figure it can; head_history once for both tank runs, the energy
    # drift only for the closed tank (the draining tank has a sink, the weir an inflow and an outflow)
    tank_on, tank_off, weir, closed = (runs[k].path for k in ("tank_on", "tank_off", "weir", "closed"))
    out = tmp_path / "plot"
    proc = run_cli("plot", tank_on, tank_off, weir, closed, "--out", out)
    assert proc.returncode == 0, proc.stderr
    names = sorted(Path(line).name for line in proc.stdout.split())
    assert names == sorted([
        "tank_on_pressure_snapshot.png", "tank_off_pressure_snapshot.png", "weir_pressure_snapshot.png",
        "closed_pressure_snapshot.png", "energy_drift.png", "head_history.png", "weir_nappe_profiles.png",
        "weir_weir_profiles.png", "weir_streamlines.png", "weir_streamlines_weir.png", "weir_discharges.png",
    ])
    for name in names:
        assert_image(out / name)


# ---------------------------------------------------------------------------- draw_figures
@pytest.fixture
def drawn(monkeypatch):
    """Every matplotlib Figure saved while the test runs, with its file, in order (a hook on savefig)."""
    seen = []
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        seen.append((Path(fname), self))
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return seen


def unitless_labels(fig: Figure) -> list[str]:
    """The axis and colour-bar labels of a figure that are missing or give no unit in brackets
    (outside any $...$ mathtext), as 'axes title: x/y: label'; hidden axes (an empty panel) aside."""
    bad = []
    for ax in fig.axes:
        if not ax.axison:
            continue
        colorbar = ax.get_label() == "<colorbar>" or getattr(ax, "_colorbar", None) is not None
        labels = [("x", ax.get_xlabel()), ("y", ax.get_ylabel())]
        if colorbar:  # one label, along the bar
            labels = [(w, lab) for w, lab in labels if lab] or [("bar", "")]
        for which, lab in labels:
            if not re.search(r"\[[^\[\]]+\]", re.sub(r"\$[^$]*\$", "", lab)):
                bad.append(f"{'colour bar' if colorbar else ax.get_title()[:40]!r}: {which}: {lab!r}")
    return bad


def test_every_axis_of_every_figure_has_a_unit(runs, tmp_path, drawn):
    """Each standard figure once, from the cheapest run that has it: every axis and colour bar
    is labelled with a unit in brackets."""
    closed, tank, channel, weir = runs["closed"], runs["tank_on"], runs["channel"], runs["weir"]
    files = (plots.pressure_snapshot(closed, out_dir=tmp_path) + plots.energy_drift(closed, out_dir=tmp_path)
             + plots.head_history(tank, out_dir=tmp_path) + plots.streamlines(closed, out_dir=tmp_path)
             + plots.discharges(channel, out_dir=tmp_path) + plots.nappe_profiles(weir, out_dir=tmp_path)
             + plots.weir_profiles(weir, out_dir=tmp_path))
    assert [p for p, _ in drawn] == files
    assert {p.stem for p in files} == set(plots.FIGURES)
    for path, fig in drawn:
        assert len([ax for ax in fig.axes if ax.axison]) >= 1, path
        assert unitless_labels(fig) == [], path.name
    # the pressure snapshot and the streamlines have a colour bar, and it was checked
    assert sum(ax.get_label() == "<colorbar>" for _, fig in drawn for ax in fig.axes) == 2


def test_unitless_labels_catches_a_bare_label():
    """The unit check itself: a bracket inside mathtext or no label at all is not a unit."""
    fig = Figure()
    ax = fig.add_subplot()
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$E_{[pot]}$")
    assert len(unitless_labels(fig)) == 1
    ax.set_ylabel("")
    assert len(unitless_labels(fig)) == 1
    ax.set_ylabel(r"$X/h_0$ [-]")
    assert unitless_labels(fig) == []


def test_draw_figures_skips_a_figure_the_scene_has_no_probe_for(runs, tmp_path):
    tank = runs["tank_on"]
    names = ["pressure_snapshot", "nappe_profiles", "weir_profiles", "discharges", "head_history"]
    report = plots.draw_figures(tank, out_dir=tmp_path, figures=names)
    assert isinstance(report, plots.FigureReport)
    assert report.paths == [tmp_path / "pressure_snapshot.png", tmp_path / "head_history.png"]
    for p in report.paths:
        assert_image(p)
    run = str(tank.path)
    assert report.skipped == [
        ("nappe_profiles", run, "the scene has no nappe probe"),
        ("weir_profiles", run, "the scene has no profile probe of u or p"),
        ("discharges", run, "the scene has no discharge probe"),
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["head_history.png", "pressure_snapshot.png"]
    assert report.skipped_lines()[0] == f"nappe_profiles not drawn for {run}: the scene has no nappe probe"


def test_draw_figures_energy_drift_only_for_closed_scenes(runs, tmp_path, drawn):
    closed, channel, tank = runs["closed"], runs["channel"], runs["tank_on"]
    report = plots.draw_figures([channel, closed, tank], out_dir=tmp_path, figures=["energy_drift"])
    assert report.paths == [tmp_path / "energy_drift.png"]
    assert_image(report.paths[0])
    assert report.skipped == [
        ("energy_drift", str(channel.path),
         "energy drift is drawn only for closed scenes (this one has an inflow and an outflow)"),
        ("energy_drift", str(tank.path), "energy drift is drawn only for closed scenes (this one has a sink)"),
    ]
    # the figure overlays the closed run alone
    (path, fig), = drawn
    assert path == report.paths[0]
    legend = fig.axes[0].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [plots.run_label(closed)]
    # the open channel's scene lists energy_drift: the standard figures skip it, draw the rest
    assert "energy_drift" in channel.scene["figures"]
    report = plots.draw_figures(channel, out_dir=tmp_path / "channel")
    assert [p.name for p in report.paths] == ["pressure_snapshot.png", "discharges.png"]
    assert [(name, run) for name, run, _ in report.skipped] == [("energy_drift", str(channel.path))]
    # and draw_standard_figures, the same without the report, does not raise either
    paths = plots.draw_standard_figures([channel, tank], out_dir=tmp_path / "std")
    assert "energy_drift.png" not in {p.name for p in paths} and len(paths) == 4


def test_draw_figures_draws_only_the_figures_asked_for(runs, tmp_path):
    channel, closed = runs["channel"], runs["closed"]
    report = plots.draw_figures([channel, closed], out_dir=tmp_path, figures=["discharges"])
    assert report.paths == [tmp_path / "channel_discharges.png"]
    assert_image(report.paths[0])
    assert report.skipped == [("discharges", str(closed.path), "the scene has no discharge probe")]
    assert [p.name for p in tmp_path.iterdir()] == ["channel_discharges.png"]


def test_draw_figures_unknown_name_is_an_error_naming_the_known_ones(runs, tmp_path):
    with pytest.raises(RunFileError, match="unknown figure 'pressure'; known: pressure_snapshot, energy_drift, "
                                           "head_history, nappe_profiles, weir_profiles, streamlines, discharges"):
        plots.draw_figures(runs["channel"], out_dir=tmp_path, figures=["discharges", "pressure"])
    assert not tmp_path.exists() or not any(tmp_path.iterdir())  # checked before anything is drawn


def test_draw_figures_records_a_figure_that_fails(runs, tmp_path, monkeypatch):
    """A figure that passes the checks up front and still fails is skipped with its own message
    (less the run path, which the report gives); the other figures are drawn."""
    channel = runs["channel"]

    def broken(result, out_dir=None, prefix=""):
        raise RunFileError(f"{result.path}: the series 'q_mid' is all NaN")

    monkeypatch.setitem(plots.FIGURES, "discharges", broken)
    report = plots.draw_figures(channel, out_dir=tmp_path, figures=["discharges", "pressure_snapshot"])
    assert report.paths == [tmp_path / "pressure_snapshot.png"]
    assert report.skipped == [("discharges", str(channel.path), "the series 'q_mid' is all NaN")]

    def buggy(result, out_dir=None, prefix=""):
        raise TypeError("a bug")

    monkeypatch.setitem(plots.FIGURES, "discharges", buggy)
    with pytest.raises(TypeError):  # a bug is not a figure that does not apply
        plots.draw_figures(channel, out_dir=tmp_path, figures=["discharges"])


def test_nappe_title_says_h0_is_the_rehbock_estimate(runs, tmp_path, drawn):
    weir = runs["weir"]
    assert weir.scene["probe"][[p["name"] for p in weir.scene["probe"]].index("nappe")]["h0"] is None
    plots.nappe_profiles(weir, out_dir=tmp_path)
    (_, fig), = drawn
    title = fig.axes[0].get_title()
    h0 = hydraulics.rehbock_head(0.203, 0.3)
    assert f"h0 = {h0:.4g} m, the Rehbock head of the inflow q = 0.203" in title
    assert "not the head the run measured" in title and "measured head: h_up - crest" in title


# ---------------------------------------------------------------------------- animation
def _gif_frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return [np.asarray(fr.convert("RGB"), dtype=float) / 255.0 for fr in ImageSequence.Iterator(im)]


def test_animate_api(runs, tmp_path):
    r = runs["gate"]
    n = len(r)
    assert n >= 5
    paths = plots.animate(r, out=tmp_path / "a.gif", fps=5)
    assert paths == [tmp_path / "a.gif"]
    frames = _gif_frames(paths[0])
    assert len(frames) == n
    with Image.open(paths[0]) as im:
        assert im.info["duration"] == pytest.approx(200, abs=10)  # 5 fps
    for a in frames:
        assert a.std() > 0.05  # not blank
        assert min(a.shape[:2]) >= 250
    assert not np.array_equal(frames[0], frames[-1])  # the water moved (and the time changed)
    # every K-th frame, the first always
    assert len(_gif_frames(plots.animate(r, out=tmp_path / "b.gif", every=2)[0])) == math.ceil(n / 2)
    # default: animation.gif next to the run
    assert plots.animate(runs["tank_on"], every=10) == [runs["tank_on"].path.parent / "animation.gif"]
    with pytest.raises(ValueError):
        plots.animate(r, out=tmp_path / "c.gif", fps=0)


def test_animate_cli(runs, tmp_path):
    run_dir = runs["tank_on"].path.parent
    n = len(runs["tank_on"])
    gif = tmp_path / "sub" / "tank.gif"
    proc = run_cli("animate", run_dir / "run.h5", "--out", gif, "--fps", "4", "--every", "1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(gif)
    assert len(_gif_frames(gif)) == n


@pytest.mark.parametrize("args, fragment", [
    (["--out", "movie.png"], "ending in .gif"),
    (["--fps", "0"], "whole number >= 1"),
    (["--every", "x"], "whole number >= 1"),
])
def test_animate_cli_bad_options(runs, args, fragment):
    proc = run_cli("animate", runs["tank_on"].path, *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("weirsph: error:") and fragment in lines[0], proc.stderr


def test_animate_cli_missing_run(tmp_path):
    proc = run_cli("animate", tmp_path / "nothing" / "run.h5")
    assert proc.returncode == 2
    assert proc.stderr.startswith("weirsph: error:") and "no such file" in proc.stderr
