"""Annular Kirchhoff plate ring element: bending, mass and spin-stress matrices of one circumferential harmonic.

The transverse deflection of an axisymmetric annular plate separates into harmonics,
``w(r, theta) = W(r) cos(n theta)`` (or ``sin``), so the plate is discretised exactly in ``theta`` and by
finite elements in ``r``: two-node ring elements with cubic Hermite shape functions and the nodal
degrees of freedom ``(W, dW/dr)``. The element is conforming (C1 in ``r``) and converges to the exact
Bessel-function solution of the plate at the rate ``h^4`` in the frequencies.

Energies per harmonic (``c_n = 2 pi`` for ``n = 0``, ``pi`` otherwise; ``D = E h^3 / (12 (1 - nu^2))``):

- kinetic    ``T = 1/2 c_n int rho h  W'^2 r dr``  (dots: time derivatives),
- bending    ``U = 1/2 c_n int D [k_r^2 + k_t^2 + 2 nu k_r k_t + 2 (1 - nu) k_rt^2] r dr`` with
  ``k_r = W''``, ``k_t = W'/r - n^2 W/r^2``, ``k_rt = n (W'/r - W/r^2)``,
- spin stress ``V = 1/2 c_n int h [sigma_r W'^2 + sigma_t n^2 W^2 / r^2] r dr``, the membrane
  pre-stress of the rotating disk acting on the slopes (stress stiffening).

The spin-stress matrix is returned per unit ``Omega^2`` (the membrane stress is proportional to
``Omega^2``), so the stiffness at speed ``Omega`` is ``K + Omega^2 K_sigma``.

Reference: Yang & Chen (2002), Sec. 3 (disk finite elements, eq. 14); the element is the standard
semi-analytical (Fourier) ring element of axisymmetric plates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PlateSection:
    """Material and thickness of a homogeneous isotropic plate (SI)."""

    youngs_modulus_pa: float
    poisson_ratio: float
    density_kg_m3: float
    thickness_m: float

    @property
    def flexural_rigidity(self) -> float:
        """``D = E h^3 / (12 (1 - nu^2))`` [N m]."""
        return self.youngs_modulus_pa * self.thickness_m**3 / (12.0 * (1.0 - self.poisson_ratio**2))

    @property
    def areal_density(self) -> float:
        """``rho h`` [kg/m^2]."""
        return self.density_kg_m3 * self.thickness_m


def harmonic_weight(n: int) -> float:
    """``int_0^{2 pi} cos^2(n theta) d theta``: ``2 pi`` for ``n = 0``, ``pi`` otherwise."""
    return 2.0 * np.pi if n == 0 else np.pi


def spin_stress(radius_m: FloatArray, inner_radius_m: float, outer_radius_m: float,
                section: PlateSection) -> tuple[FloatArray, FloatArray]:
    """Membrane stresses ``(sigma_r, sigma_theta)`` [Pa] of a spinning annulus at ``Omega = 1 rad/s``.

    Plane stress, ``sigma_r = A + B/r^2 - (3 + nu)/8 rho r^2``,
    ``sigma_theta = A - B/r^2 - (1 + 3 nu)/8 rho r^2`` (Timoshenko & Goodier, Theory of Elasticity,
    Sec. 32), with the inner rim held by the rigid hub (``u_r(Ri) = 0``) and the outer rim free
    (``sigma_r(Ro) = 0``). Both stresses scale with ``Omega^2``.
    """
    nu, rho = section.poisson_ratio, section.density_kg_m3
    ri, ro = inner_radius_m, outer_radius_m
    # sigma_r(Ro) = 0 and (sigma_theta - nu sigma_r)(Ri) = 0, i.e. u_r = r (sigma_theta - nu sigma_r)/E = 0
    lhs = np.array([[1.0, 1.0 / ro**2], [1.0 - nu, -(1.0 + nu) / ri**2]])
    rhs = np.array([(3.0 + nu) / 8.0 * rho * ro**2, rho * ri**2 * (1.0 - nu**2) / 8.0])
    a, b = np.linalg.solve(lhs, rhs)
    r2 = np.asarray(radius_m, dtype=float) ** 2
    sigma_r = a + b / r2 - (3.0 + nu) / 8.0 * rho * r2
    sigma_t = a - b / r2 - (1.0 + 3.0 * nu) / 8.0 * rho * r2
    return sigma_r, sigma_t


def hermite_shapes(xi: FloatArray, length: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cubic Hermite shape functions on ``r = r1 + length * xi`` and their first two r-derivatives.

    Returns ``(N, dN/dr, d2N/dr2)``, each of shape ``(len(xi), 4)``, for the nodal DOFs
    ``(W1, W1', W2, W2')``.
    """
    x = np.asarray(xi, dtype=float)[:, None]
    n = np.hstack([1 - 3 * x**2 + 2 * x**3, length * (x - 2 * x**2 + x**3),
                   3 * x**2 - 2 * x**3, length * (-(x**2) + x**3)])
    dn = np.hstack([-6 * x + 6 * x**2, length * (1 - 4 * x + 3 * x**2),
                    6 * x - 6 * x**2, length * (-2 * x + 3 * x**2)]) / length
    ddn = np.hstack([-6 + 12 * x, length * (-4 + 6 * x), 6 - 12 * x, length * (-2 + 6 * x)]) / length**2
    return n, dn, ddn


def curvature_operator(n: int, r: FloatArray, shape: FloatArray, d_shape: FloatArray,
                       dd_shape: FloatArray) -> FloatArray:
    """Rows ``(k_r, k_theta, k_rtheta)`` of the curvatures of harmonic ``n``; shape ``(n_points, 3, 4)``."""
    r = r[:, None]
    k_r = dd_shape
    k_t = d_shape / r - n**2 * shape / r**2
    k_rt = n * (d_shape / r - shape / r**2)
    return np.stack([k_r, k_t, k_rt], axis=1)


def bending_density(n: int, r: FloatArray, shape: FloatArray, d_shape: FloatArray, dd_shape: FloatArray,
                    section: PlateSection) -> FloatArray:
    """Bending stiffness integrand ``B^T C B r`` at each point, shape ``(n_points, 4, 4)``."""
    nu, d = section.poisson_ratio, section.flexural_rigidity
    c = d * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 2.0 * (1.0 - nu)]])
    b = curvature_operator(n, r, shape, d_shape, dd_shape)
    return np.einsum("pki,kl,plj->pij", b, c, b) * r[:, None, None]


def mass_density(r: FloatArray, shape: FloatArray, section: PlateSection) -> FloatArray:
    """Mass integrand ``rho h N^T N r`` at each point, shape ``(n_points, 4, 4)``."""
    return section.areal_density * np.einsum("pi,pj->pij", shape, shape) * r[:, None, None]


def spin_stress_density(n: int, r: FloatArray, shape: FloatArray, d_shape: FloatArray,
                        sigma_r: FloatArray, sigma_t: FloatArray, section: PlateSection) -> FloatArray:
    """Stress-stiffening integrand ``h [sigma_r N'^T N' + sigma_t n^2 N^T N / r^2] r``, per unit Omega^2."""
    h = section.thickness_m
    radial = np.einsum("pi,pj->pij", d_shape, d_shape) * sigma_r[:, None, None]
    hoop = np.einsum("pi,pj->pij", shape, shape) * (sigma_t * n**2 / r**2)[:, None, None]
    return h * (radial + hoop) * r[:, None, None]


@dataclass(frozen=True)
class RingMatrices:
    """Assembled matrices of one harmonic ``n`` on a radial mesh, DOFs ``(W_0, W'_0, W_1, W'_1, ...)``.

    ``mass`` [kg], ``bending`` [N/m] and ``spin`` [N s^2/m, i.e. per (rad/s)^2] already include the
    circumferential weight ``c_n``.
    """

    n: int
    nodes_m: FloatArray
    mass: FloatArray
    bending: FloatArray
    spin: FloatArray


def assemble_ring(n: int, nodes_m: FloatArray, section: PlateSection, *, n_gauss: int = 6) -> RingMatrices:
    """Assemble the harmonic-``n`` mass, bending and spin-stress matrices on the radial mesh ``nodes_m``."""
    nodes = np.asarray(nodes_m, dtype=float)
    ri, ro = float(nodes[0]), float(nodes[-1])
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    xi, wi = 0.5 * (xg + 1.0), 0.5 * wg
    n_dof = 2 * len(nodes)
    m_glob, k_glob, s_glob = (np.zeros((n_dof, n_dof)) for _ in range(3))
    cn = harmonic_weight(n)
    for e in range(len(nodes) - 1):
        r1, length = nodes[e], nodes[e + 1] - nodes[e]
        r = r1 + length * xi
        shape, d_shape, dd_shape = hermite_shapes(xi, length)
        sigma_r, sigma_t = spin_stress(r, ri, ro, section)
        w = (wi * length)[:, None, None]
        sl = slice(2 * e, 2 * e + 4)
        m_glob[sl, sl] += cn * np.sum(w * mass_density(r, shape, section), axis=0)
        k_glob[sl, sl] += cn * np.sum(w * bending_density(n, r, shape, d_shape, dd_shape, section), axis=0)
        s_glob[sl, sl] += cn * np.sum(w * spin_stress_density(n, r, shape, d_shape, sigma_r, sigma_t, section),
                                      axis=0)
    return RingMatrices(n=n, nodes_m=nodes, mass=m_glob, bending=k_glob, spin=s_glob)


def interpolate(nodes_m: FloatArray, dof_vectors: FloatArray, radius_m: float) -> FloatArray:
    """Evaluate ``W(radius_m)`` for each column of ``dof_vectors`` (nodal ``(W, W')`` vectors)."""
    nodes = np.asarray(nodes_m, dtype=float)
    if not nodes[0] - 1e-12 <= radius_m <= nodes[-1] + 1e-12:
        raise ValueError(f"radius_m={radius_m:g}: must lie on the disk, in [{nodes[0]:g}, {nodes[-1]:g}]")
    e = int(np.clip(np.searchsorted(nodes, radius_m) - 1, 0, len(nodes) - 2))
    length = nodes[e + 1] - nodes[e]
    shape, _, _ = hermite_shapes(np.array([(radius_m - nodes[e]) / length]), length)
    return shape[0] @ np.asarray(dof_vectors)[2 * e:2 * e + 4]
