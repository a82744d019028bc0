"""Elementary functions that round the same on every machine.

NumPy dispatches its float64 ``exp``, ``log``, ``power``, ``sin``, ... to implementations chosen
by the CPU at run time (AVX-512 ones where the CPU has them, glibc's libm otherwise, and glibc
picks its own FMA variants by CPU), and these differ in the last bit; BLAS (``np.dot``, ``@``)
picks kernels by CPU that add in different orders.  A value that reaches the particle state
through one of them makes a run's bits depend on the machine.  Everything on that path uses
this module instead: each function is written with IEEE-754 ``+ - * /`` and ``sqrt``, exact
scalings (``ldexp``, ``frexp``, ``rint``) and fixed polynomials, each a separate NumPy ufunc
call (nothing fused into a multiply-add), so the result is the same bits on every x86-64 CPU
and at every NumPy dispatch level.  :func:`dot` and :func:`total` add with ``math.fsum``
(correctly rounded, so independent of the order and the machine).

Accuracy, against extended precision on 100,000 arguments each (``tests/test_portable.py``):
:func:`exp` and :func:`atan` within 1 ulp, :func:`log`, :func:`sin` and :func:`cos` within
1.5, :func:`power` (x from 1e-13 to 1e13, |y| <= 2) and :func:`atan2` within 2, :func:`tan` and
:func:`acos` within 3.
Trigonometric arguments are reduced by pi/2 in three parts (Cody & Waite), accurate for
``|x| < 2^20``; beyond that the result is still the same everywhere but loses accuracy.
:func:`hypot` is ``sqrt(x^2 + y^2)`` without rescaling (for lengths between 1e-150 and 1e150).

Every function takes a scalar or an array and returns a float for a scalar, an array otherwise.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np

__all__ = ["exp", "log", "power", "sin", "cos", "tan", "atan", "atan2", "acos", "hypot", "dot", "total",
           "PI"]


def _digits(value: Decimal, bits: int) -> tuple[float, float]:
    """``value`` as hi + lo: hi with at most ``bits`` significant bits, lo the rest rounded."""
    with localcontext() as ctx:
        ctx.prec = 60
        e = math.frexp(float(value))[1]
        scale = Decimal(2) ** (bits - e)
        hi = (value * scale).to_integral_value() / scale
        return float(hi), float(value - hi)


def _constants():
    with localcontext() as ctx:
        ctx.prec = 60
        ln2 = Decimal(2).ln()
        pi = 4 * (4 * _atan_decimal(Decimal(1) / 5) - _atan_decimal(Decimal(1) / 239))   # Machin
        return ln2, pi


def _atan_decimal(x: Decimal) -> Decimal:
    """atan x for |x| < 1 by its Taylor series, to 60 digits."""
    with localcontext() as ctx:
        ctx.prec = 60
        s, term, k, sign = Decimal(0), x, 1, 1
        while abs(term) > Decimal(10) ** -62:
            s += sign * term / k
            term *= x * x
            k += 2
            sign = -sign
        return s


_LN2, _PI = _constants()
#: ln 2 in two parts, the first with 42 bits so k ln2_hi is exact for |k| < 2^11 (Cody & Waite)
LN2_HI, LN2_LO = _digits(_LN2, 42)
INV_LN2 = float(1 / _LN2)
#: pi / 2 in three parts of 33 bits each and a rest, so k * part is exact for |k| < 2^20
_P1, _rest = _digits(_PI / 2, 33)
_P2, _rest = _digits(_PI / 2 - Decimal(_P1), 33)
_P3 = float(_PI / 2 - Decimal(_P1) - Decimal(_P2))
TWO_OVER_PI = float(2 / _PI)
PI = float(_PI)
PI_HI, PI_LO = float(_PI), float(_PI - Decimal(float(_PI)))
PI_2_HI, PI_2_LO = float(_PI / 2), float(_PI / 2 - Decimal(float(_PI / 2)))
SQRT_HALF = float(Decimal(0.5).sqrt())
#: atan(c) in two parts at the breakpoints c = 1/2, 1, 3/2 of the arc tangent's reduction
_ATAN_AT = []
for _c in (Decimal(1) / 2, Decimal(1), Decimal(3) / 2):
    with localcontext() as _ctx:
        _ctx.prec = 60
        _v = _PI / 4 if _c == 1 else _atan_decimal(_c) if _c < 1 else _PI / 2 - _atan_decimal(1 / _c)
        _ATAN_AT.append((float(_v), float(_v - Decimal(float(_v)))))

# Taylor coefficients, each the nearest double to the rational
_EXPM1 = [1.0 / math.factorial(k) for k in range(2, 14)]            # r^2/2! .. r^13/13!
_ATANH = [2.0 / (2 * k + 1) for k in range(1, 12)]                   # 2 z^k / (2k + 1), k = 1 .. 11
_SIN = [(-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9)]   # r^3 .. r^17
_COS = [(-1.0) ** k / math.factorial(2 * k) for k in range(1, 10)]      # r^2 .. r^18
_ATAN = [(-1.0) ** k / (2 * k + 1) for k in range(1, 23)]               # t^3 .. t^45


def _horner(z, coeffs):
    """sum_k coeffs[k] z^k for k = 0 .. len - 1, by Horner's rule."""
    acc = np.full_like(z, coeffs[-1])
    for c in reversed(coeffs[:-1]):
        acc = acc * z + c
    return acc


def _out(x, like):
    return float(x) if np.ndim(like) == 0 and not isinstance(like, np.ndarray) else x


def _arr(x):
    return np.array(x, dtype=np.float64, copy=True, ndmin=0)


def exp(x):
    """e^x."""
    a = _arr(x)
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(a)
        xc = np.where(finite, np.clip(a, -746.0, 710.0), 0.0)
        k = np.rint(xc * INV_LN2)
        r = (xc - k * LN2_HI) - k * LN2_LO          # |r| <= ln2 / 2 (plus rounding)
        p = r + r * r * _horner(r, _EXPM1)          # e^r - 1
        e = np.ldexp(1.0 + p, k.astype(np.int64))
        e = np.where(finite, e, np.where(a > 0, np.inf, np.where(a < 0, 0.0, a)))
    return _out(e, x)


def _log_parts(a):
    """log a = e ln2 + t for finite a > 0: (e, t) with e an integer as float, |t| <= ln2 / 2."""
    m, e = np.frexp(a)                  # a = m 2^e, 0.5 <= m < 1
    low = m < SQRT_HALF
    m = np.where(low, 2.0 * m, m)       # sqrt(1/2) <= m < sqrt(2)
    e = np.where(low, e - 1, e).astype(np.float64)
    f = m - 1.0                         # exact (Sterbenz)
    s = f / (2.0 + f)                   # log(1 + f) = 2 atanh(s)
    z = s * s
    R = z * _horner(z, _ATANH)          # 2 atanh(s) = 2 s + s R,  and 2 s = f - s f
    t = f - s * (f - R)
    return e, t


def _special_log(a, val):
    return np.where(a > 0, np.where(np.isinf(a), np.inf, val),
                    np.where(a == 0, -np.inf, np.nan))


def log(x):
    """Natural logarithm (NaN below zero, -inf at zero)."""
    a = _arr(x)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = np.isfinite(a) & (a > 0)
        e, t = _log_parts(np.where(ok, a, 1.0))
        val = e * LN2_HI + (t + e * LN2_LO)
        out = np.where(ok, val, _special_log(a, 0.0))
    return _out(out, x)


def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split(a):
    c = 134217729.0 * a                 # 2^27 + 1 (Veltkamp)
    hi = c - (c - a)
    return hi, a - hi


def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def power(x, y):
    """x^y for x >= 0 (a negative x only with an integer y)."""
    a, b = np.broadcast_arrays(_arr(x), _arr(y))
    a, b = a.astype(np.float64), b.astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        integer = np.isfinite(b) & (b == np.rint(b))
        odd = integer & (np.abs(np.fmod(b, 2.0)) == 1.0)
        mag = np.abs(a)
        ok = np.isfinite(mag) & (mag > 0) & np.isfinite(b) & (np.abs(b) < 2.0 ** 900)
        m = np.where(ok, mag, 1.0)
        bb = np.where(ok, b, 0.0)
        e, t = _log_parts(m)
        # y log x in double-double: e ln2_hi (exact) + t, then the product split exactly
        hi, lo = _two_sum(e * LN2_HI, t)
        lo = lo + e * LN2_LO
        ph, pl = _two_prod(bb, hi)
        pl = pl + bb * lo
        big = np.abs(ph) > 700.0
        r = np.asarray(exp(ph))
        r = np.where(big, np.asarray(exp(ph + pl)), r + r * pl)
        # the special cases of C99 pow, for x = 0, inf and y = 0, inf
        special = np.where(mag == 0, np.where(b > 0, 0.0, np.where(b == 0, 1.0, np.inf)),
                           np.where(np.isinf(mag), np.where(b > 0, np.inf, np.where(b == 0, 1.0, 0.0)),
                                    np.where(np.isinf(b), np.where((mag > 1) == (b > 0), np.inf,
                                                                   np.where(mag == 1, 1.0, 0.0)),
                                             np.where(b == 0, 1.0, np.nan))))
        out = np.where(ok, r, special)
        out = np.where(np.isnan(a) | np.isnan(b), np.where(b == 0, 1.0, np.nan), out)
        neg = a < 0
        out = np.where(neg & ~integer, np.nan, out)
        out = np.where(neg & odd, -out, out)
    return _out(out, x if np.ndim(x) >= np.ndim(y) else y)


def _reduce_half_pi(a):
    """a = k pi/2 + r with |r| <= pi/4 (about): (k mod 4 as int, r)."""
    k = np.rint(a * TWO_OVER_PI)
    r = ((a - k * _P1) - k * _P2) - k * _P3
    return np.mod(k, 4.0).astype(np.int64), r


def _sin_kernel(r):
    z = r * r
    return r + r * z * _horner(z, _SIN)


def _cos_kernel(r):
    z = r * r
    return 1.0 + z * _horner(z, _COS)


def _sin_cos(x):
    a = _arr(x)
    finite = np.isfinite(a)
    q, r = _reduce_half_pi(np.where(finite, a, 0.0))
    s, c = _sin_kernel(r), _cos_kernel(r)
    sin_v = np.choose(q, [s, c, -s, -c])
    cos_v = np.choose(q, [c, -s, -c, s])
    nan = np.full_like(a, np.nan)
    return np.where(finite, sin_v, nan), np.where(finite, cos_v, nan)


def sin(x):
    """Sine of x [rad]."""
    return _out(_sin_cos(x)[0], x)


def cos(x):
    """Cosine of x [rad]."""
    return _out(_sin_cos(x)[1], x)


def tan(x):
    """Tangent of x [rad]."""
    s, c = _sin_cos(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return _out(s / c, x)


def _atan_pos(t):
    """atan(t) for 0 <= t <= inf: atan c + atan((t - c)/(1 + c t)) about the nearest of
    c = 0, 1/2, 1, 3/2, inf (breakpoints 7/16, 11/16, 19/16, 39/16), so that the series runs
    on |u| <= 7/16, and the constant, in two parts, carries the result's leading bits."""
    with np.errstate(divide="ignore", invalid="ignore"):
        region = np.searchsorted(np.array([7 / 16, 11 / 16, 19 / 16, 39 / 16]), t, side="left")
        u = np.choose(region, [t, (2.0 * t - 1.0) / (2.0 + t), (t - 1.0) / (t + 1.0),
                               (t - 1.5) / (1.0 + 1.5 * t), -1.0 / np.where(t > 0, t, 1.0)])
    z = u * u
    a = u + u * z * _horner(z, _ATAN)
    hi = np.choose(region, [0.0] + [c[0] for c in _ATAN_AT] + [PI_2_HI])
    lo = np.choose(region, [0.0] + [c[1] for c in _ATAN_AT] + [PI_2_LO])
    return hi + (a + lo)


def atan(x):
    """Arc tangent [rad], in [-pi/2, pi/2]."""
    a = _arr(x)
    v = _atan_pos(np.abs(np.where(np.isnan(a), 0.0, a)))
    return _out(np.where(np.isnan(a), np.nan, np.copysign(v, a)), x)


def atan2(y, x):
    """Angle of the point (x, y) [rad], in [-pi, pi] (C99's atan2 for finite arguments)."""
    Y, X = np.broadcast_arrays(_arr(y), _arr(x))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(Y) / np.abs(X)
        ratio = np.where((Y == 0) & (X == 0), 0.0, ratio)
        a = _atan_pos(np.where(np.isnan(ratio), 0.0, ratio))
        a = np.where(X < 0, (PI_HI - a) + PI_LO, a)
        a = np.where((X == 0) & (Y == 0) & np.signbit(X), PI, a)
        out = np.copysign(a, Y)
        out = np.where(np.isnan(X) | np.isnan(Y), np.nan, out)
    return _out(out, y if np.ndim(y) >= np.ndim(x) else x)


def acos(x):
    """Arc cosine [rad] of -1 <= x <= 1, in [0, pi]: 2 atan(sqrt((1 - x) / (1 + x)))."""
    a = _arr(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 2.0 * np.asarray(atan2(np.sqrt(1.0 - a), np.sqrt(1.0 + a)))
        out = np.where(np.abs(a) <= 1.0, out, np.nan)
    return _out(out, x)


def hypot(x, y):
    """sqrt(x^2 + y^2), without rescaling."""
    X, Y = _arr(x), _arr(y)
    return _out(np.sqrt(X * X + Y * Y), x if np.ndim(x) >= np.ndim(y) else y)


def total(a) -> float:
    """The sum of an array's entries, correctly rounded (``math.fsum``)."""
    return math.fsum(np.ravel(np.asarray(a, dtype=np.float64)).tolist())


def dot(a, b) -> float:
    """sum_i a_i b_i with each product rounded once and the sum correctly rounded."""
    return total(np.multiply(a, b, dtype=np.float64))
