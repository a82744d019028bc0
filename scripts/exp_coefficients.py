"""The coefficients of kernel.f90's gauss_exp: q(r) = (exp(r) - 1 - r)/r^2 on
|r| <= ln 2 / 2 as a polynomial of degree 9, fitted at Chebyshev nodes in 40 digits
(mpmath.chebyfit: within a small factor of the minimax polynomial), printed as the nearest
doubles with the fit's error in exp(r) = 1 + r + r^2 q(r).

    pip install mpmath && python scripts/exp_coefficients.py

Degree 9 is the shortest within 0.1 ulp of exp (1.3e-17); degree 8 is off by 8.8e-16, about
8 ulp. The Fortran evaluates the polynomial by Estrin's scheme, and tests/test_kernel.py
measures the whole function against exp in extended precision.
"""

import mpmath as mp

mp.mp.dps = 40
HALF_LN2 = mp.log(2) / 2


def q(r):
    if abs(r) < mp.mpf("1e-12"):
        return mp.mpf(1) / 2 + r / 6 + r * r / 24
    return (mp.exp(r) - 1 - r) / r**2


for degree in (8, 9):
    coefficients, error = mp.chebyfit(q, [-HALF_LN2, HALF_LN2], degree + 1, error=True)
    print(f"degree {degree}: error in exp(r) {mp.nstr(error * HALF_LN2**2, 3)}")
coefficients, _ = mp.chebyfit(q, [-HALF_LN2, HALF_LN2], 10, error=True)
for k, c in enumerate(reversed(coefficients)):
    print(f"q{k} = {float(c)!r}_dp")
