"""Grid convergence of a measured value over a ladder of resolutions: Roache's grid
convergence index (GCI) as in ASME V&V 20-2009 and Celik et al. (2008), and the cost of
halving its uncertainty.

References
----------
* ASME V&V 20-2009, *Standard for Verification and Validation in Computational Fluid
  Dynamics and Heat Transfer*, §2.4 (the GCI, the numerical uncertainty u_num).
* I. B. Celik, U. Ghia, P. J. Roache, C. J. Freitas, H. Coleman, P. E. Raad (2008),
  "Procedure for estimation and reporting of uncertainty due to discretization in CFD
  applications", J. Fluids Eng. 130, 078001 (the five steps used here, eqs. 1-10).
* P. J. Roache (1998), *Verification and Validation in Computational Science and
  Engineering*, Hermosa (the safety factors Fs = 1.25 and 3; limiting the order).
* W. L. Oberkampf, C. J. Roy (2010), *Verification and Validation in Scientific
  Computing*, Cambridge UP, ch. 8 (the order used in the GCI when the observed order is
  not trusted: min(max(0.5, p), p_formal) with Fs = 3).
* F. Stern, R. V. Wilson, H. W. Coleman, E. G. Paterson (2001), "Comprehensive approach
  to verification and validation of CFD simulations - Part 1", J. Fluids Eng. 123, 793
  (the convergence ratio R and half the range of an oscillation as its error bound).
* L. Eca, M. Hoekstra (2014), "A procedure for the estimation of the numerical
  uncertainty of CFD calculations based on grid refinement studies", J. Comput. Phys.
  262, 104 (the least-squares fit phi = phi0 + C h^p over more than three grids).

Equations (three grids, h1 < h2 < h3 the representative spacings, finest first)
-------------------------------------------------------------------------------
r21 = h2/h1, r32 = h3/h2 (they need not be equal), eps21 = phi2 - phi1,
eps32 = phi3 - phi2, R = eps21/eps32 (the convergence ratio).

Convergence (Stern et al.; Celik et al. §"Step 3"): monotone for 0 < R < 1, oscillatory
for R <= 0 (R = 0, the two finest equal and the coarsest not, is counted with it),
divergent for R >= 1 (and for eps32 = 0 != eps21); converged when eps21 = eps32 = 0 to
round-off.

Observed order p (monotone only), Celik eqs. 3a-3c with s = sign(eps32/eps21) = +1::

    p = [ln(eps32/eps21) + q(p)] / ln r21,   q(p) = ln[(r21^p - s)/(r32^p - s)]

which is the exact relation eps32/eps21 = r21^p (r32^p - 1)/(r21^p - 1) of the model
phi = phi0 + C h^p.  Its residual is strictly increasing in p, so the root is unique; it
is found by the fixed-point iteration above (one step when r21 = r32, q = 0) inside a
bracket that each evaluation narrows, with a bisection step whenever the iterate leaves
the bracket or fails to halve the residual.  Celik's outer absolute value is not used:
a monotone ladder with r21 < r32 and ln r21/ln r32 <= R < 1 has p <= 0, which is reported
as found (and flagged), not folded to a positive value.

Extrapolated value, relative errors and the fine-grid GCI (Celik eqs. 4-7)::

    phi_ext21 = (r21^p phi1 - phi2)/(r21^p - 1)
    e_a21     = |(phi1 - phi2)/phi1|
    e_ext21   = |(phi_ext21 - phi1)/phi_ext21|
    GCI_fine21 = Fs e_a21/(r21^p - 1)

and the absolute uncertainty in the value's units (V&V 20's u_num at the GCI's 95 %
coverage, no further division)::

    u = Fs |phi1 - phi2|/(r21^p - 1) = GCI_fine21 |phi1|,   band [phi1 - u, phi1 + u].

The band is centred on the fine-grid solution phi1, as in V&V 20 (the GCI is an
uncertainty of the fine solution, not of phi_ext, which is only reported).

Which order and which Fs the band uses (``band_order``, ``safety_factor``)
--------------------------------------------------------------------------
* monotone, 0.5 <= p <= 10 (``order_ok``): Fs = 1.25 (Roache, three or more grids) and
  p_band = p, or min(p, formal_order) when ``formal_order`` is given (Roache: an observed
  order above the formal one is not credited);
* monotone, p outside [0.5, 10] (``order_ok`` False): Fs = 3 and
  p_band = min(max(0.5, p), cap), cap = formal_order or 10 (Oberkampf & Roy's rule; 10,
  the upper end of the credible range, when no formal order is known);
* oscillatory or divergent: no observed order (``order`` NaN, ``phi_ext`` NaN).  With
  ``assumed_order`` p_a the band is Roache's two-grid GCI on the two finest grids with
  Fs = 3: u = 3 |phi1 - phi2|/(r21^p_a - 1) (p_a capped by formal_order if given).  Without
  it an oscillatory ladder gets u = Fs (max - min)/2 over the three finest values with
  Fs = 3 (half the oscillation's range, Stern et al.'s bound on the error of an
  oscillating solution, times Roache's factor for an estimate without an observed order;
  since |phi1 - phi| <= max - min for any phi inside the oscillation, the band contains
  the whole range of the three values), and a divergent ladder gets no band (u NaN: the
  finest solution still moves more than the coarser ones did, and no estimate is
  defensible);
* converged: u = 0, band [phi1, phi1], phi_ext = phi1.

A ``safety_factor`` given by the caller replaces Fs in every case.

More than three grids: the GCI uses the three finest; a least-squares fit
phi = phi0 + C h^p over all of them (Eca & Hoekstra; p in [0.01, 16], phi0 and C linear
for each p) is reported beside it for the record (``fit_*``; NaN for three grids).

Cost of halving the uncertainty (:func:`cost_to_halve`): with cost = A h^-s (s near 3 for
explicit 2-D SPH: N^2 particles times N steps) and u proportional to h^p, the run whose
uncertainty is half the finest's has spacing h1 2^(-1/p) and costs 2^(s/p) times as much.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["GridConvergence", "grid_convergence", "cost_to_halve", "table",
           "FS_THREE_GRIDS", "FS_UNVERIFIED", "ORDER_RANGE"]

#: Roache's safety factor for a GCI from three or more grids with a credible observed order
FS_THREE_GRIDS = 1.25
#: Roache's safety factor where the order is assumed or not credible
FS_UNVERIFIED = 3.0
#: the credible range of the observed order; outside it ``order_ok`` is False
ORDER_RANGE = (0.5, 10.0)
#: range of p over which the least-squares fit of more than three grids searches
_FIT_ORDERS = (0.01, 16.0)


@dataclass(frozen=True)
class GridConvergence:
    """The grid convergence of one value over a ladder of spacings (finest first).

    Attributes
    ----------
    spacings, values : tuple of float
        The representative spacings h, sorted finest first, and their values phi.
    r21, r32 : float
        Refinement ratios h2/h1 and h3/h2 of the three finest grids.
    eps21, eps32 : float
        phi2 - phi1 and phi3 - phi2.
    convergence_ratio : float
        R = eps21/eps32 (NaN when both are zero; +-inf when eps32 = 0).
    convergence : str
        'monotone', 'oscillatory', 'divergent' or 'converged'.
    order : float
        The observed order p (monotone only; NaN otherwise).
    order_ok : bool
        p is finite and in :data:`ORDER_RANGE`.
    band_order : float
        The order used in the GCI and the band (see the module docstring); NaN where the
        band does not come from an order.
    safety_factor : float
        The Fs used.
    phi_ext : float
        phi_ext21, the Richardson-extrapolated value with the observed order (monotone with
        p > 0, or converged; NaN otherwise).
    e_a21, e_ext21 : float
        Approximate and extrapolated relative errors (fractions, not percent).
    gci_fine : float
        GCI_fine21 = u/|phi1| (a fraction).
    uncertainty : float
        u, the half-width of the band in the value's units (NaN where none is defensible).
    band_low, band_high : float
        phi1 - u and phi1 + u: the band is centred on the fine solution phi1 (V&V 20).
    rule : str
        Which rule gave the band, in words.
    formal_order, assumed_order : float
        The caller's formal and assumed orders (NaN when not given).
    fit_order, fit_phi0, fit_coefficient, fit_sigma : float
        Least-squares fit phi = phi0 + C h^p over all grids and the standard deviation of
        its residuals sqrt(S/(n - 3)) (more than three grids; NaN otherwise).
    """

    spacings: tuple
    values: tuple
    r21: float
    r32: float
    eps21: float
    eps32: float
    convergence_ratio: float
    convergence: str
    order: float
    order_ok: bool
    band_order: float
    safety_factor: float
    phi_ext: float
    e_a21: float
    e_ext21: float
    gci_fine: float
    uncertainty: float
    band_low: float
    band_high: float
    rule: str
    formal_order: float = math.nan
    assumed_order: float = math.nan
    fit_order: float = math.nan
    fit_phi0: float = math.nan
    fit_coefficient: float = math.nan
    fit_sigma: float = math.nan

    @property
    def n_grids(self) -> int:
        """Number of grids of the ladder."""
        return len(self.spacings)

    @property
    def phi1(self) -> float:
        """The fine-grid value, centre of the band."""
        return self.values[0]

    @property
    def band(self) -> tuple[float, float]:
        """(band_low, band_high)."""
        return (self.band_low, self.band_high)

    def as_dict(self) -> dict:
        """Plain floats, ints, bools and strings for JSON or CSV (spacings and values as
        space-separated strings ``h`` and ``phi``; NaN stays a float NaN)."""
        out = {}
        for key, value in asdict(self).items():
            if key in ("spacings", "values"):
                continue
            if isinstance(value, (bool, np.bool_)):
                out[key] = bool(value)
            elif isinstance(value, str):
                out[key] = value
            else:
                out[key] = float(value)
        out["n_grids"] = self.n_grids
        out["h"] = " ".join(repr(float(h)) for h in self.spacings)
        out["phi"] = " ".join(repr(float(v)) for v in self.values)
        return out


def _log_expm1_over_x(x: float) -> float:
    """ln[(e^x - 1)/x], continuous through x = 0 and without overflow for large |x|."""
    if abs(x) < 1e-8:
        return 0.5 * x
    if x > 0:
        return x + math.log(-math.expm1(-x)) - math.log(x)
    return math.log(-math.expm1(x)) - math.log(-x)


def _q(p: float, ln21: float, ln32: float) -> float:
    """Celik's q(p) = ln[(r21^p - 1)/(r32^p - 1)] for s = +1, continuous through p = 0."""
    return math.log(ln21 / ln32) + _log_expm1_over_x(p * ln21) - _log_expm1_over_x(p * ln32)


def _observed_order(ln21: float, ln32: float, log_ratio: float) -> float:
    """Root of f(p) = p ln r21 - q(p) - ln(eps32/eps21) (strictly increasing in p).

    Fixed-point iteration p <- [ln(eps32/eps21) + q(p)]/ln r21 inside a bracket narrowed
    by every evaluation, with bisection when the iterate leaves the bracket or does not
    halve the residual.  Returns +-inf when the root lies beyond |p| = 1e6.
    """
    def f(p):
        return p * ln21 - _q(p, ln21, ln32) - log_ratio

    lo, hi = -64.0, 64.0
    while f(hi) < 0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            return math.inf
    while f(lo) > 0:
        lo, hi = 2.0 * lo, lo
        if lo < -1e6:
            return -math.inf
    eps = 4 * np.finfo(float).eps
    p = min(max(log_ratio / ln21, lo), hi)  # the constant-ratio order: exact when q = 0
    fp = f(p)
    for _ in range(400):
        if fp == 0.0:
            return p
        lo, hi = (p, hi) if fp < 0 else (lo, p)
        candidate = (log_ratio + _q(p, ln21, ln32)) / ln21  # Celik's fixed-point step
        if not lo < candidate < hi:
            candidate = 0.5 * (lo + hi)
        fc = f(candidate)
        if fc == 0.0:
            return candidate
        if abs(fc) > 0.5 * abs(fp):  # too slow: narrow the bracket and bisect
            lo, hi = (candidate, hi) if fc < 0 else (lo, candidate)
            candidate = 0.5 * (lo + hi)
            fc = f(candidate)
        step = abs(candidate - p)
        p, fp = candidate, fc
        if step <= eps * max(1.0, abs(p)) or hi - lo <= eps * max(1.0, abs(p)):
            return p
    return p


def _relative(x: float, ref: float) -> float:
    if ref == 0.0:
        return 0.0 if x == 0.0 else math.inf
    return abs(x / ref)


def _least_squares_fit(h: np.ndarray, phi: np.ndarray) -> tuple[float, float, float, float]:
    """phi = phi0 + C h^p by least squares over p in _FIT_ORDERS (phi0, C linear for each p):
    a log-spaced scan of p, then golden-section refinement around the best point."""
    x = h / h[0]  # scaled so that the finest is 1: keeps x^p in range

    def solve(p):
        design = np.column_stack([np.ones_like(x), x ** p])
        coef, *_ = np.linalg.lstsq(design, phi, rcond=None)
        res = phi - design @ coef
        return float(res @ res), coef

    grid = np.geomspace(*_FIT_ORDERS, 241)
    sums = np.array([solve(p)[0] for p in grid])
    k = int(np.argmin(sums))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    sc, sd = solve(c)[0], solve(d)[0]
    for _ in range(200):
        if b - a <= 1e-13 * b:
            break
        if sc < sd:
            b, d, sd = d, c, sc
            c = b - g * (b - a)
            sc = solve(c)[0]
        else:
            a, c, sc = c, d, sd
            d = a + g * (b - a)
            sd = solve(d)[0]
    p = 0.5 * (a + b)
    s, coef = solve(p)
    sigma = math.sqrt(s / (h.size - 3)) if h.size > 3 else math.nan
    return p, float(coef[0]), float(coef[1]) / h[0] ** p, sigma


def _checked_positive(value, name: str) -> float:
    if value is None:
        return math.nan
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def grid_convergence(spacings, values, safety_factor: float | None = None, *,
                     formal_order: float | None = None,
                     assumed_order: float | None = None) -> GridConvergence:
    """Roache's GCI by Celik et al.'s procedure for a ladder of three or more grids.

    Parameters
    ----------
    spacings : sequence of float
        Representative spacings h of the grids (any order, positive and distinct).  For
        SPH at N particles across a length, h = 1/N (any common factor cancels); for a
        mesh of N cells in d dimensions, h = (1/N)^(1/d).
    values : sequence of float
        The measured value phi on each grid, in the order of ``spacings``.
    safety_factor : float, optional
        Fs; by default 1.25 where the observed order is credible and 3 otherwise (module
        docstring).  A value given here is used in every case.
    formal_order : float, optional
        The scheme's formal order: caps the order used in the band (Roache), and the
        order of a non-credible observed order (Oberkampf & Roy).
    assumed_order : float, optional
        An order to assume where none is observed (oscillatory or divergent ladders):
        the band is then the two-grid GCI with Fs = 3.

    Returns
    -------
    GridConvergence
        See its attributes.  The band [phi1 - u, phi1 + u] is centred on the fine
        solution phi1, as in V&V 20; ``phi_ext`` is reported beside it.

    Raises
    ------
    ValueError
        Fewer than three grids, lengths that differ, non-finite or non-positive or
        repeated spacings, non-finite values.
    """
    h = np.asarray(spacings, dtype=float).ravel()
    phi = np.asarray(values, dtype=float).ravel()
    if h.size != phi.size:
        raise ValueError(f"grid_convergence: {h.size} spacings but {phi.size} values")
    if h.size < 3:
        raise ValueError(f"grid_convergence needs at least three grids (spacings and values), got {h.size}")
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"grid_convergence: the spacings must be positive and finite, got {h.tolist()}")
    if not np.all(np.isfinite(phi)):
        raise ValueError(f"grid_convergence: the values must be finite, got {phi.tolist()}")
    order_idx = np.argsort(h, kind="stable")
    h, phi = h[order_idx], phi[order_idx]
    if np.any(np.diff(h) <= 0):
        raise ValueError(f"grid_convergence: the spacings must be distinct, got {h.tolist()}")
    fs_given = None if safety_factor is None else _checked_positive(safety_factor, "safety_factor")
    p_formal = _checked_positive(formal_order, "formal_order")
    p_assumed = _checked_positive(assumed_order, "assumed_order")

    h1, h2, h3 = (float(v) for v in h[:3])
    phi1, phi2, phi3 = (float(v) for v in phi[:3])
    r21, r32 = h2 / h1, h3 / h2
    ln21, ln32 = math.log(r21), math.log(r32)
    eps21, eps32 = phi2 - phi1, phi3 - phi2
    tol = 8 * np.finfo(float).eps * max(abs(phi1), abs(phi2), abs(phi3))
    if eps32 != 0.0:
        R = eps21 / eps32
    elif eps21 != 0.0:
        R = math.copysign(math.inf, eps21)
    else:
        R = math.nan

    order = math.nan
    phi_ext = math.nan
    band_order = math.nan
    if abs(eps21) <= tol and abs(eps32) <= tol:
        convergence = "converged"
        fs = FS_THREE_GRIDS if fs_given is None else fs_given
        u = 0.0
        phi_ext = phi1
        rule = "converged: the three finest values agree to round-off, u = 0"
    elif eps32 == 0.0 or R >= 1.0:
        convergence = "divergent"
    elif R <= 0.0:
        convergence = "oscillatory"
    else:
        convergence = "monotone"

    if convergence == "monotone":
        order = _observed_order(ln21, ln32, math.log(eps32 / eps21))
        if order > 0:
            phi_ext = phi1 - eps21 / math.expm1(order * ln21) if math.isfinite(order) else phi1
        order_ok = bool(math.isfinite(order) and ORDER_RANGE[0] <= order <= ORDER_RANGE[1])
        if order_ok:
            fs = FS_THREE_GRIDS if fs_given is None else fs_given
            band_order = order if math.isnan(p_formal) else min(order, p_formal)
            rule = (f"monotone, observed order {order:.4g}; GCI with Fs = {fs:g}"
                    + (f" and the order capped at the formal {p_formal:g}" if band_order < order else ""))
        else:
            fs = FS_UNVERIFIED if fs_given is None else fs_given
            cap = ORDER_RANGE[1] if math.isnan(p_formal) else p_formal
            band_order = min(max(ORDER_RANGE[0], order), cap)
            rule = (f"monotone, observed order {order:.4g} outside [{ORDER_RANGE[0]:g}, {ORDER_RANGE[1]:g}]; "
                    f"GCI with Fs = {fs:g} and p = min(max({ORDER_RANGE[0]:g}, p), {cap:g}) = {band_order:g}")
        u = fs * abs(eps21) / math.expm1(band_order * ln21)
    elif convergence in ("oscillatory", "divergent"):
        fs = FS_UNVERIFIED if fs_given is None else fs_given
        if not math.isnan(p_assumed):
            band_order = p_assumed if math.isnan(p_formal) else min(p_assumed, p_formal)
            u = fs * abs(eps21) / math.expm1(band_order * ln21)
            rule = (f"{convergence} (R = {R:.4g}): no observed order; two-grid GCI with the assumed "
                    f"order {band_order:g} and Fs = {fs:g}")
        elif convergence == "oscillatory":
            u = fs * 0.5 * (max(phi1, phi2, phi3) - min(phi1, phi2, phi3))
            rule = (f"oscillatory (R = {R:.4g}): no observed order; u = Fs (max - min)/2 of the three "
                    f"finest values with Fs = {fs:g}")
        else:
            u = math.nan
            rule = f"divergent (R = {R:.4g}): no observed order and no defensible uncertainty"
    if convergence != "monotone":
        order_ok = False

    e_a21 = _relative(eps21, phi1)
    e_ext21 = _relative(phi_ext - phi1, phi_ext) if math.isfinite(phi_ext) else math.nan
    gci_fine = _relative(u, phi1) if math.isfinite(u) else math.nan
    fit = _least_squares_fit(h, phi) if h.size > 3 else (math.nan,) * 4
    return GridConvergence(
        spacings=tuple(float(v) for v in h), values=tuple(float(v) for v in phi),
        r21=r21, r32=r32, eps21=eps21, eps32=eps32, convergence_ratio=float(R),
        convergence=convergence, order=float(order), order_ok=order_ok,
        band_order=float(band_order), safety_factor=float(fs), phi_ext=float(phi_ext),
        e_a21=float(e_a21), e_ext21=float(e_ext21), gci_fine=float(gci_fine),
        uncertainty=float(u), band_low=phi1 - u, band_high=phi1 + u, rule=rule,
        formal_order=p_formal, assumed_order=p_assumed,
        fit_order=fit[0], fit_phi0=fit[1], fit_coefficient=fit[2], fit_sigma=fit[3])


def cost_to_halve(spacings, cpu_seconds, order: float) -> dict:
    """Cost of the run whose uncertainty is half that of the finest run.

    Fits cost = A h^-s by least squares in log-log over the runs, and with u
    proportional to h^p (``order`` = p, e.g. :attr:`GridConvergence.order`) predicts the
    spacing h1 2^(-1/p) and cost factor 2^(s/p) of the run with half the uncertainty.

    Parameters
    ----------
    spacings : sequence of float
        Spacings h of the runs (any order; at least two distinct, positive).
    cpu_seconds : sequence of float
        Their costs (positive).
    order : float
        The order p with which the uncertainty falls; NaN, infinite or p <= 0 gives NaN
        predictions (the fit of s is still made).

    Returns
    -------
    dict
        ``cost_exponent`` s; ``cost_coefficient`` A (seconds at h = 1 in the spacings'
        units); ``fit_r2`` and ``fit_rms_log`` (R^2 and the RMS of the residuals of ln cost);
        ``order`` p; ``spacing_factor`` 2^(-1/p); ``resolution_factor`` 2^(1/p) (the factor
        on N); ``cost_factor`` 2^(s/p); ``finest_spacing`` h1 and ``finest_seconds`` its
        measured cost; ``spacing`` h1 2^(-1/p); ``seconds`` the fit's cost at h1 times
        the factor, A (h1 2^(-1/p))^-s; ``seconds_from_measured`` the measured finest cost
        times the factor.  All plain floats.

    Raises
    ------
    ValueError
        Lengths that differ, fewer than two distinct spacings, non-positive spacings or costs.
    """
    h = np.asarray(spacings, dtype=float).ravel()
    c = np.asarray(cpu_seconds, dtype=float).ravel()
    if h.size != c.size:
        raise ValueError(f"cost_to_halve: {h.size} spacings but {c.size} costs")
    if not (np.all(np.isfinite(h)) and np.all(h > 0) and np.all(np.isfinite(c)) and np.all(c > 0)):
        raise ValueError(f"cost_to_halve: spacings and costs must be positive and finite, "
                         f"got {h.tolist()} and {c.tolist()}")
    if np.unique(h).size < 2:
        raise ValueError(f"cost_to_halve needs at least two distinct spacings, got {h.tolist()}")
    x, y = np.log(h), np.log(c)
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (intercept + slope * x)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(residual @ residual) / ss_tot if ss_tot > 0 else math.nan
    s, A = -float(slope), math.exp(float(intercept))
    k = int(np.argmin(h))
    h1, c1 = float(h[k]), float(c[k])
    p = float(order) if order is not None else math.nan
    if math.isfinite(p) and p > 0:
        spacing_factor = 2.0 ** (-1.0 / p)
        cost_factor = 2.0 ** (s / p)
    else:
        spacing_factor = cost_factor = math.nan
    return {
        "cost_exponent": s, "cost_coefficient": A, "fit_r2": r2,
        "fit_rms_log": float(math.sqrt(float(residual @ residual) / h.size)),
        "order": p, "spacing_factor": spacing_factor, "resolution_factor": 1.0 / spacing_factor,
        "cost_factor": cost_factor, "finest_spacing": h1, "finest_seconds": c1,
        "spacing": h1 * spacing_factor, "seconds": A * h1 ** -s * cost_factor,
        "seconds_from_measured": c1 * cost_factor,
    }


def _fmt(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.6g}" if math.isfinite(value) else ("inf" if value == math.inf else
                                                         "-inf" if value == -math.inf else "")


def table(convergence: GridConvergence, cost: dict | None = None, unit: str = "") -> list[tuple[str, str]]:
    """(quantity, value) rows of plain strings for a Markdown or CSV table: the ladder,
    Celik's quantities (relative errors in percent), the band and, if given, the
    :func:`cost_to_halve` dict.  ``unit`` is appended to the values in the measured units."""
    g = convergence
    u = f" {unit}" if unit else ""
    rows = [
        ("grids", str(g.n_grids)),
        ("h (finest first)", " ".join(_fmt(v) for v in g.spacings)),
        ("phi (finest first)", " ".join(_fmt(v) for v in g.values) + u),
        ("r21, r32", f"{_fmt(g.r21)}, {_fmt(g.r32)}"),
        ("R = eps21/eps32", _fmt(g.convergence_ratio)),
        ("convergence", g.convergence),
        ("observed order p", _fmt(g.order)),
        ("order credible", _fmt(g.order_ok)),
        ("order in the band", _fmt(g.band_order)),
        ("Fs", _fmt(g.safety_factor)),
        ("phi_ext21", _fmt(g.phi_ext) + u),
        ("e_a21 [%]", _fmt(100 * g.e_a21)),
        ("e_ext21 [%]", _fmt(100 * g.e_ext21)),
        ("GCI_fine21 [%]", _fmt(100 * g.gci_fine)),
        ("u (band half-width)", _fmt(g.uncertainty) + u),
        ("band (centred on phi1)", f"[{_fmt(g.band_low)}, {_fmt(g.band_high)}]{u}"),
        ("rule", g.rule),
    ]
    if g.n_grids > 3:
        rows += [("least-squares p (all grids)", _fmt(g.fit_order)),
                 ("least-squares phi0", _fmt(g.fit_phi0) + u),
                 ("least-squares sigma", _fmt(g.fit_sigma) + u)]
    if cost is not None:
        rows += [("cost exponent s", _fmt(cost["cost_exponent"])),
                 ("cost fit R^2", _fmt(cost["fit_r2"])),
                 ("cost factor 2^(s/p) to halve u", _fmt(cost["cost_factor"])),
                 ("resolution factor 2^(1/p)", _fmt(cost["resolution_factor"])),
                 ("predicted seconds for half u", _fmt(cost["seconds"]))]
    return rows
