"""The truncated Gaussian kernel of METHOD §2, through ``core.kernel_values``."""

import math

import numpy as np
import pytest

import reference as ref
from weirsph import core

KAPPA = ref.KAPPA


def kernel(r2, d):
    r2 = np.ascontiguousarray(r2, dtype=np.float64)
    w = np.zeros_like(r2)
    f = np.zeros_like(r2)
    core.kernel_values(r2, d, w, f)
    return w, f


def lattice(d, points_per_d, offset):
    """A square lattice of spacing h = d/points_per_d covering the support, shifted by offset*h."""
    h = d / points_per_d
    k = np.arange(-(int(KAPPA * points_per_d) + 2), int(KAPPA * points_per_d) + 3)
    x, z = np.meshgrid((k + offset[0]) * h, (k + offset[1]) * h, indexing="ij")
    return x.ravel(), z.ravel(), h


OFFSETS = [(0.0, 0.0), (0.5, 0.5), (0.3141, 0.7271)]


@pytest.mark.parametrize("d", [1.0, 0.013])
@pytest.mark.parametrize("offset", OFFSETS)
def test_lattice_moments(d, offset):
    """int W = 1, int x W = 0 and int |x|^2 W = analytic value, as sums over a fine lattice.

    With 40 lattice points per d the Riemann sums of the (once-kinked at kappa d) kernel
    converge to about 1e-8, so 1e-6 separates the right normalisation phi from a wrong one
    (dropping the exp(-kappa^2) terms changes the integral by 1.2e-3).
    """
    x, z, h = lattice(d, 40, offset)
    w, _ = kernel(x * x + z * z, d)
    area = h * h
    assert abs(w.sum() * area - 1.0) < 1e-6
    assert abs((w * x).sum() * area) / d < 1e-6
    assert abs((w * z).sum() * area) / d < 1e-6
    m2 = (w * (x * x + z * z)).sum() * area
    assert abs(m2 / ref.kernel_second_moment(d) - 1.0) < 1e-6
    # each Cartesian second moment is half of it (isotropy)
    assert abs((w * x * x).sum() * area / (0.5 * ref.kernel_second_moment(d)) - 1.0) < 1e-6


def test_second_moment_formula_against_quadrature():
    """The analytic second moment of reference.py against an independent radial quadrature."""
    d = 1.0
    r = np.linspace(0.0, KAPPA * d, 200001)
    integrand = 2 * math.pi * r**3 * ref.kernel_norm(d) * (np.exp(-(r**2)) - math.exp(-(KAPPA**2)))
    quad = np.trapezoid(integrand, r)
    assert abs(quad / ref.kernel_second_moment(d) - 1.0) < 1e-9


def test_gaussian_exp_within_one_and_a_half_ulp():
    """exp(-s^2) as the pair sums evaluate it (a table of exp(-j/64) and a degree-6 Taylor
    polynomial by Estrin's scheme, kernel.f90) is within 1.5 ulp of exp(-s^2) in extended
    precision over the whole support 0 <= s^2 <= 9, table nodes and midpoints between them
    included (1.34 ulp at worst in 2e6 points, as by Horner's scheme; libm's exp: 0.70); a
    polynomial one degree shorter is 2.8 ulp off at the midpoints, a wrong table entry or
    coefficient far more."""
    rng = np.random.default_rng(7)
    nodes = np.arange(577) / 64.0
    s2 = np.concatenate([rng.uniform(0.0, 9.0, 200_000), nodes, nodes[:-1] + 1 / 128,
                         np.nextafter(nodes[:-1] + 1 / 128, 0.0), np.nextafter(nodes[1:], 0.0)])
    e = np.zeros_like(s2)
    core.gaussian_exp(s2, e)
    exact = np.exp(-s2.astype(np.longdouble))
    if np.finfo(np.longdouble).eps >= np.finfo(np.float64).eps:
        pytest.skip("no extended precision on this platform")
    ulp = np.spacing(exact.astype(np.float64))
    err = np.abs(e.astype(np.longdouble) - exact) / ulp
    assert float(err.max()) <= 1.5, float(err.max())
    assert np.all(e[s2 == 0.0] == 1.0)


@pytest.mark.parametrize("d", [1.0, 0.02])
def test_values_match_method(d):
    """W and F agree with METHOD §2 written out (reference.py), and phi d^2 = 0.318703."""
    assert abs(ref.kernel_norm(1.0) - 0.318703) < 5e-7
    rng = np.random.default_rng(1)
    r = rng.uniform(0.0, KAPPA * d, 500)
    w, f = kernel(r * r, d)
    np.testing.assert_allclose(w, ref.kernel_w(r, d), rtol=1e-12, atol=1e-14 / d**2)
    gx, _ = ref.kernel_grad(r, np.zeros_like(r), d)
    np.testing.assert_allclose(f * r, gx, rtol=1e-12, atol=0)
    w0, _ = kernel(np.array([0.0]), d)
    assert w0[0] == pytest.approx(ref.kernel_norm(d) * (1.0 - math.exp(-(KAPPA**2))), rel=1e-14)


@pytest.mark.parametrize("d", [1.0, 0.02])
def test_zero_at_and_beyond_support(d):
    """W = 0 and F = 0 at r = kappa d and beyond; W > 0, decreasing, and -> 0 continuously inside.

    The support ends at r^2 = (kappa d)^2 (1 - 1e-12) (kernel.f90's margin, so lattice pairs
    at exactly kappa d are all out): F vanishes inside that margin and not just below it.
    """
    rs = (KAPPA * d) ** 2
    w, f = kernel(np.array([rs, rs * (1 + 1e-12), 1.5 * rs, 100 * rs, 1e300, rs * (1 - 0.5e-12)]), d)
    assert np.all(w == 0.0) and np.all(f == 0.0)
    w, f = kernel(np.array([rs * (1 - 2e-12)]), d)
    assert f[0] == pytest.approx(-2.0 * ref.kernel_norm(d) * math.exp(-(KAPPA**2)) / d**2, rel=1e-10)
    assert 0.0 < w[0] < 1e-14 * ref.kernel_norm(d)
    r = np.linspace(0.0, KAPPA * d, 1001)[:-1]
    w, f = kernel(r * r, d)
    assert np.all(w > 0.0)
    assert np.all(np.diff(w) < 0.0)
    assert np.all(f < 0.0)  # grad_i W points from i towards j: W decreases with r
    # continuity of W at the support (only W is shifted: F stays finite there)
    w_edge, _ = kernel(np.array([(KAPPA * d * (1 - 1e-9)) ** 2]), d)
    assert 0.0 < w_edge[0] < 1e-10 * ref.kernel_norm(d)


def test_gradient_antisymmetric():
    """grad_i W_ij = -grad_j W_ji, bitwise, for random pairs."""
    d = 0.02
    rng = np.random.default_rng(2)
    xi, zi, xj, zj = (rng.uniform(0.0, 0.1, 400) for _ in range(4))
    xij, zij = xi - xj, zi - zj
    xji, zji = xj - xi, zj - zi
    _, fij = kernel(xij * xij + zij * zij, d)
    _, fji = kernel(xji * xji + zji * zji, d)
    assert np.any(fij != 0.0)
    assert np.array_equal(fij * xij, -(fji * xji))
    assert np.array_equal(fij * zij, -(fji * zji))


@pytest.mark.parametrize("d", [1.0, 0.02])
def test_gradient_is_derivative_of_w(d):
    """grad_i W_ij = F x_ij equals the central-difference gradient of W in x_i and z_i."""
    rng = np.random.default_rng(3)
    rad = rng.uniform(0.05, 2.95, 300) * d
    ang = rng.uniform(0, 2 * math.pi, 300)
    x, z = rad * np.cos(ang), rad * np.sin(ang)
    _, f = kernel(x * x + z * z, d)
    eps = 1e-5 * d
    wxp, _ = kernel((x + eps) ** 2 + z * z, d)
    wxm, _ = kernel((x - eps) ** 2 + z * z, d)
    wzp, _ = kernel(x * x + (z + eps) ** 2, d)
    wzm, _ = kernel(x * x + (z - eps) ** 2, d)
    num_x = (wxp - wxm) / (2 * eps)
    num_z = (wzp - wzm) / (2 * eps)
    scale = np.max(np.abs(f * rad))  # the largest gradient magnitude sampled
    assert np.max(np.abs(f * x - num_x)) < 1e-8 * scale
    assert np.max(np.abs(f * z - num_z)) < 1e-8 * scale
