"""The steady stop (weirsph.effects.steady_stop): an ordinary effect that watches the series
rows and asks the loop to stop."""

import math

import numpy as np
import pytest

import weirsph
from weirsph.compile import compile_scene
from weirsph.effects import SteadyStop


def stop(window=1.0, tolerance=0.01, after=0.5) -> SteadyStop:
    scene = weirsph.load_scene("sharp_crested_weir", resolution=20, steady_stop={
        "discharge": "q_up", "level": "h_up", "window": window, "tolerance": tolerance, "after": after})
    return SteadyStop(compile_scene(scene))


class _Sim:  # what observe reads of the simulation
    t = 0.0


def feed(effect, times, q, h) -> list[bool]:
    sim = _Sim()
    asked = []
    for t, qi, hi in zip(times, q, h):
        sim.t = float(t)
        effect.observe(sim, {"q_up": float(qi), "h_up": float(hi), "time": float(t)})
        asked.append(effect.stop_requested())
    return asked


def test_settled_series_asks_to_stop_once_after_the_window():
    e = stop()
    assert not e.stop_requested() and math.isnan(e.run_attributes()["steady_time"])
    t = np.arange(0.0, 3.0, 0.05)
    asked = feed(e, t, np.full(t.size, 0.2), np.full(t.size, 0.5))
    k = asked.index(True)
    # not before `after` + window, and as soon as a full window of rows has settled
    assert t[k] >= 0.5 + 1.0 - 1e-12 and t[k] < 1.6
    assert all(asked[k:]) and e.stopped_at == pytest.approx(t[k]) and e.run_attributes() == {"steady_time": e.stopped_at}


def test_drifting_or_missing_series_never_stops():
    t = np.arange(0.0, 4.0, 0.05)
    rising = stop()
    assert not any(feed(rising, t, 0.2 * (1 + 0.05 * t), np.full(t.size, 0.5)))  # 5 %/s > 1 %
    gap = stop()
    h = np.full(t.size, 0.5)
    h[::7] = np.nan  # a level lost now and then (no water at the gauge)
    assert not any(feed(gap, t, np.full(t.size, 0.2), h))


def test_state_round_trip_continues_the_same_way():
    t = np.arange(0.0, 3.0, 0.05)
    q, h = 0.2 + 1e-4 * np.sin(7 * t), np.full(t.size, 0.5)
    a, b = stop(), stop()
    feed(a, t[:20], q[:20], h[:20])
    b.load_state_dict(a.state_dict())
    assert feed(a, t[20:], q[20:], h[20:]) == feed(b, t[20:], q[20:], h[20:])
    assert a.stopped_at == b.stopped_at is not None
    with pytest.raises(ValueError, match="history of shape"):
        b.load_state_dict({"hist": np.zeros((2, 2)), "stopped_at": math.nan})
    with pytest.raises(ValueError, match="lacks stopped_at"):
        b.load_state_dict({"hist": np.zeros((0, 3))})
