"""How long a step the viscous sums allow: the largest eigenvalue of the scheme's own operator.

The laminar viscosity and the eddy-viscosity closure take the Morris et al. (1997) sum
(fortran/pair_terms.f90: viscous_pair; fortran/turbulence.f90: walk 2)

    du_i/dt = (1/rho_i) sum_j V_j (rho_i nu_i + rho_j nu_j) F_ij r^2/(r^2 + 0.01 d^2) (u_i - u_j),

F_ij < 0 the kernel's gradient factor (grad_i W_ij = F_ij x_ij).  With nu constant this is
du/dt = -A u, A positive semi-definite; for the plane wave u_j = exp(i k . r_j) on a lattice its
eigenvalue is

    lambda(k) = 2 nu sum_j V_j |F_ij| r_j^2/(r_j^2 + 0.01 d^2) (1 - cos k . r_j).

An explicit Euler step of the viscous part, u <- u - dt A u, is stable for dt lambda_max <= 2:
this is what a closure held over the step (turbulence_update = "step": its acceleration of the
step's first sweep added to every later sweep) and over k steps (turbulence_interval = k, k dt
in place of dt) take.  RK4 walking the sums in every sweep is stable for dt lambda_max <= 2.785,
the symplectic step (a half-step predictor, the rates at the midpoint) for dt lambda_max <= 2.
So the step limit dt <= C d^2/nu has the exact bound C = 2/(lambda_max d^2/nu) for the held
closure.

On a run's frame the particles are not on a lattice: the script also takes lambda_max of A with
nu constant over the water (the buffers' velocities are prescribed, so they add to A's diagonal
only; the walls take no part: free slip), by power iteration, on the frame's positions and
volumes, which gives the bound on the geometry the run really has.

    python scripts/viscous_stability.py [--run DIR [--frame K] [--dx DX]]

(the cells of the frame's search are Python loops: a few seconds for a few thousand particles)

prints lambda_max d^2/nu and the bounds C for the square and hexagonal lattices and, with
--run, for the frame.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

KAPPA = 3.0            #: the kernel's support in units of d (METHOD §1)
SUPPORT_MARGIN = 1.0 - 1.0e-12   #: the core's pairs at exactly 3 d lie outside (fortran/kernel.f90)
ETA2 = 0.01            #: the Morris sum's 0.01 d^2 (fortran/pair_terms.f90: eta2)
EULER, RK4 = 2.0, 2.785  #: the explicit Euler and RK4 steps' reach along the negative real axis


def kernel_norm(d: float = 1.0) -> float:
    """phi of W = phi (exp(-r^2/d^2) - exp(-kappa^2)) (METHOD §2)."""
    tail = math.exp(-KAPPA * KAPPA)
    return 1.0 / (math.pi * d * d * (1.0 - (1.0 + KAPPA * KAPPA) * tail))


def pair_weight(r2, d: float = 1.0):
    """V-less weight |F| r^2/(r^2 + 0.01 d^2) of a pair at squared distance r2 (0 outside the support)."""
    r2 = np.asarray(r2, dtype=float)
    f = 2.0 * kernel_norm(d) * np.exp(-r2 / (d * d)) / (d * d)
    return np.where(r2 < (KAPPA * d) ** 2 * SUPPORT_MARGIN, f * r2 / (r2 + ETA2 * d * d), 0.0)


def lattice(kind: str, reach: int = 8) -> np.ndarray:
    """The neighbours' offsets (in units of dx) of a particle of the square lattice or of the
    hexagonal lattice of the same density (one particle per dx^2)."""
    if kind == "square":
        i, k = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
        pts = np.column_stack([i.ravel(), k.ravel()]).astype(float)
    else:
        a = math.sqrt(2.0 / math.sqrt(3.0))
        i, k = np.meshgrid(np.arange(-2 * reach, 2 * reach + 1), np.arange(-2 * reach, 2 * reach + 1), indexing="ij")
        pts = np.column_stack([a * (i.ravel() + 0.5 * k.ravel()), a * math.sqrt(3.0) / 2.0 * k.ravel()])
    return pts[np.hypot(pts[:, 0], pts[:, 1]) > 0]


def lattice_eigenvalue(kx, kz, kind: str = "square"):
    """lambda(k) dx^2/nu of the viscous sum on the lattice (d = dx, V = dx^2), k in 1/dx."""
    pts = lattice(kind)
    w = pair_weight((pts**2).sum(axis=1))
    kx, kz = np.broadcast_arrays(np.asarray(kx, dtype=float), np.asarray(kz, dtype=float))
    phase = np.multiply.outer(kx, pts[:, 0]) + np.multiply.outer(kz, pts[:, 1])
    return 2.0 * (w * (1.0 - np.cos(phase))).sum(axis=-1)


def lattice_lambda_max(kind: str = "square", n: int = 121) -> tuple[float, tuple[float, float]]:
    """The largest lambda(k) dx^2/nu over the zone, and the k where it is."""
    ks = np.linspace(-math.pi * 2.0, math.pi * 2.0, 2 * n - 1)
    kx, kz = np.meshgrid(ks, ks, indexing="ij")
    lam = lattice_eigenvalue(kx, kz, kind)
    j = np.unravel_index(np.argmax(lam), lam.shape)
    return float(lam[j]), (float(kx[j]), float(kz[j]))


def operator_pairs(x, z, vol, moving, source, d: float, rho=None):
    """The pairs (i, j, c_ij) of A with nu = 1: i a particle whose velocity the sum moves
    (water), j any particle that takes part (water and buffers), c_ij = V_j (rho_i + rho_j)/rho_i
    |F| r^2/(r^2 + 0.01 d^2) (2 V_j |F| ... without ``rho``), by cells of the support."""
    x, z, vol = (np.asarray(a, dtype=float) for a in (x, z, vol))
    rho = np.ones_like(x) if rho is None else np.asarray(rho, dtype=float)
    rows, cols, coef = [], [], []
    cell = KAPPA * d
    cx = np.floor((x - x.min()) / cell).astype(int)
    cz = np.floor((z - z.min()) / cell).astype(int)
    src = np.flatnonzero(source)
    key = {}
    for j in src:
        key.setdefault((cx[j], cz[j]), []).append(j)
    key = {k: np.asarray(v) for k, v in key.items()}
    for i in np.flatnonzero(moving):
        cand = [key[(cx[i] + a, cz[i] + b)] for a in (-1, 0, 1) for b in (-1, 0, 1) if (cx[i] + a, cz[i] + b) in key]
        if not cand:
            continue
        j = np.concatenate(cand)
        j = j[j != i]
        r2 = (x[i] - x[j]) ** 2 + (z[i] - z[j]) ** 2
        c = vol[j] * ((rho[i] + rho[j]) / rho[i]) * pair_weight(r2, d)
        keep = c > 0
        rows.append(np.full(keep.sum(), i))
        cols.append(j[keep])
        coef.append(c[keep])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(coef)


def operator_lambda_max(rows, cols, coef, moving, iterations: int = 2000, seed: int = 0,
                        residual: bool = False):
    """The largest eigenvalue of (A u)_i = sum_j c_ij (u_i - u_j) over the moving particles
    (u_j = 0 for the others: prescribed), by power iteration from a random start; with
    ``residual``, also |A u - lambda u|/|A u| of the last iterate (small: converged)."""
    n = moving.size
    diag = np.bincount(rows, weights=coef, minlength=n)
    inner = moving[cols]
    rng = np.random.default_rng(seed)
    u = np.where(moving, rng.standard_normal(n), 0.0)
    lam = 0.0
    for _ in range(iterations):
        au = diag * u - np.bincount(rows[inner], weights=coef[inner] * u[cols[inner]], minlength=n)
        au[~moving] = 0.0
        lam = float(np.dot(u, au) / np.dot(u, u))
        res = float(np.linalg.norm(au - lam * u) / np.linalg.norm(au))
        u = au / np.linalg.norm(au)
    return (lam, res) if residual else lam


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", help="a run directory: the eigenvalue on one of its frames too")
    ap.add_argument("--frame", type=int, default=-1, help="the frame (default the last)")
    ap.add_argument("--dx", type=float, help="the run's dx [m] (default: its scene's)")
    a = ap.parse_args(argv)
    print("the viscous sum's largest eigenvalue lambda_max [nu/dx^2] and the step limit dt <= C dx^2/nu it allows")
    print("| particles | lambda_max dx^2/nu | at k [1/dx] | C, explicit Euler (held closure) | C, RK4 every sweep |")
    print("|---|---|---|---|---|")
    for kind in ("square", "hexagonal"):
        lam, k = lattice_lambda_max(kind)
        print(f"| {kind} lattice | {lam:.4f} | ({k[0]:.3f}, {k[1]:.3f}) | {EULER / lam:.4f} | {RK4 / lam:.4f} |")
    if a.run:
        import weirsph
        from weirsph.particles import FLUID, INFLOW, OUTFLOW

        r = weirsph.Result(a.run)
        k = a.frame if a.frame >= 0 else len(r.frame_names) - 1
        f = r.frame(k)
        kind = np.asarray(f.kind)
        water = kind == FLUID
        source = water | (kind == INFLOW) | (kind == OUTFLOW)
        rho0 = float(r.scene["rho0"])
        dx = a.dx if a.dx is not None else float(r.scene.dx)
        # the water's and the buffers' mass is rho0 dx^2 (the lattice they start on): V = m/rho
        vol = dx * dx * rho0 / np.asarray(f.rho)
        rows, cols, coef = operator_pairs(f.x, f.z, vol, water, source, dx, rho=f.rho)
        lam, res = operator_lambda_max(rows, cols, coef * dx * dx, water, residual=True)
        print(f"| {a.run}, frame {k} (t = {f.time:.3f} s, {water.sum()} water; power iteration's "
              f"residual {res:.1e}) | {lam:.4f} | - | {EULER / lam:.4f} | {RK4 / lam:.4f} |")


if __name__ == "__main__":
    main()
