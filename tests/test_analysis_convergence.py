"""Grid convergence (weirsph.analysis.convergence): Celik et al.'s (2008) procedure for
Roache's GCI on synthetic ladders phi = phi0 + C h^p with known p and limit, with constant
and non-constant refinement ratios, noisy, oscillatory, divergent and converged ladders,
the order cap, more than three grids, Celik et al.'s worked example (their Table 1), and
the cost of halving the uncertainty."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from weirsph.analysis.convergence import GridConvergence, cost_to_halve, grid_convergence, table

#: representative spacings, finest first: constant ratio 2 and the study's N = 40, 30, 20
#: (h = 1/N: r21 = 4/3, r32 = 3/2)
CONSTANT = (0.01, 0.02, 0.04)
STUDY = (1 / 40, 1 / 30, 1 / 20)


def ladder(h, phi0, C, p):
    return [phi0 + C * x ** p for x in h]


@pytest.mark.parametrize("spacings", [CONSTANT, STUDY], ids=["constant-ratio", "N-20-30-40"])
@pytest.mark.parametrize("p, C", [(1.0, 0.8), (2.0, 0.8), (1.5, -3.0)])
def test_synthetic_ladder_recovers_order_and_limit(spacings, p, C):
    phi0 = 1.7
    g = grid_convergence(spacings, ladder(spacings, phi0, C, p))
    assert g.convergence == "monotone"
    assert g.order == pytest.approx(p, abs=1e-8)
    assert g.order_ok
    assert g.phi_ext == pytest.approx(phi0, abs=1e-10)
    assert g.r21 == pytest.approx(spacings[1] / spacings[0])
    assert g.r32 == pytest.approx(spacings[2] / spacings[1])


@pytest.mark.parametrize("spacings", [CONSTANT, STUDY], ids=["constant-ratio", "N-20-30-40"])
@pytest.mark.parametrize("p", [1.0, 2.0, 1.5])
def test_band_contains_the_limit_and_has_the_gci_half_width(spacings, p):
    phi0, C = 1.7, 0.8
    values = ladder(spacings, phi0, C, p)
    g = grid_convergence(spacings, values)
    phi1, phi2 = values[0], values[1]
    r21 = spacings[1] / spacings[0]
    u = 1.25 * abs(phi1 - phi2) / (r21 ** p - 1)
    assert g.safety_factor == 1.25
    assert g.band_order == pytest.approx(p, abs=1e-8)
    assert g.uncertainty == pytest.approx(u, rel=1e-8)
    assert (g.band_low, g.band_high) == pytest.approx((phi1 - u, phi1 + u), rel=1e-12)
    assert g.band_low < phi0 < g.band_high
    assert g.gci_fine == pytest.approx(u / abs(phi1), rel=1e-12)
    assert g.e_a21 == pytest.approx(abs((phi1 - phi2) / phi1), rel=1e-12)
    assert g.e_ext21 == pytest.approx(abs((phi0 - phi1) / phi0), rel=1e-6)
    # the exact error of the fine solution is u/Fs: the band is 25 % wider than the error
    assert abs(phi1 - phi0) == pytest.approx(u / 1.25, rel=1e-8)


@pytest.mark.parametrize("spacings", [CONSTANT, STUDY], ids=["constant-ratio", "N-20-30-40"])
def test_band_contains_the_limit_under_small_noise(spacings):
    """Noise of 0.5 % of |phi1 - phi2| on each value (seeded): the band still holds phi0 in
    every one of 200 draws (its margin over the exact error is Fs - 1 = 25 %)."""
    phi0, C, p = 1.7, 0.8, 2.0
    values = np.array(ladder(spacings, phi0, C, p))
    sigma = 0.005 * abs(values[0] - values[1])
    rng = np.random.default_rng(20240607)
    for _ in range(200):
        g = grid_convergence(spacings, values + rng.normal(0.0, sigma, 3))
        assert g.convergence == "monotone" and g.order_ok
        assert g.band_low <= phi0 <= g.band_high, (g.order, g.band)


def test_celik_2008_table_1_worked_example():
    """Celik et al. (2008) Table 1, first case: N = 18000, 8000, 4500 cells in 2-D, so
    h = (1/N)^(1/2); phi = 6.063, 5.972, 5.863.  Their printed r21 = 1.5, r32 = 1.333,
    p = 1.53, phi_ext21 = 6.1685, e_a21 = 1.5 %, e_ext21 = 1.7 %, GCI_fine21 = 2.2 %."""
    h = [(1 / n) ** 0.5 for n in (18000, 8000, 4500)]
    g = grid_convergence(h, [6.063, 5.972, 5.863])
    assert g.convergence == "monotone"
    assert round(g.r21, 3) == 1.5
    assert round(g.r32, 3) == 1.333
    assert round(g.order, 2) == 1.53
    assert round(g.phi_ext, 4) == 6.1685
    assert round(100 * g.e_a21, 1) == 1.5
    assert round(100 * g.e_ext21, 1) == 1.7
    assert round(100 * g.gci_fine, 1) == 2.2


def same(a: dict, b: dict) -> bool:
    """Equal dicts, NaN equal to NaN."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and isinstance(b[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a)


@pytest.mark.parametrize("grids", [3, 4])
def test_coarse_first_or_shuffled_gives_the_same_answer(grids):
    h = (1 / 60, 1 / 40, 1 / 30, 1 / 20)[:grids]
    values = ladder(h, 1.7, 0.8, 1.5)
    fine_first = grid_convergence(h, values).as_dict()
    assert same(grid_convergence(h[::-1], values[::-1]).as_dict(), fine_first)
    order = [1, 2, 0] + [3] * (grids > 3)
    assert same(grid_convergence([h[k] for k in order], [values[k] for k in order]).as_dict(), fine_first)
    assert grid_convergence(h[::-1], values[::-1]).spacings == h
    assert grid_convergence(h[::-1], values[::-1]).order == pytest.approx(1.5, abs=1e-8)


def test_unequal_ratios_that_defeat_the_plain_fixed_point_iteration():
    """r21 = 1.1, r32 = 3: Celik's iteration p <- [ln(eps32/eps21) + q(p)]/ln r21 alone,
    started next to the answer, runs away from it to p <= 0; the bracketed safeguard still
    finds p."""
    h = (1.0, 1.1, 3.3)
    values = ladder(h, 2.0, 1.0, 1.0)
    r21, r32 = h[1] / h[0], h[2] / h[1]
    e21, e32 = values[1] - values[0], values[2] - values[1]
    p, escaped = 1.0 + 1e-6, False
    for _ in range(40):
        p = (math.log(e32 / e21) + math.log((r21 ** p - 1) / (r32 ** p - 1))) / math.log(r21)
        if not p > 0:
            escaped = True
            break
    assert escaped  # the check is meaningful: the bare fixed point fails on this ladder
    g = grid_convergence(h, values)
    assert g.order == pytest.approx(1.0, abs=1e-8)
    assert g.phi_ext == pytest.approx(2.0, abs=1e-10)


def test_oscillatory_ladder_has_no_order_and_a_band_from_its_range():
    values = [1.0 + 0.01, 1.0 - 0.02, 1.0 + 0.04]  # oscillating about 1 with growing amplitude coarser
    g = grid_convergence(CONSTANT, values)
    assert g.convergence == "oscillatory"
    assert g.convergence_ratio < 0
    assert math.isnan(g.order) and not g.order_ok
    assert math.isnan(g.phi_ext) and math.isnan(g.band_order)
    assert g.safety_factor == 3.0
    assert g.uncertainty == pytest.approx(3.0 * 0.5 * (0.04 + 0.02))  # Fs (max - min)/2
    assert g.band_low <= 1.0 <= g.band_high
    # a damped oscillation phi0 + C (-1)^k h^p on the study's ladder: the band holds phi0
    h = np.array(STUDY)
    g = grid_convergence(h, 1.7 + 0.8 * np.array([1, -1, 1]) * h ** 2)
    assert g.convergence == "oscillatory" and not math.isfinite(g.order)
    assert g.band_low <= 1.7 <= g.band_high


def test_oscillatory_ladder_with_an_assumed_order_uses_the_two_grid_gci():
    values = [1.01, 0.98, 1.04]
    g = grid_convergence(CONSTANT, values, assumed_order=2.0)
    assert math.isnan(g.order) and g.band_order == 2.0 and g.safety_factor == 3.0
    assert g.uncertainty == pytest.approx(3.0 * 0.03 / (2.0 ** 2 - 1))
    assert grid_convergence(CONSTANT, values, assumed_order=2.0, formal_order=1.0).band_order == 1.0


def test_divergent_ladder_has_no_order_and_no_band_unless_an_order_is_assumed():
    values = [1.0, 1.1, 1.15]  # the fine pair differs more than the coarse pair
    g = grid_convergence(CONSTANT, values)
    assert g.convergence == "divergent"
    assert g.convergence_ratio == pytest.approx(2.0)
    assert math.isnan(g.order) and not g.order_ok and math.isnan(g.phi_ext)
    assert math.isnan(g.uncertainty) and math.isnan(g.band_low) and math.isnan(g.band_high)
    g = grid_convergence(CONSTANT, values, assumed_order=1.0)
    assert math.isnan(g.order)
    assert g.uncertainty == pytest.approx(3.0 * 0.1 / (2.0 - 1.0))
    # coarse pair equal, fine pair not: R infinite, divergent
    assert grid_convergence(CONSTANT, [1.0, 1.1, 1.1]).convergence == "divergent"


def test_converged_ladder_has_zero_uncertainty():
    g = grid_convergence(STUDY, [2.5, 2.5, 2.5])
    assert g.convergence == "converged"
    assert g.uncertainty == 0.0 and g.gci_fine == 0.0 and g.e_a21 == 0.0
    assert (g.band_low, g.band_high) == (2.5, 2.5)
    assert g.phi_ext == 2.5
    assert math.isnan(g.order) and not g.order_ok


def test_order_above_the_formal_one_is_capped_in_the_band():
    phi0, C, p = 1.7, 0.8, 2.5
    values = ladder(CONSTANT, phi0, C, p)
    g = grid_convergence(CONSTANT, values, formal_order=2.0)
    assert g.order == pytest.approx(2.5, abs=1e-8) and g.order_ok
    assert g.band_order == 2.0 and g.safety_factor == 1.25
    assert g.uncertainty == pytest.approx(1.25 * abs(values[0] - values[1]) / (2.0 ** 2 - 1))
    assert g.phi_ext == pytest.approx(phi0, abs=1e-10)  # extrapolation keeps the observed order
    assert g.band_low < phi0 < g.band_high
    # a formal order above the observed one changes nothing
    assert grid_convergence(CONSTANT, values, formal_order=4.0).uncertainty == pytest.approx(
        grid_convergence(CONSTANT, values).uncertainty)


@pytest.mark.parametrize("p, used", [(12.0, 10.0), (0.3, 0.5)])
def test_order_outside_the_credible_range_is_flagged_and_clipped(p, used):
    h = (1.0, 1.2, 1.44)
    values = ladder(h, 1.0, 1e-3, p)
    g = grid_convergence(h, values)
    assert g.order == pytest.approx(p, abs=1e-8)
    assert not g.order_ok
    assert g.band_order == used and g.safety_factor == 3.0
    assert g.uncertainty == pytest.approx(3.0 * abs(values[0] - values[1]) / (1.2 ** used - 1))
    assert grid_convergence(h, values, formal_order=2.0).band_order == min(max(0.5, p), 2.0)
    assert grid_convergence(h, values, safety_factor=1.5).safety_factor == 1.5


def test_monotone_ladder_with_a_non_positive_order_is_flagged():
    """N = 20, 30, 40 (r21 = 4/3 < r32 = 3/2): 0 < R < 1 but R >= ln r21/ln r32 = 0.71 means
    the differences shrink slower than any positive order allows: p <= 0 is reported as
    found, flagged, and no extrapolated value is given."""
    eps32 = -0.01
    values = [1.0, 1.0 + 0.9 * eps32, 1.0 + 0.9 * eps32 + eps32]  # eps21 = 0.9 eps32
    g = grid_convergence(STUDY, values)
    assert g.convergence == "monotone" and g.convergence_ratio == pytest.approx(0.9)
    assert g.order < 0 and not g.order_ok
    assert math.isnan(g.phi_ext)
    assert g.band_order == 0.5 and g.safety_factor == 3.0
    assert g.uncertainty == pytest.approx(3.0 * 0.009 / ((4 / 3) ** 0.5 - 1))


def test_more_than_three_grids_use_the_finest_three_and_fit_all():
    h = 1 / np.array([20.0, 30.0, 40.0, 60.0, 80.0])
    values = ladder(h, 1.7, 0.8, 1.5)
    g = grid_convergence(h, values)
    three = grid_convergence(h[-3:], values[-3:])
    assert g.n_grids == 5 and g.spacings[0] == pytest.approx(1 / 80)
    for key in ("order", "phi_ext", "uncertainty", "band_low", "band_high", "gci_fine"):
        assert getattr(g, key) == getattr(three, key)
    assert g.fit_order == pytest.approx(1.5, abs=1e-6)
    assert g.fit_phi0 == pytest.approx(1.7, abs=1e-9)
    assert g.fit_coefficient == pytest.approx(0.8, rel=1e-5)
    assert g.fit_sigma < 1e-10
    assert math.isnan(three.fit_order)
    # a fourth grid off the power law: the fit's residual shows it
    bent = list(values)
    bent[0] += 1e-3
    assert grid_convergence(h, bent).fit_sigma > 1e-5


@pytest.mark.parametrize("spacings, values, match", [
    ((0.01, 0.02), (1.0, 1.1), "at least three grids"),
    ((0.01, 0.02, 0.04), (1.0, 1.1), "3 spacings but 2 values"),
    ((0.01, 0.02, 0.02), (1.0, 1.1, 1.2), "distinct"),
    ((0.0, 0.02, 0.04), (1.0, 1.1, 1.2), "positive"),
    ((0.01, 0.02, 0.04), (1.0, math.nan, 1.2), "finite"),
])
def test_bad_ladders_raise_value_error_naming_the_problem(spacings, values, match):
    with pytest.raises(ValueError, match=match):
        grid_convergence(spacings, values)


def test_cost_to_halve_recovers_the_cost_exponent_and_factor():
    N = np.array([20.0, 30.0, 40.0, 60.0])
    cost = 2e-4 * N ** 3
    out = cost_to_halve(1 / N, cost, order=2.0)
    assert out["cost_exponent"] == pytest.approx(3.0, abs=1e-10)
    assert out["fit_r2"] == pytest.approx(1.0)
    assert out["cost_factor"] == pytest.approx(2 ** 1.5, rel=1e-10)
    assert out["spacing_factor"] == pytest.approx(2 ** -0.5)
    assert out["resolution_factor"] == pytest.approx(2 ** 0.5)
    assert out["finest_seconds"] == pytest.approx(2e-4 * 60 ** 3)
    assert out["spacing"] == pytest.approx(1 / (60 * 2 ** 0.5))
    assert out["seconds"] == pytest.approx(2e-4 * (60 * 2 ** 0.5) ** 3, rel=1e-9)
    assert out["seconds_from_measured"] == pytest.approx(2e-4 * 60 ** 3 * 2 ** 1.5)
    assert all(isinstance(v, float) for v in out.values())
    for p in (math.nan, -1.0, 0.0):
        out = cost_to_halve(1 / N, cost, order=p)
        assert out["cost_exponent"] == pytest.approx(3.0)
        assert math.isnan(out["cost_factor"]) and math.isnan(out["seconds"])
    with pytest.raises(ValueError, match="two distinct spacings"):
        cost_to_halve([0.1, 0.1], [1.0, 2.0], 2.0)
    with pytest.raises(ValueError, match="positive"):
        cost_to_halve([0.1, 0.2], [1.0, 0.0], 2.0)


def test_as_dict_and_table_are_plain():
    g = grid_convergence(STUDY, ladder(STUDY, 1.7, 0.8, 2.0))
    d = g.as_dict()
    assert all(type(v) in (float, int, str, bool) for v in d.values())
    assert d["convergence"] == "monotone" and d["order_ok"] is True and d["n_grids"] == 3
    json.loads(json.dumps(d))
    rows = table(g, cost_to_halve(STUDY, [1.0, 0.5, 0.2], g.order), unit="m")
    assert all(isinstance(a, str) and isinstance(b, str) for a, b in rows)
    assert dict(rows)["convergence"] == "monotone"
    assert isinstance(g, GridConvergence)
