"""Stability of the spinning spindle against speed: the least damped mode and the onset of instability.

A mode grows when its eigenvalue crosses into the right half plane, ``Re(lambda) > 0``: its damping
ratio ``zeta = -Re(lambda) / |lambda|`` and logarithmic decrement turn negative. A passive model
never has one (:func:`is_passive`): with ``M`` symmetric positive definite, ``D`` symmetric positive
semi-definite, ``G1`` skew and ``K(Omega)`` symmetric positive definite, the energy
``E = (p'^T M p' + p^T K p) / 2`` is positive definite and ``dE/dt = -p'^T D p' <= 0``, so
``Re(lambda) <= 0``. Ball bearings are passive below the disks' critical speed; above it the
centrifugal ``-n^2 Omega^2 m`` of eq. 21 makes ``K(Omega)`` indefinite, and with damping on every
coordinate a gyroscopic system whose stiffness has a negative eigenvalue is unstable (Kelvin-Tait-Chetaev;
Meirovitch, Methods of Analytical Dynamics, 1970): the reflected backward wave grows. Fluid-dynamic journals'
cross-coupled stiffness ``kxy = -kyx > 0`` feeds energy into forward whirl: above an onset speed the
forward whirl loses its damping (oil whirl; Childs, Turbomachinery Rotordynamics, 1993, Ch. 3; Friswell
et al., Dynamics of Rotating Machines, 2010, Sec. 5.5).

The onset on a speed grid is the first grid speed whose least damped eigenvalue (of all ``2 n``, those
above a plot's frequency limit and real ones included) has ``zeta`` below
:data:`~hdd_spindle_sim.solve.modal.UNSTABLE_DAMPING_RATIO`; between it and the grid speed before, the
least damping ratio, a continuous function of speed, is brought to zero by Brent's method, and the mode
losing its damping there is named by :func:`~hdd_spindle_sim.solve.modal.modes`' label.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ..model.spindle import SpindleModel
from ..units import TWO_PI
from .modal import UNSTABLE_DAMPING_RATIO, damping_ratio, modes_of_eigensystem

DIVERGENCE_LABEL = "divergence"   # the least damped eigenvalue is real and positive: a static instability


@dataclass(frozen=True)
class StabilityOnset:
    """The first mode to lose stability on a speed grid.

    Attributes
    ----------
    speed_rad_s : float [rad/s]
        Onset speed: the least damping ratio is zero there (the grid's first speed when
        ``below_first_speed``).
    whirl_frequency_hz : float [Hz]
        Damped frequency ``Im(lambda) / 2 pi`` of the mode at the onset (0 for a divergence).
    mode_label : str
        Its label (:mod:`~hdd_spindle_sim.solve.modal`), e.g. ``"rocking forward"``.
    below_first_speed : bool
        The spindle is unstable at the grid's first speed already: the onset lies at or below it.
    """

    speed_rad_s: float
    whirl_frequency_hz: float
    mode_label: str
    below_first_speed: bool = False


def hub_share(model: SpindleModel, shapes: np.ndarray) -> np.ndarray:
    """``E_h / (E_h + E_d)`` of each mode shape (columns), ``E_g = Re(v_g^H M_gg v_g)`` the kinetic-energy
    form of the hub (``h``) and of the other coordinates (``d``): in [0, 1] whatever the hub-disk mass
    coupling (the share :func:`~hdd_spindle_sim.solve.modal.hub_energy_fraction` takes of the whole
    ``v^H M v`` can exceed 1 for an elastic disk mode, whose cross terms cancel)."""
    hub = list(model.hub_dofs)
    rest = [i for i in range(model.n_dof) if i not in hub]
    e_h, e_d = (np.real(np.einsum("ik,ij,jk->k", np.conj(shapes[g]), model.M[np.ix_(g, g)], shapes[g]))
                for g in (hub, rest))
    return e_h / np.maximum(e_h + e_d, 1e-300)


def stability_deficit(model: SpindleModel, eigenvalues: np.ndarray, eigenvectors: np.ndarray | None,
                      hub_damping_margin: float = 0.0) -> tuple[float, int]:
    """``(d, k)``: the least damping ratio of all eigenvalues and, with ``hub_damping_margin`` > 0, of the
    hub modes (:func:`hub_share` > 0.5: the rigid spindle on its bearings) minus that margin, whichever
    is lower, and the index of its eigenvalue. ``d < 0`` is unsafe (a mode grows, or a hub mode is damped
    less than the margin); ``eigenvectors`` are needed only with a margin."""
    lam = np.asarray(eigenvalues)
    zeta = np.where(np.imag(lam) < 0, np.inf, damping_ratio(lam))      # one of each conjugate pair
    if hub_damping_margin > 0.0:
        hub = hub_share(model, np.asarray(eigenvectors)[: model.n_dof]) > 0.5
        zeta = np.minimum(zeta, np.where(hub, zeta - hub_damping_margin, np.inf))
    k = int(np.argmin(zeta))
    return float(zeta[k]), k


def least_damping_at(model: SpindleModel, speed_rad_s: float, hub_damping_margin: float = 0.0) -> tuple[float, complex]:
    """``(d, lambda)`` of :func:`stability_deficit` for ``model.state_space(speed_rad_s)``: without a margin,
    the smallest damping ratio of every eigenvalue and that eigenvalue (``Im >= 0``)."""
    a = model.state_space(speed_rad_s)[0]
    if hub_damping_margin > 0.0:
        lam, vec = scipy.linalg.eig(a)
    else:
        lam, vec = scipy.linalg.eigvals(a), None
    d, k = stability_deficit(model, lam, vec, hub_damping_margin)
    return d, complex(lam[k])


def least_damped_mode(model: SpindleModel, speed_rad_s: float, hub_damping_margin: float = 0.0) -> tuple[str, float]:
    """``(label, frequency_hz)`` of the eigenvalue of :func:`least_damping_at` at ``speed_rad_s``
    (:data:`DIVERGENCE_LABEL` and 0 Hz when it is real)."""
    lam, vec = scipy.linalg.eig(model.state_space(speed_rad_s)[0])
    _, k = stability_deficit(model, lam, vec, hub_damping_margin)
    md = modes_of_eigensystem(model, speed_rad_s, lam, vec)
    if len(md) == 0 or not np.any(np.isclose(md.eigenvalues, lam[k], rtol=1e-12, atol=0.0)):
        return DIVERGENCE_LABEL, 0.0
    j = int(np.argmin(np.abs(md.eigenvalues - lam[k])))
    return md.labels[j], float(np.imag(lam[k]) / TWO_PI)


def stability_onset(model: SpindleModel, speeds_rad_s: npt.ArrayLike,
                    least_damping_ratio: npt.ArrayLike) -> StabilityOnset | None:
    """The first mode to lose stability along ascending ``speeds_rad_s``, or None if every speed is stable.

    Parameters
    ----------
    model : SpindleModel
    speeds_rad_s : (n_speeds,) array_like [rad/s]
        Ascending speed grid.
    least_damping_ratio : (n_speeds,) array_like
        The least damping ratio of all eigenvalues at each grid speed (:func:`least_damping_at`).

    Returns
    -------
    StabilityOnset or None
    """
    speeds = np.asarray(speeds_rad_s, dtype=float)
    zeta = np.asarray(least_damping_ratio, dtype=float)
    unstable = np.flatnonzero(zeta < UNSTABLE_DAMPING_RATIO)
    if unstable.size == 0:
        return None
    i = int(unstable[0])
    if i == 0:
        label, f = least_damped_mode(model, float(speeds[0]))
        return StabilityOnset(float(speeds[0]), f, label, below_first_speed=True)
    onset = damping_crossing(model, float(speeds[i - 1]), float(speeds[i]),
                             crossing_target(float(zeta[i - 1]), UNSTABLE_DAMPING_RATIO))
    label, f = least_damped_mode(model, onset)
    return StabilityOnset(onset, f, label)


def is_passive(model: SpindleModel, speeds_rad_s: npt.ArrayLike) -> bool:
    """True when no mode of ``model`` can grow at any speed between the least and the largest ``|speed|``
    of ``speeds_rad_s`` (module notes: the energy argument). Checked exactly, never assumed: ``M`` and
    ``K0 + Omega^2 K2`` symmetric positive definite (Cholesky) at the two ends of the ``Omega^2`` range,
    which covers every speed between them (the speeds ``s = Omega^2`` at which ``K0 + s K2`` is positive
    definite form an interval: the positive definite matrices are a convex cone), ``D`` symmetric with no
    negative eigenvalue, ``G1`` skew. False with fluid-dynamic bearings (their ``K_b(Omega)``,
    ``C_b(Omega)`` are not symmetric) and whenever a check fails: then the eigenvalues must decide."""
    if model.fluid is not None:
        return False
    m, d, g1, k0, k2 = model.M, model.D, model.G1, model.K0, model.K2
    if not (np.array_equal(m, m.T) and np.array_equal(d, d.T) and np.array_equal(g1, -g1.T)
            and np.array_equal(k0, k0.T) and np.array_equal(k2, k2.T)):
        return False
    if np.linalg.eigvalsh(d)[0] < 0.0:
        return False
    sq = np.square(np.atleast_1d(np.asarray(speeds_rad_s, dtype=float)))
    try:
        for a in (m, k0 + float(sq.min()) * k2, k0 + float(sq.max()) * k2):
            np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        return False
    return True


def critical_speed_rad_s(model: SpindleModel) -> float:
    """The least speed [rad/s] at which ``K0 + Omega^2 K2`` stops being positive definite: the disks'
    critical speed, where a backward travelling wave stands still in the ground frame (eq. 21's
    centrifugal ``-n^2 Omega^2 m`` cancels the wave's stiffness) and, with ball bearings, the lowest speed
    at which a mode can grow (module notes). The least positive real ``s`` of ``K0 v = -s K2 v``, as
    ``sqrt(s)``; ``inf`` when no ``s > 0`` makes the stiffness singular."""
    s = scipy.linalg.eigvals(model.K0, -model.K2)
    s = s[np.isfinite(s) & (np.abs(s.imag) <= 1e-9 * np.abs(s)) & (s.real > 0.0)].real
    return float(np.sqrt(s.min())) if s.size else float("inf")


def damping_ratio_of_log_decrement(log_decrement: float) -> float:
    """``zeta = delta / sqrt(4 pi^2 + delta^2)``, the inverse of ``delta = 2 pi zeta / sqrt(1 - zeta^2)``."""
    return float(log_decrement / np.sqrt(4.0 * np.pi**2 + log_decrement**2))


def crossing_target(zeta_stable: float, threshold: float) -> float:
    """The damping ratio an edge of instability is placed at: 0 (``Re(lambda) = 0``) when the stability
    threshold is :data:`~hdd_spindle_sim.solve.modal.UNSTABLE_DAMPING_RATIO` and the stable side's least
    damping ratio ``zeta_stable`` is not negative, else ``threshold`` itself (a margin, or a marginal side)."""
    return 0.0 if threshold == UNSTABLE_DAMPING_RATIO and zeta_stable >= 0.0 else threshold


def least_damping_on_grid(model: SpindleModel, speeds_rad_s: npt.ArrayLike,
                          hub_damping_margin: float = 0.0) -> np.ndarray:
    """:func:`least_damping_at` at each speed of ``speeds_rad_s``: ``(n_speeds,)``."""
    return np.array([least_damping_at(model, float(w), hub_damping_margin)[0] for w in np.atleast_1d(speeds_rad_s)])


def damping_crossing(model: SpindleModel, a_rad_s: float, b_rad_s: float, zeta: float,
                     hub_damping_margin: float = 0.0) -> float:
    """The speed between ``a_rad_s`` and ``b_rad_s`` at which :func:`least_damping_at` equals ``zeta``
    (Brent's method; it minus ``zeta`` changes sign between them)."""
    import scipy.optimize   # here, not at import (about 0.4 s): few callers need a crossing

    return float(scipy.optimize.brentq(lambda w: least_damping_at(model, w, hub_damping_margin)[0] - zeta,
                                       a_rad_s, b_rad_s, xtol=1e-12 * max(abs(a_rad_s), abs(b_rad_s)), rtol=1e-13))
