"""The hydraulics figures (head_history, nappe_profiles, weir_profiles, streamlines, discharges),
the GIF animation (`weirsph animate`) and their numeric helpers.

The runs are short and coarse (a few seconds in all): they check that every figure is drawn
from real run files and reads as a picture, not that the physics has converged.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

import weirsph
from helpers import PNG_MAGIC, run_cli
from weirsph import hydraulics, plots
from weirsph.output import RunFileError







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
    """Short coarse runs of the four hydraulics scenes (the tank twice: correction on and off)."""
    root = tmp_path_factory.mktemp("figs")
    out = {}
    specs = {
        "tank_on": ("draining_tank", dict(resolution=10, t_end=0.3)),
        "tank_off": ("draining_tank", dict(resolution=10, t_end=0.3, hydrostatic_correction=False)),
        "gate": ("weir_gate", dict(resolution=20, t_end=0.1)),
        "weir": ("sharp_crested_weir", dict(resolution=20, t_end=0.3)),
        "channel": ("open_channel", dict(resolution=10, t_end=0.3)),
    }
    for tag, (name, values) in specs.items():
        out[tag] = weirsph.run(weirsph.load_scene(name, **values), out=root / tag, quiet=True)
    return out


# ---------------------------------------------------------------------------- numeric helpers
def test_time_window_selects_the_last_seconds():
    t = np.arange(0.0, 3.0001, 0.5)
    np.testing.assert_array_equal(plots.time_window(t, 1.0), t >= 2.0)
    assert plots.time_window(t, 10.0).all()  # a run shorter than the window: all of it
    assert plots.time_window(np.zeros(0), 1.0).size == 0
    with pytest.raises(ValueError):
        plots.time_window(t, 0.0)


def test_time_average_ignores_nan_and_keeps_empty_bins_nan():
    rows = np.array([[1.0, np.nan, 5.0, np.nan],
                     [3.0, 2.0, np.nan, np.nan],
                     [100.0, 100.0, 100.0, 100.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "mean of empty slice"
        avg = plots.time_average(rows, mask=[True, True, False])
    np.testing.assert_allclose(avg[:3], [2.0, 2.0, 5.0])
    assert math.isnan(avg[3])
    np.testing.assert_allclose(plots.time_average(rows), [104 / 3, 51.0, 52.5, 100.0])
    assert plots.time_average(np.array([1.0, np.nan, 3.0])) == pytest.approx(2.0)  # 1-D: a scalar


def test_running_mean():
    y = np.full(20, 0.7)
    np.testing.assert_allclose(plots.running_mean(y, 5), y)
    lin = np.arange(20.0)
    rm = plots.running_mean(lin, 5)
    np.testing.assert_allclose(rm[2:-2], lin[2:-2])  # centred: exact for a line away from the ends
    assert rm[0] == pytest.approx(1.0)  # window shrinks to samples 0..2 at the start
    np.testing.assert_allclose(plots.running_mean(lin, 4), plots.running_mean(lin, 5))  # even -> odd
    gappy = np.array([1.0, np.nan, 3.0, np.nan, np.nan, np.nan, np.nan])
    rm = plots.running_mean(gappy, 3)
    assert rm[1] == pytest.approx(2.0) and math.isnan(rm[5])
    assert plots.running_mean(np.zeros(0), 3).size == 0


def test_first_crossing_interpolates():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([1.0, 0.6, 0.2, 0.1])
    assert plots.first_crossing(t, y, 0.4) == pytest.approx(1.5)
    assert plots.first_crossing(t, y, 0.6) == pytest.approx(1.0)
    assert plots.first_crossing(t, y, 2.0) == 0.0
    assert math.isnan(plots.first_crossing(t, y, 0.05))
    # the first crossing counts, not a later one after a rebound; NaN samples are skipped
    t2 = np.arange(6.0)
    y2 = np.array([1.0, np.nan, 0.0, 1.0, 0.0, 0.0])
    assert plots.first_crossing(t2, y2, 0.5) == pytest.approx(1.0)


def test_first_crossing_of_the_gamma_solution_gives_gamma_time():
    """The time-to-0.2-delta helper on the analytical draining curve gives Gamma's own time."""
    L, w, delta = 1.0, 0.4, 0.1
    t = np.linspace(0.0, 8.0, 4001)
    h = hydraulics.draining_tank_head(t, L, w, delta)
    t_exact = hydraulics.draining_tank_time(0.2 * delta, L, w, delta)
    assert plots.first_crossing(t, h, 0.2 * delta) == pytest.approx(t_exact, abs=1e-5)


def test_color_limits_are_robust():
    v = np.concatenate([np.linspace(0.0, 1.0, 1000), [50.0, -40.0]])  # two splashes
    lo, hi = plots.color_limits(v)
    assert -0.05 < lo <= 0.0 and 0.95 < hi < 1.05
    assert plots.color_limits([]) == (0.0, 1.0)
    lo, hi = plots.color_limits([2.0, 2.0])
    assert hi > lo


def test_shepard_grid_on_a_lattice():
    dx = 0.01
    xs, zs = np.meshgrid(np.arange(0.5, 40) * dx, np.arange(0.5, 20) * dx)  # 0.4 m x 0.2 m of water
    x, z = xs.ravel(), zs.ravel()
    vals = np.column_stack([np.full(x.size, 0.3), 2.0 * x + 1.0])
    xg = np.array([0.2])
    zg = np.array([0.1, 0.2, 0.26])  # interior, at the free surface, 6 dx above it
    f, fill = plots.shepard_grid(x, z, vals, np.full(x.size, dx * dx), xg, zg, dx)
    assert f.shape == (3, 1, 2) and fill.shape == (3, 1)
    assert f[0, 0, 0] == pytest.approx(0.3) and f[1, 0, 0] == pytest.approx(0.3)  # constants exact
    assert f[0, 0, 1] == pytest.approx(1.4, abs=1e-3 * dx * 2)  # linear in x, symmetric support
    assert fill[0, 0] == pytest.approx(1.0, abs=0.01)
    assert fill[1, 0] == pytest.approx(0.5, abs=0.05)
    assert fill[2, 0] == 0.0 and np.isnan(f[2, 0]).all()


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
    info = plots.head_times(on)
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


def test_gate_geometry_of_the_weir_gate(runs):
    """The Rehbock and orifice references of weir_gate use crest 0.2 m and the opening 0.03-0.05 m."""
    geo = plots._gate_geometry(runs["gate"])
    assert geo["crest_z"] == pytest.approx(0.2) and geo["height"] == pytest.approx(0.2)
    assert geo["openings"] == [pytest.approx((0.03, 0.05))]
    assert plots._gate_geometry(runs["weir"]) is None  # one plate, no opening
    q = plots._inflow_q(runs["weir"], np.array([0.0, 0.2]))
    np.testing.assert_allclose(q, 0.203)
    q = plots._inflow_q(runs["channel"], np.array([0.0, 0.2]))
    np.testing.assert_allclose(q, 0.5 * 0.2)  # U H
    assert plots._inflow_q(runs["gate"], np.array([0.0])) is None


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
    # the CLI draws every listed figure; head_history once for both tank runs
    tank_on, tank_off, weir = runs["tank_on"].path, runs["tank_off"].path, runs["weir"].path
    out = tmp_path / "plot"
    proc = run_cli("plot", tank_on, tank_off, weir, "--out", out)
    assert proc.returncode == 0, proc.stderr
    names = sorted(Path(line).name for line in proc.stdout.split())
    assert names == sorted([
        "tank_on_pressure_snapshot.png", "tank_off_pressure_snapshot.png", "weir_pressure_snapshot.png",
        "energy_drift.png", "head_history.png", "weir_nappe_profiles.png", "weir_weir_profiles.png",
        "weir_streamlines.png", "weir_streamlines_weir.png", "weir_discharges.png",
    ])
    for name in names:
        assert_image(out / name)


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
