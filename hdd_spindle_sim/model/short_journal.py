"""The short plain journal (Ocvirk): its eight stiffness and damping coefficients in closed form.

A plain (ungrooved) journal of radius ``R``, length ``L`` (``L / 2R`` small), radial clearance ``c`` and
oil viscosity ``mu``, turning at ``Omega`` about +z in a grounded sleeve, under a static load ``W``
(the force the journal carries, in the direction ``u_W`` of the x-y plane). The short-bearing
Reynolds equation with the pi-film (half-Sommerfeld) cavitation rule gives (Friswell et al.,
Dynamics of Rotating Machines, 2010, Sec. 5.5.2, eq. 5.70-5.79; Childs, Turbomachinery
Rotordynamics, 1993, Sec. 3.4):

- the eccentricity ratio ``eps = e / c`` from the load,
  ``W = (mu Omega R L^3 / (4 c^2)) eps / (1 - eps^2)^2 sqrt(pi^2 (1 - eps^2) + 16 eps^2)``, increasing
  in ``eps`` from 0 to infinity (solved by Brent's method);
- with ``h0 = 1 / (pi^2 (1 - eps^2) + 16 eps^2)^(3/2)`` and ``s = sqrt(1 - eps^2)``::

      a_11 = 4 h0 (pi^2 (2 - eps^2) + 16 eps^2)
      a_12 = h0 pi (pi^2 s^4 - 16 eps^4) / (eps s)
      a_21 = -h0 pi (pi^2 s^2 (1 + 2 eps^2) + 32 eps^2 (1 + eps^2)) / (eps s)
      a_22 = 4 h0 (pi^2 (1 + 2 eps^2) + 32 eps^2 (1 + eps^2) / s^2)
      b_11 = 2 pi h0 s (pi^2 (1 + 2 eps^2) - 16 eps^2) / eps
      b_12 = b_21 = -8 h0 (pi^2 (1 + 2 eps^2) - 16 eps^2)
      b_22 = 2 pi h0 (pi^2 s^4 + 48 eps^2) / (eps s)

  and ``K = (W / c) a``, ``C = (W / (c Omega)) b`` in the frame ``(e_1, e_2)`` with ``e_2 = -u_W`` (the
  film's static force on the journal) and ``e_1`` = ``e_2`` turned by -90 degrees about +z, so that
  ``(e_1, e_2, +z)`` is right-handed. For a load along -y (gravity) the frame is ``(x, y)`` itself,
  and Friswell's Example 5.5.1 (100 mm diameter, 30 mm long, 0.1 mm clearance, 0.1 Pa s, 525 N,
  1500 rpm) gives ``kxx = 12.81, kxy = 16.39, kyx = -25.06, kyy = 8.815`` MN/m, ``cxx = 232.9,
  cxy = cyx = -81.92, cyy = 294.9`` kN s/m. In x-y, ``K_xy = Q a Q^T W / c`` with ``Q = [e_1 e_2]``.

The force on the journal is ``-(K q + C q')`` (:mod:`.fluid_bearings`), ``q`` its displacement from the
equilibrium position. Without load (``W -> 0``, ``eps -> 0``: a vertical spindle) the limits are
``K = (pi mu Omega R L^3 / (4 c^3)) [[0, 1], [-1, 0]]`` and ``C = (pi mu R L^3 / (2 c^3)) I``: no
centring stiffness and ``kxy = -kyx = c_d Omega / 2`` with ``c_d`` the direct damping, so a rotor on
unloaded plain journals whirls unstably at every speed (half-frequency whirl). Disk drives use
herringbone-grooved journals, whose groove pumping gives a centring stiffness at zero load; their
coefficients come as tables (``bearings.fdb.upper`` / ``lower``) from an FDB solver or from the
narrow-groove theory (docs/bearings.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

MAX_ECCENTRICITY_RATIO = 1.0 - 1e-12


def ocvirk_load_number(eps: float) -> float:
    """``W 4 c^2 / (mu Omega R L^3)`` at eccentricity ratio ``eps`` (the module's load relation)."""
    return eps / (1.0 - eps**2) ** 2 * math.sqrt(math.pi**2 * (1.0 - eps**2) + 16.0 * eps**2)


def eccentricity_ratio(load_number: float) -> float:
    """The eccentricity ratio ``eps`` in ``[0, 1)`` at which :func:`ocvirk_load_number` equals ``load_number``."""
    if load_number <= 0.0:
        return 0.0
    import scipy.optimize   # here, not at import: a ball-bearing model needs none of it

    return float(scipy.optimize.brentq(lambda e: ocvirk_load_number(e) - load_number, 0.0, MAX_ECCENTRICITY_RATIO,
                                       xtol=1e-15, rtol=1e-14))


def load_frame_coefficients(eps: float) -> tuple[FloatArray, FloatArray]:
    """The dimensionless stiffness ``a`` and damping ``b`` (2x2) of the load frame at ``0 < eps < 1``
    (module docstring, Friswell et al. eq. 5.78-5.79)."""
    pi2, e2 = math.pi**2, eps**2
    s = math.sqrt(1.0 - e2)
    h0 = 1.0 / (pi2 * (1.0 - e2) + 16.0 * e2) ** 1.5
    a = np.array([[4.0 * h0 * (pi2 * (2.0 - e2) + 16.0 * e2),
                   h0 * math.pi * (pi2 * s**4 - 16.0 * e2**2) / (eps * s)],
                  [-h0 * math.pi * (pi2 * s**2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2)) / (eps * s),
                   4.0 * h0 * (pi2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2) / s**2)]])
    b12 = -8.0 * h0 * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2)
    b = np.array([[2.0 * math.pi * h0 * s * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2) / eps, b12],
                  [b12, 2.0 * math.pi * h0 * (pi2 * s**4 + 48.0 * e2) / (eps * s)]])
    return a, b


@dataclass(frozen=True)
class ShortJournal:
    """A short plain journal under a static load (module docstring); SI units, ``load_angle_rad`` the
    direction of the load on the journal in the x-y plane, from +x towards +y (-pi/2: gravity along -y)."""

    radius_m: float
    length_m: float
    radial_clearance_m: float
    viscosity_pa_s: float
    load_n: float
    load_angle_rad: float = -math.pi / 2

    def load_number(self, speed_rad_s: float) -> float:
        """``W 4 c^2 / (mu Omega R L^3)``: the inverse of the modified Sommerfeld (Ocvirk) number times 1/pi."""
        return 4.0 * self.load_n * self.radial_clearance_m**2 / (
            self.viscosity_pa_s * speed_rad_s * self.radius_m * self.length_m**3)

    def eccentricity_ratio(self, speed_rad_s: float) -> float:
        """``eps = e / c`` at ``speed_rad_s`` > 0."""
        return eccentricity_ratio(self.load_number(speed_rad_s))

    def frame(self) -> FloatArray:
        """``Q = [e_1 e_2]`` (columns in x-y) of the load frame: ``e_2 = -u_W``, ``e_1`` = ``e_2`` turned by -90 deg."""
        ux, uy = math.cos(self.load_angle_rad), math.sin(self.load_angle_rad)
        e2 = np.array([-ux, -uy])
        e1 = np.array([e2[1], -e2[0]])
        return np.column_stack([e1, e2])

    def coefficients(self, speed_rad_s: float) -> tuple[FloatArray, FloatArray]:
        """``(K, C)``, each 2x2 in x-y [N/m, N s/m], at ``speed_rad_s`` > 0 (module docstring)."""
        w = float(speed_rad_s)
        scale = math.pi * self.viscosity_pa_s * self.radius_m * self.length_m**3 / self.radial_clearance_m**3
        eps = self.eccentricity_ratio(w)
        if eps < 1e-9:      # unloaded: the limits eps -> 0 (rotation-invariant, no frame needed)
            return scale * w / 4.0 * np.array([[0.0, 1.0], [-1.0, 0.0]]), scale / 2.0 * np.eye(2)
        a, b = load_frame_coefficients(eps)
        q = self.frame()
        c = self.radial_clearance_m
        return q @ a @ q.T * (self.load_n / c), q @ b @ q.T * (self.load_n / (c * w))
