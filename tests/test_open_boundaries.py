"""Open boundaries together (METHOD §5-7): a channel between an inflow and an outflow
buffer, the bookkeeping, the scene checks of open boundaries, and the coarse weir and
draining-tank cases against the imposed q and the Gamma solution.  Each effect on its own:
tests/test_effects_*.py."""

import math

import numpy as np
import pytest

import weirsph
from weirsph.hydraulics import draining_tank_head


def _bookkeeping_exact(series):
    lhs = series["n_injected"] - series["n_deleted"]
    rhs = series["n_present"] - series["n_present"][0]
    np.testing.assert_array_equal(lhs, rhs)


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    scene = weirsph.load_scene("open_channel", resolution=10, t_end=1.5)
    return weirsph.run(scene, out=tmp_path_factory.mktemp("channel"), quiet=True)


def test_inflow_buffer_count_constant(channel):
    """A steady inflow keeps the buffer's particle count constant (METHOD §5)."""
    n = channel.series["inflow_buffer_count"]
    assert n[0] == 4 * 10  # 4 columns x 10 rows at H/dx = 10
    assert np.all(n == n[0])
    assert channel.series["n_injected"][-1] > 100  # particles really were recycled


def test_channel_carries_the_imposed_discharge(channel):
    """U H = 0.1 m^2/s through mid-channel within 2 %, depth 0.2 m within 2 %."""
    t = channel.series["time"]
    late = t > 0.5
    q = channel.series["q_mid"][late].mean()
    assert abs(q / 0.1 - 1) < 0.02, q
    h = channel.series["h_mid"][late]
    assert np.abs(h / 0.2 - 1).max() < 0.02


def test_outflow_sends_no_wave_upstream(channel):
    """Fluid leaves through the outflow without a pressure wave running back: the level
    near the inflow stays within dx/4 of the initial depth (a reflected drawdown or
    pile-up of a fraction F = U/sqrt(gH) = 0.36 of the depth would be ~0.07 m)."""
    h = channel.series["h_up"]
    assert np.abs(h - 0.2).max() < 0.25 * 0.02


def test_bookkeeping_is_exact(channel):
    _bookkeeping_exact(channel.series)
    assert channel.series["n_deleted"][-1] > 100


def test_outflow_threshold_inside_fluid_is_refused():
    with pytest.raises(weirsph.SceneError, match="outflow threshold lies inside the fluid"):
        weirsph.load_scene("open_channel", **{"outflow.x": 1.0})


def test_inflow_deeper_than_domain_is_refused():
    with pytest.raises(weirsph.SceneError, match="deeper than the domain"):
        weirsph.load_scene("open_channel", **{"inflow.depth": 0.8})


def test_coarse_weir_reaches_steady_discharge(tmp_path):
    """The sharp-crested weir at H/dx = 20 from the Rehbock start reaches the steady-state
    stop with the discharge over the weir within 3 % of the imposed q = 0.203 m^2/s, and the
    water leaving downstream balances it within 3 %.

    The stop may not fire before 3 s (``after``): until then the downstream pool is still
    filling, which the exact bookkeeping shows (over 2 to 3 s, 0.19 m^2/s deleted against
    0.20 to 0.21 injected, q_out 4 to 6 % below q_up); from 3 s on, q_out and the deletion
    rate stay within 2 % of q_up."""
    scene = weirsph.load_scene("sharp_crested_weir", resolution=20, t_end=5.5, **{"steady_stop.after": 3.0})
    r = weirsph.run(scene, out=tmp_path, quiet=True)
    assert r.status == "complete"
    import h5py

    with h5py.File(r.path) as f:
        t_steady = float(f.attrs["steady_time"])
    assert math.isfinite(t_steady) and 3.0 < t_steady < 5.5
    t = r.series["time"]
    steady = (t > t_steady - 1.0) & (t <= t_steady)  # the steady window
    q = r.series["q_up"][steady].mean()  # approach flow = the discharge over the weir
    assert abs(q / 0.203 - 1) < 0.03, q
    # downstream, the supercritical jet is only 2-3 particles thick at this resolution
    q_out = r.series["q_out"][steady].mean()
    assert abs(q_out / q - 1) < 0.03, (q, q_out)
    _bookkeeping_exact(r.series)


def test_coarse_draining_tank_follows_gamma(tmp_path):
    """h(t) of the tank draining over the weir stays within 20 % of delta = 0.1 m of the
    Gamma solution (METHOD §7.2) after the start-up transient."""
    scene = weirsph.load_scene("draining_tank", resolution=20, t_end=4.0)
    r = weirsph.run(scene, out=tmp_path, quiet=True)
    t = r.series["time"]
    h = r.series["level"] - 0.4
    ha = draining_tank_head(t, 1.0, 0.4, 0.1)
    sel = t > 0.5
    assert np.abs(h[sel] - ha[sel]).max() < 0.02
    # the head keeps falling towards zero
    assert h[-50:].mean() < 0.35 * 0.1
    _bookkeeping_exact(r.series)


def test_rehbock_start_sets_the_inflow_depth():
    """METHOD §6: the reservoir depth w + h0 is also the inflow depth."""
    from weirsph.hydraulics import rehbock_head

    scene = weirsph.load_scene("sharp_crested_weir", resolution=20, **{"inflow.discharge": 0.1})
    h0 = rehbock_head(0.1, 0.3)
    assert abs(scene["inflow"]["depth"] - (0.3 + h0)) < 1e-12
    assert abs(scene["fluid"][0]["z"][1] - (0.3 + h0)) < 1e-12
    assert abs(scene["fluid"][0]["velocity"][0] - 0.1 / (0.3 + h0)) < 1e-12


@pytest.mark.parametrize("name", ["dt", "E_pot", "nappe_upper", "a/b"])
def test_probe_names_may_not_clash_with_series(name):
    probes = [{"name": "nappe", "type": "nappe"}, {"name": name, "type": "gauge", "x": 1.0}]
    with pytest.raises(weirsph.SceneError, match="probe\\[[01]\\]: name"):
        weirsph.load_scene("sharp_crested_weir", resolution=20, probe=probes, steady_stop=None)
