"""Exact natural frequencies of the clamped-free annular Kirchhoff plate (an independent reference).

Written for the tests only; it shares no code with the package. ``w = W(r) cos(n theta)`` with
``W = A J_n(kr) + B Y_n(kr) + C I_n(kr) + D K_n(kr)`` (Leissa, Vibration of Plates, NASA SP-160,
1969, Sec. 2.3, eq. 2.48). Clamped at the inner radius ``b``: ``W = W' = 0``. Free at the outer
radius ``a``: ``M_r = -D [W'' + nu (W'/r - n^2 W / r^2)] = 0`` and the Kirchhoff edge shear
``V_r = -D [(nabla^2 W)' - (1 - nu) n^2 (r W' - W) / r^3] = 0``. The roots ``k`` of the 4x4
determinant give ``omega = k^2 sqrt(D / (rho h))``.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, special


def _columns(n: int, k: float, r: float):
    """Per basis function (J, Y, I, K): W, W', W'', (nabla^2 W)' at radius r."""
    x = k * r
    out = []
    for f, fp, lap_sign in ((special.jv, special.jvp, -1.0), (special.yv, special.yvp, -1.0),
                            (special.iv, special.ivp, 1.0), (special.kv, special.kvp, 1.0)):
        w = f(n, x)
        w1 = k * fp(n, x, 1)
        w2 = k**2 * fp(n, x, 2)
        lap1 = lap_sign * k**2 * w1  # nabla_n^2 Z_n(kr) = -+ k^2 Z_n(kr)
        out.append((w, w1, w2, lap1))
    return out


def _matrix(n: int, k: float, b: float, a: float, nu: float) -> np.ndarray:
    inner, outer = _columns(n, k, b), _columns(n, k, a)
    rows = np.empty((4, 4))
    for j in range(4):
        w, w1, _, _ = inner[j]
        rows[0, j], rows[1, j] = w, w1 / k
        w, w1, w2, lap1 = outer[j]
        rows[2, j] = (w2 + nu * (w1 / a - n**2 * w / a**2)) / k**2
        rows[3, j] = (lap1 - (1 - nu) * n**2 * (a * w1 - w) / a**3) / k**3
    return rows / np.max(np.abs(rows), axis=0)  # column scaling: same roots, tame magnitudes


def clamped_free_lambdas(n: int, ratio: float, nu: float, n_roots: int) -> np.ndarray:
    """First ``n_roots`` frequency parameters ``lambda = k a`` for ``b / a = ratio`` (``a = 1``)."""
    det = lambda lam: np.linalg.det(_matrix(n, lam, ratio, 1.0, nu))  # noqa: E731
    grid = np.linspace(0.3, 25.0, 2500)
    values = np.array([det(g) for g in grid])
    roots = []
    for g0, g1, v0, v1 in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if np.sign(v0) != np.sign(v1):
            roots.append(optimize.brentq(det, g0, g1, xtol=1e-14, rtol=1e-14))
            if len(roots) == n_roots:
                break
    return np.array(roots)


def clamped_free_frequencies_hz(n: int, inner_radius_m: float, outer_radius_m: float, youngs_modulus_pa: float,
                                poisson_ratio: float, density_kg_m3: float, thickness_m: float,
                                n_roots: int) -> np.ndarray:
    """Exact frequencies [Hz] of the first ``n_roots`` modes with ``n`` nodal diameters."""
    lam = clamped_free_lambdas(n, inner_radius_m / outer_radius_m, poisson_ratio, n_roots)
    d = youngs_modulus_pa * thickness_m**3 / (12 * (1 - poisson_ratio**2))
    return lam**2 / outer_radius_m**2 * np.sqrt(d / (density_kg_m3 * thickness_m)) / (2 * np.pi)
