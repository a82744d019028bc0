"""The tailwater outflow (weirsph.effects.tailwater): an outflow buffer holding a prescribed
depth.  A uniform flow against a tailwater of its own depth stays uniform; still water against
its own depth stays still and loses nothing; against a lower one it drains through the
rarefaction of shallow-water theory; a rising tailwater fills the buffer to its level; water
leaves only through the threshold and the bookkeeping is exact to the particle; the scene
checks; the state continues bitwise from a checkpoint."""

from __future__ import annotations

import math

import numpy as np
import pytest

import weirsph
from helpers import assert_bookkeeping_exact
from weirsph.compile import compile_scene
from weirsph.io import checkpoint
from weirsph.particles import FLUID, OUTFLOW
from weirsph.solver import Simulation

G = 9.81


def _still(depth=0.2, tailwater=0.2, **over):
    """Still water `depth` deep in a channel closed upstream by a wall, open downstream at
    x = 1.0 m to a tailwater `tailwater` deep; dx = 0.02 m."""
    data = {
        "name": "tailwater_still", "depth": depth, "resolution": 10, "t_end": 2.0,
        "output_interval": 0.5, "series_interval": 0.01, "figures": [],
        "domain": {"x": [-0.2, 1.5], "z": [-0.2, 0.6]},
        "outflow": {"x": 1.0, "depth": tailwater, "bed": 0.0},
        "fluid": [{"x": [0.0, 1.0], "z": [0.0, depth]}],
        "wall": [{"name": "bed", "x": [-0.2, 1.5], "z": [-0.2, 0.0]},
                 {"name": "upstream wall", "x": [-0.2, 0.0], "z": [0.0, 0.6]}],
        "probe": [{"name": "h_mid", "type": "gauge", "x": 0.5}, {"name": "h_end", "type": "gauge", "x": 0.9}],
    }
    data.update(over)
    return weirsph.load_scene(data)


@pytest.fixture(scope="module")
def held_channel(tmp_path_factory):
    """open_channel (U = 0.5 m/s, H = 0.2 m, q = 0.1 m^2/s, Froude 0.36) with its free outflow
    replaced by a tailwater of the flow's own depth."""
    scene = weirsph.load_scene("open_channel", resolution=10, t_end=2.0,
                               **{"outflow.depth": 0.2, "outflow.bed": 0.0})
    return weirsph.run(scene, out=tmp_path_factory.mktemp("held"), quiet=True)


def test_only_the_tailwater_outflow_runs(held_channel):
    """A scene with a tailwater runs the tailwater effect and not the free outflow's, and the
    free outflow scene runs no tailwater code."""
    effects = held_channel.parameters["effects"].split(",")
    assert "tailwater_outflow" in effects and "outflow_buffer" not in effects
    free = compile_scene(weirsph.load_scene("open_channel", resolution=10)).effects
    assert "outflow_buffer" in free and "tailwater_outflow" not in free


def test_uniform_flow_against_its_own_depth_stays_uniform(held_channel):
    """The level at mid-channel and upstream stays within 1 % of 0.2 m and the discharge within
    2 % of 0.1 m^2/s for 2 s (a drawdown of the outlet, what a buffer running ahead of the water
    makes without its holes filled, grew to 2.5 % by 2 s in a first version); the buffer stays
    full, 36 to 44 particles on its 4 x 10 sites, and moves with the water (0.5 m/s within 2 %)."""
    s = held_channel.series
    assert np.abs(s["h_mid"] / 0.2 - 1).max() < 0.01
    assert np.abs(s["h_up"] / 0.2 - 1).max() < 0.01
    late = s["time"] > 0.5
    assert abs(s["q_mid"][late].mean() / 0.1 - 1) < 0.02
    assert s["outflow_buffer_count"].min() >= 36 and s["outflow_buffer_count"].max() <= 44
    assert abs(s["outflow_velocity"][late].mean() / 0.5 - 1) < 0.02
    assert np.all(s["outflow_depth"] == 0.2)


def test_the_water_out_is_the_count_removed(held_channel):
    """Water leaves only over the threshold, and the discharge out, the particles removed
    times their area, is the inflow's 0.1 m^2/s within 3 % over t = 0.5 to 2 s; the particle
    bookkeeping (injected - deleted = present - initial) is exact at every sample."""
    s = held_channel.series
    assert_bookkeeping_exact(s)
    t, removed = s["time"], s["outflow_removed"]
    k0, k1 = np.searchsorted(t, 0.5), len(t) - 1
    dx = 0.02
    q_out = (removed[k1] - removed[k0]) * dx * dx / (t[k1] - t[k0])
    assert abs(q_out / 0.1 - 1) < 0.03, q_out
    assert np.all(np.diff(removed) >= 0)


def test_still_water_against_its_own_depth_stays_still(tmp_path):
    """Still water 0.2 m deep against a tailwater 0.2 m deep: after 2 s no particle is faster
    than 0.03 sqrt(g H) (a closed tank of this size stirs at about 0.01), the levels stay within
    dx/2 of 0.2 m, the buffer stands (its velocity below 0.01 m/s) and no particle leaves."""
    r = weirsph.run(_still(), out=tmp_path, quiet=True)
    f = r.frame(len(r.frame_times) - 1)
    water = f.kind == FLUID
    assert np.hypot(f.u[water], f.w[water]).max() < 0.03 * math.sqrt(G * 0.2)
    for name in ("h_mid", "h_end"):
        assert np.abs(r.series[name] - 0.2).max() < 0.5 * 0.02
    assert r.series["outflow_velocity"].max() < 0.01
    assert r.series["outflow_removed"][-1] == 0
    assert_bookkeeping_exact(r.series)


def test_a_lower_tailwater_drains_the_channel(tmp_path):
    """Against a tailwater of 0.15 m the 0.2 m of still water flows out through a rarefaction
    (shallow water: the outlet holds 0.15 m, subcritical, and the Riemann invariant gives the
    water there u = 2 (sqrt(g 0.2) - sqrt(g 0.15)) = 0.375 m/s until the wave returns from the
    wall 1 m upstream, after about 1.5 s).  Over t = 0.8 to 1 s the level next to the outlet is
    within dx/2 of 0.15 m and the outflow's velocity within 5 % of 0.375 m/s (a buffer whose
    velocity was frozen at the crossing held the level at 0.18 m); the water removed is
    exactly what the domain has lost."""
    r = weirsph.run(_still(tailwater=0.15, t_end=1.0), out=tmp_path, quiet=True)
    s = r.series
    late = s["time"] > 0.8
    assert abs(s["h_end"][late].mean() - 0.15) < 0.5 * 0.02
    u_theory = 2 * (math.sqrt(G * 0.2) - math.sqrt(G * 0.15))
    assert abs(s["outflow_velocity"][late].mean() / u_theory - 1) < 0.05
    f0, f1 = r.frame(0), r.frame(len(r.frame_times) - 1)
    lost = int(np.sum(f0.kind == FLUID) - np.sum(f1.kind == FLUID))
    assert lost > 0 and lost == int(s["outflow_removed"][-1])
    assert_bookkeeping_exact(s)


def test_a_rising_tailwater_fills_the_buffer_to_its_level(tmp_path):
    """A table [[0, 0.2], [0.2, 0.25]]: the buffer's water reaches the new level (sites of its
    12th row, centre 0.23 m, the last below 0.25 m, are filled) and stands less than dx above
    it; the particles it adds count as injected and the bookkeeping stays exact."""
    scene = weirsph.load_scene("open_channel", resolution=10, t_end=0.4, **{
        "outflow.depth": [[0.0, 0.2], [0.2, 0.25]], "outflow.bed": 0.0, "domain.z": [-0.2, 0.5]})
    r = weirsph.run(scene, out=tmp_path, quiet=True)
    s = r.series
    np.testing.assert_allclose(s["outflow_depth"][-1], 0.25)
    f0, f1 = r.frame(0), r.frame(len(r.frame_times) - 1)
    assert f0.z[f0.kind == OUTFLOW].max() == pytest.approx(0.19)
    buf = f1.kind == OUTFLOW
    assert np.any(np.abs(f1.z[buf] - 0.23) < 0.1 * 0.02)  # sites of the 12th row filled
    assert f1.z[buf].max() < 0.25 + 0.02  # water entering from upstream may stand a little higher
    assert s["n_injected"][-1] > 0
    assert_bookkeeping_exact(s)


@pytest.mark.parametrize("over, message", [
    ({"outflow.depth": 0.2}, "needs 'outflow.bed'"),
    ({"outflow.bed": 0.0}, "only a tailwater outflow has a bed"),
    ({"outflow.depth": -0.1, "outflow.bed": 0.0}, "must be > 0"),
    ({"outflow.depth": [[0.0, 0.2], [1.0, 0.0]], "outflow.bed": 0.0}, "must be > 0"),
    ({"outflow.depth": 0.005, "outflow.bed": 0.0}, "at least dx/2"),
    ({"outflow.depth": 0.9, "outflow.bed": 0.0}, "outside the domain"),
    ({"outflow.depth": 0.2, "outflow.bed": -0.1}, r"overlaps wall\[0\] \('bed'\)"),
])
def test_bad_tailwaters_are_refused(over, message):
    with pytest.raises(weirsph.SceneError, match=message):
        weirsph.load_scene("open_channel", resolution=10, **over)


def _advance(sim, steps):
    rows = []
    for _ in range(steps):
        sim.step(1.0)
        rows.append({k: np.asarray(v).tobytes() for k, v in sim.sample(sim.last_dt).items()})
    return rows


def test_the_tailwater_continues_bitwise_from_a_checkpoint(tmp_path):
    """The buffer's velocity and counts are checkpointed: a simulation restored from a
    checkpoint steps on bitwise like the one that wrote it."""
    scene = weirsph.load_scene("open_channel", resolution=10, **{
        "outflow.depth": [[0.0, 0.2], [0.05, 0.23]], "outflow.bed": 0.0})
    a = Simulation(compile_scene(scene))
    a.sweep()
    _advance(a, 60)
    tw = next(e for e in a.effects if e.name == "tailwater_outflow")
    assert tw.removed > 0 and tw.velocity_now > 0
    ckpt = checkpoint.capture(a, run_id="r", n_frames=1, n_series=61, next_series=0.0, last_frame_time=0.0,
                              wall_seconds=0.0, checkpoint_every=None)
    checkpoint.save(tmp_path, ckpt)
    b = Simulation(compile_scene(checkpoint.load(tmp_path).scene()))
    checkpoint.restore(checkpoint.load(tmp_path), b)
    assert _advance(a, 60) == _advance(b, 60)
    for name in ("x", "z", "u", "w", "rho"):
        assert getattr(a.store, name).tobytes() == getattr(b.store, name).tobytes(), name
    assert a.store.count(OUTFLOW) == b.store.count(OUTFLOW)


def _wave(absorbing):
    """Still water 0.2 m deep, 2 m long, closed upstream, against a tailwater of 0.2 m; a mound
    0.04 m high over x = 0.4 to 0.8 m released at t = 0 sends a wave each way (the upstream one
    returns from the wall), both at about sqrt(g H) = 1.4 m/s."""
    return _still(**{"t_end": 2.5, "domain": {"x": [-0.2, 2.5], "z": [-0.2, 0.6]},
                     "outflow": {"x": 2.0, "depth": 0.2, "bed": 0.0, "absorbing": absorbing, "relax_time": 5.0},
                     "fluid": [{"x": [0.0, 2.0], "z": [0.0, 0.2]}, {"x": [0.4, 0.8], "z": [0.2, 0.24]}],
                     "wall": [{"name": "bed", "x": [-0.2, 2.5], "z": [-0.2, 0.0]},
                              {"name": "upstream wall", "x": [-0.2, 0.0], "z": [0.0, 0.6]}],
                     "probe": [{"name": "h_mid", "type": "gauge", "x": 1.0}]})


@pytest.mark.slow
def test_an_absorbing_tailwater_lets_a_wave_out(tmp_path):
    """(Slow: two runs to t = 2.5 s, 61 to 109 s on one core of the 2-core AMD EPYC; the
    default suite keeps the tailwater's still-water and steady-flow tests.)

    The waves reach the outlet by t = 1 and 2 s.  Against the fixed level they are reflected
    and the channel still holds 66 % of the kinetic energy it had after the release over
    t = 2 to 2.5 s; the absorbing tailwater (the shallow-water invariants) lets them out and
    21 % is left (measured at this resolution): less than half of what the fixed level keeps,
    and below a third of the start's.  Both keep the bookkeeping exact."""
    kept = {}
    for absorbing in (False, True):
        r = weirsph.run(_wave(absorbing), out=tmp_path / str(absorbing), quiet=True)
        s = r.series
        t, ek = s["time"], s["E_kin"]
        start = ek[(t > 0.2) & (t <= 0.8)].mean()
        kept[absorbing] = ek[(t > 2.0) & (t <= 2.5)].mean() / start
        assert_bookkeeping_exact(s)
    assert kept[True] < 0.5 * kept[False]
    assert kept[True] < 1 / 3


def test_absorbing_needs_a_tailwater():
    with pytest.raises(weirsph.SceneError, match="only a tailwater outflow absorbs"):
        weirsph.load_scene("open_channel", resolution=10, **{"outflow.absorbing": True})


@pytest.mark.parametrize("name, over, message", [
    ("open_channel", {"outflow.hold_jump_at": 1.0}, "only a tailwater outflow holds a jump"),
    ("sluice_gate", {"outflow.depth": 0.05, "outflow.bed": 0.0, "outflow.hold_jump_at": 1.0},
     "inflow.depth' as a number"),
])
def test_holding_a_jump_needs_a_tailwater_and_a_set_inflow_depth(name, over, message):
    with pytest.raises(weirsph.SceneError, match=message):
        weirsph.load_scene(name, resolution=5, **over)


def test_a_held_jump_lies_between_the_buffers():
    with pytest.raises(weirsph.SceneError, match="between the inflow"):
        weirsph.load_scene("hydraulic_jump", resolution=3, **{"outflow.hold_jump_at": 2.7})


def test_without_a_hold_the_tailwater_keeps_its_level():
    """A tailwater that holds no jump samples no jump position and keeps the set depth exactly."""
    sim = Simulation(compile_scene(weirsph.load_scene("hydraulic_jump", resolution=3,
                                                      **{"outflow.hold_jump_at": None, "outflow.absorbing": False})))
    sim.sweep()
    _advance(sim, 20)
    tw = next(e for e in sim.effects if e.name == "tailwater_outflow")
    assert "jump_position" not in sim.sample(sim.last_dt)
    assert tw.depth(sim.t) == 0.2072


def _jump_store(x_j, dx, y1=0.04, y2=0.2072, x_end=2.6):
    """Water on a lattice: y1 deep up to x_j, y2 deep beyond (a step at the jump)."""
    from types import SimpleNamespace

    xs, zs = [], []
    for xc in np.arange(0.5 * dx, x_end, dx):
        d = y1 if xc < x_j else y2
        for zc in np.arange(0.5 * dx, d, dx):
            xs.append(xc), zs.append(zc)
    n = len(xs)
    return SimpleNamespace(x=np.array(xs), z=np.array(zs), kinds=np.full(n, FLUID, dtype=np.int32))


def test_the_hold_reads_the_jump_and_sets_the_level_by_its_law():
    """On a synthetic jump (a step from y1 to y2 at x_j = 1.3 m) the hold reads x_j within a
    spacing; held at X = 1.0 m, after k readings the offset is G (e + k dt e / T) exactly
    (e = x_j - X: the jump lies downstream, the level rises); with the jump far upstream the
    offset stops at 0.8 y_t - y_t and the integral no longer grows."""
    from weirsph.effects.tailwater import HOLD_INTERVAL, TailwaterOutflow

    scene = weirsph.load_scene("hydraulic_jump", resolution=3, **{"outflow.hold_jump_at": 1.0})
    compiled = compile_scene(scene)
    tw = TailwaterOutflow(compiled)
    dx = compiled.dx
    store = _jump_store(1.3, dx)
    tw._hold(store, 0.0)
    assert abs(tw.hold_position - 1.3) < dx
    e = tw.hold_position - 1.0
    for k in range(2, 6):
        tw._hold(store, (k - 1) * HOLD_INTERVAL)
        assert tw.hold_position == pytest.approx(1.0 + e, abs=1e-12)  # a still jump: the smoothing holds it
        assert tw.hold_offset == pytest.approx(0.025 * (e + k * HOLD_INTERVAL * e / 10.0), rel=1e-12)
    assert tw.depth(0.1) == pytest.approx(0.2072 + tw.hold_offset, rel=1e-15) and tw.hold_offset > 0
    far = _jump_store(0.2, dx)
    for k in range(6, 1500):
        tw._hold(far, (k - 1) * HOLD_INTERVAL)
    assert tw.hold_offset == pytest.approx(-0.2 * 0.2072, rel=1e-12)
    frozen = tw.hold_integral
    tw._hold(far, 1500 * HOLD_INTERVAL)
    assert tw.hold_integral == frozen


def _jump_for_hold():
    """The jump scene at y1/dx = 3 to 3 s with its tailwater fixed at Belanger's y2 (no hold)."""
    return weirsph.load_scene("hydraulic_jump", resolution=3, t_end=3.0, output_interval=0.5,
                              **{"outflow.hold_jump_at": None})


@pytest.fixture(scope="module")
def free_jump(tmp_path_factory):
    return weirsph.run(_jump_for_hold(), out=tmp_path_factory.mktemp("free_jump"), quiet=True)


@pytest.mark.slow
@pytest.mark.parametrize("target, sign", [(1.5, -1.0), (0.4, 1.0)])
def test_a_held_jump_is_pushed_towards_its_place(tmp_path, free_jump, target, sign):
    """The jump starts with its mid-depth near x = 1.07 m (y1/dx = 3).  Held at 1.5 m, downstream,
    the tailwater falls below Belanger's y2 and the jump moves downstream of where the fixed
    tailwater has it after 3 s (the level's change takes about 2 s to run up to the jump);
    held at 0.4 m the tailwater rises and the jump moves upstream of it (held at 0.7 m, where
    the free jump has drifted by 3 s, the level had come back to y2).  The level stays
    within 0.8 to 1.2 y2 and the bookkeeping is exact."""
    free = free_jump
    held = weirsph.run(_jump_for_hold().with_values(**{"outflow.hold_jump_at": target}), out=tmp_path / "held", quiet=True)
    s = held.series
    depth = s["outflow_depth"]
    assert np.all((depth >= 0.8 * 0.2072 - 1e-12) & (depth <= 1.2 * 0.2072 + 1e-12))
    assert sign * (depth[-1] - 0.2072) > 0.002
    from weirsph.analysis import estimators as E
    from weirsph.analysis.jump import jump_position

    def position(r):
        f = r.frame(len(r) - 1)
        xs = np.arange(0.0, 2.6, r.scene.dx)
        return jump_position(xs, E.free_surface_level(f.x, f.z, f.kind, xs, r.scene.dx), 0.5 * (0.04 + 0.2072))

    assert -sign * (position(held) - position(free)) > 0.02
    assert s["jump_position"][-1] == pytest.approx(position(held), abs=0.1)
    assert_bookkeeping_exact(s)
