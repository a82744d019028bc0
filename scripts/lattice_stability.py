"""Why still water on the square lattice does not stay still: the lattice's stability under pressure.

Under a uniform pressure p the momentum equation (METHOD §2) moves each particle down the
gradient of its number-density sum E_i = sum_j W(r_ij / d) (d = dx):

    a_i = -(2 p / rho) (1/dx) grad_s E_i            (s = r/dx),

so a lattice at positive pressure is stable only where E is at a minimum against every
displacement.  For a plane-wave displacement u_j = xi exp(i q . r_j) of a Bravais lattice the
curvature is the matrix D(q) = sum_j (1 - cos q . r_j) Hess W(r_j); a negative eigenvalue
lambda gives a mode growing at gamma = sqrt(2 (p/rho) |lambda|) / dx.  The rows of a square
lattice slide (D < 0); a hexagonal lattice of the same density has none.  The energy released
when a row slides half a spacing, 2 (p/rho) [E(0) - E(dx/2)], sets the speeds the water reaches
once the sliding saturates.

    python scripts/lattice_stability.py [--depth 0.5] [--resolutions 20 30 40]

prints, for the square, the staggered (rows offset by dx/2) and the hexagonal lattice, the
least eigenvalue of D over the zone, and for the square lattice the growth rate at the bed and
the speed scale of the released energy, in units of sqrt(g H).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

KAPPA = 3.0  #: the kernel's support in units of d (METHOD §1)
#: the support's test as the solver's: a pair at exactly 3 d is outside
R2_MAX = KAPPA**2 * (1.0 - 1e-12)
PHI = 1.0 / (math.pi * (1.0 - (1.0 + KAPPA**2) * math.exp(-KAPPA**2)))  #: the 2-D normalisation, d = 1
G = 9.81


def kernel(s):
    """W(s) d^2 of METHOD §1, the truncated Gaussian."""
    s = np.asarray(s, dtype=float)
    return np.where(s * s < R2_MAX, PHI * (np.exp(-s * s) - math.exp(-KAPPA**2)), 0.0)


def kernel_hessian(x, z):
    """The Hessian of W(|(x, z)|) d^2 at each point (zero beyond the support)."""
    r2 = x * x + z * z
    e = PHI * np.exp(-r2) * (r2 < R2_MAX)
    h = np.empty((len(x), 2, 2))
    h[:, 0, 0] = (4 * x * x - 2) * e
    h[:, 1, 1] = (4 * z * z - 2) * e
    h[:, 0, 1] = h[:, 1, 0] = 4 * x * z * e
    return h


def neighbours(a1, a2, reach: int = 8) -> np.ndarray:
    """The lattice points within the support, the origin left out."""
    pts = [i * np.asarray(a1) + j * np.asarray(a2) for i in range(-reach, reach + 1) for j in range(-reach, reach + 1)]
    pts = np.array(pts, dtype=float)
    r2 = (pts**2).sum(1)
    return pts[(r2 > 0) & (r2 < R2_MAX)]


def least_curvature(a1, a2, n: int = 81) -> tuple[float, tuple[float, float]]:
    """The least eigenvalue of D(q) over q in [-2 pi, 2 pi]^2 (every zone of these lattices)."""
    pts = neighbours(a1, a2)
    hess = kernel_hessian(pts[:, 0], pts[:, 1])
    best = (math.inf, (0.0, 0.0))
    for qx in np.linspace(-2 * math.pi, 2 * math.pi, n):
        for qz in np.linspace(-2 * math.pi, 2 * math.pi, n):
            d = ((1.0 - np.cos(pts @ np.array([qx, qz])))[:, None, None] * hess).sum(0)
            lam = float(np.linalg.eigvalsh(d)[0])
            if lam < best[0]:
                best = (lam, (float(qx), float(qz)))
    return best


def lattice_energy(a1, a2) -> float:
    """E of a particle of a lattice, sum_j W(r_j) d^2 over its neighbours and itself."""
    return float(kernel(np.sqrt((neighbours(a1, a2) ** 2).sum(1))).sum() + kernel(0.0))


def row_slide_energy(shift: float) -> float:
    """E of one particle of a square lattice whose row has slid by ``shift`` (units of dx)
    against all the other rows."""
    m = np.arange(-8, 9)
    n = np.array([k for k in range(-4, 5) if k != 0])
    mm, nn = np.meshgrid(m, n)
    same_row = kernel(np.abs(m[m != 0])).sum()
    return float(kernel(np.hypot(mm + shift, nn)).sum() + same_row)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depth", type=float, default=0.5, help="water depth H [m] (default 0.5, the tank's)")
    ap.add_argument("--resolutions", type=float, nargs="+", default=[20, 30, 40], help="H/dx values")
    args = ap.parse_args(argv)
    s = math.sqrt(2.0 / math.sqrt(3.0))  # the hexagonal spacing at one particle per dx^2
    lattices = {"square": ((1.0, 0.0), (0.0, 1.0)), "staggered (rows offset dx/2)": ((1.0, 0.0), (0.5, 1.0)),
                "hexagonal, same density": ((s, 0.0), (s / 2, s * math.sqrt(3.0) / 2))}
    print("least eigenvalue of D(q) (units of 1/d^2; negative: a mode grows under positive pressure)")
    lam_square = None
    for name, (a1, a2) in lattices.items():
        lam, q = least_curvature(a1, a2)
        lam_square = lam if lam_square is None else lam_square
        print(f"  {name:30s} {lam:+.3e}   at q dx = ({q[0]:+.2f}, {q[1]:+.2f})")
    g_h = G * args.depth
    # the energy per unit mass of a particle is (2 p/rho) E: at the bed 2 g H E, so an energy
    # dE given up goes to a speed sqrt(2 * 2 g H dE)
    one_row = row_slide_energy(0.0) - row_slide_energy(0.5)
    all_rows = lattice_energy((1.0, 0.0), (0.0, 1.0)) - lattice_energy((1.0, 0.0), (0.5, 1.0))
    print(f"square lattice: one row slid by dx/2 against the others gives up {one_row:.3e} per particle, "
          f"every other row slid (the staggered lattice) {all_rows:.3e}")
    for name, d_e in (("one row", one_row), ("every other row", all_rows)):
        print(f"  at the bed (p/rho = g H), {name}: the speed of that energy, sqrt(2 * 2 g H dE) = "
              f"{math.sqrt(4 * g_h * d_e) / math.sqrt(g_h):.4f} sqrt(g H)")
    for res in args.resolutions:
        dx = args.depth / res
        gamma = math.sqrt(2 * g_h * abs(min(lam_square, 0.0))) / dx
        print(f"  H/dx = {res:g}: growth rate at the bed {gamma:.3g} 1/s (e-folding {1 / gamma:.3g} s; "
              f"t* = 13 is {13 / math.sqrt(G / args.depth):.3g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
