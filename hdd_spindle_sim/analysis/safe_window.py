"""Safe operating window: spindle speeds at which no bearing defect line meets a mode it can excite.

Yang & Chen (2002, Sec. 6.2) define the window as the speed range in which "the spindle system
vibration modes will not interact with the ball-bearing defect frequencies" and read 6800-7600 rpm
off their Fig. 9/10 (Example 2). Here the window is computed, not read:

* **Lines**: the defect frequencies of eq. 22-28 (:func:`~hdd_spindle_sim.model.bearings.defect_frequencies`),
  with harmonics ``k f``, ``k = 1..n_harmonics``; each is proportional to the speed.
* **Excitable modes**: a bearing defect loads the spindle through the wavy bearing's contact force,
  the generalised forces ``B = waviness_directions(model)`` (``F_x, F_y, F_z`` at the bearing; eq.
  29-31). Mode ``k`` responds to a force ``f`` through its modal force ``w_k^H [0; M^-1 f]``
  (``w_k`` the left eigenvector of the state matrix, ``w_k^H v_k = 1``). Its **excitability** is
  the largest modal force a unit bearing force can produce, relative to the largest any unit force
  can produce, with force size measured by ``f^T M^-1 f``::

      e_k = || a_k B (B^T M^-1 B)^(-1/2) || / sqrt(a_k M a_k^H),    a_k = w_k[n:]^H M^-1      (1)

  so ``0 <= e_k <= 1``, independent of the eigenvector scaling and of the damping. A mode is
  excitable when ``e_k >= excitability_threshold``. For the paper's examples the balanced modes
  and every ``n >= 2`` mode have ``e_k ~ 1e-15`` (they exert no force or moment on the hub), the
  unbalanced (0,0)/(0,1) modes ``e_k ~ 1e-2`` and the rigid-body modes ``e_k ~ 0.7-1``: which
  modes count is decided by the physics (docs/design.md, selectivity), never by the label text.
* **Interaction**: line ``i`` and excitable mode ``k`` interact at speed ``Omega`` when
  ``|f_i(Omega) - f_k(Omega)| <= margin``, with ``margin = margin_hz`` or
  ``margin_fraction * f_k``. The window is the set of grid speeds with no interaction (boundaries
  refined by linear interpolation of the closest distance between grid points); a **crossing** is a
  sign change of ``f_i - f_k`` along one mode's branch, located by linear interpolation.
* **Stability** (fluid-dynamic bearings): a speed at which a mode grows (damping ratio below
  :data:`~hdd_spindle_sim.solve.modal.UNSTABLE_DAMPING_RATIO`, any eigenvalue of the state matrix) or,
  with ``min_log_decrement`` > 0, at which a hub mode's (lateral, rocking, axial: hub energy fraction
  > 0.5, the modes the bearings carry; the disks' own modes keep their modal damping whatever the
  bearings) logarithmic decrement falls below it is unsafe however far the lines are: the unsafe speed ranges are taken out of the safe ones, their
  edges found by Brent's method on the least damping ratio (continuous in speed), and each is given
  with its reason and the least damped mode (:class:`StabilityLimit`). A passive model makes no mode
  grow (:func:`~hdd_spindle_sim.solve.stability.is_passive`: ``K(Omega)`` symmetric positive definite
  over the grid, ``D`` symmetric positive semi-definite, ``G1`` skew), and ``min_log_decrement``
  applies only to fluid-dynamic bearings (0 with ball bearings, ``bearings.min_log_decrement``), so
  without a margin the rule is not solved for a passive model: it could take nothing out
  (``stability_deficit`` is then empty). Ball bearings are passive below the disks' critical speed;
  above it the rule finds the growing backward wave. Fluid-dynamic bearings have no defect lines, so
  their window is the stability rule alone.
* **Mode nodes** (``mode_nodes=N``, for many evaluations, e.g. a tolerance study): the modes are
  solved at ``N`` evenly spaced speeds only, and each excitable branch is interpolated onto the grid
  by a cubic spline in speed (the branches are smooth: spin stiffening and the ``+/- n Omega`` shift
  of eq. 21); the lines are exact. The window is then decided on the grid as above, and its edges
  and the crossings are located by root-finding (Brent) on the interpolated clearance and
  ``f_i - f_k`` between the bracketing grid points instead of by linear interpolation.
  bench/bench_study.py measures cost and accuracy against the dense grid.

Reference: J.P. Yang, S.X. Chen, Computers & Structures 80 (2002) 1409-1418, Sec. 6.2, eq. 22-31.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import numpy.typing as npt
import scipy.linalg

from hdd_spindle_sim.analysis.mode_tracking import eigenvalue_clusters, modal_projection
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.bearings import defect_frequencies, waviness_directions
from hdd_spindle_sim.model.spindle import SpindleModel
from hdd_spindle_sim.solve.modal import UNSTABLE_DAMPING_RATIO
from hdd_spindle_sim.solve.stability import (crossing_target, damping_crossing, damping_ratio_of_log_decrement,
                                             is_passive, least_damped_mode, least_damping_at,
                                             least_damping_on_grid)
from hdd_spindle_sim.units import rad_s_to_rpm

__all__ = ["Excitability", "bearing_excitability", "Crossing", "SafeWindow", "StabilityLimit", "safe_operating_window",
           "stability_limits", "true_runs"]

PAPER_LINES = ("outer_backward", "outer_forward", "ball_backward", "ball_forward")


@dataclass(frozen=True, eq=False)
class Excitability:
    """Excitability (eq. 1 of the module notes) of each mode cluster at one speed.

    ``frequency_hz``, ``damping_ratio``, ``labels`` describe the cluster's first mode; ``excitability``
    is the root-sum-square over the cluster (clipped to 1), so it does not depend on the basis the
    eigensolver picks inside a degenerate cluster.
    """

    speed_rad_s: float
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    labels: tuple[str, ...]
    excitability: np.ndarray


def bearing_excitability(model: SpindleModel, speed_rad_s: float, *, forces: npt.ArrayLike | None = None,
                         max_frequency_hz: float | None = None) -> Excitability:
    """Return how strongly the bearing forces (or ``forces``) can excite each mode (module notes, eq. 1).

    Parameters
    ----------
    model : SpindleModel
    speed_rad_s : float [rad/s]
    forces : (n_dof, n_in) array_like, optional
        Generalised force directions; default ``waviness_directions(model)``.
    max_frequency_hz : float, optional

    Returns
    -------
    Excitability
    """
    b = waviness_directions(model) if forces is None else np.asarray(forces, dtype=float).reshape(model.n_dof, -1)
    proj = modal_projection(model, speed_rad_s, max_frequency_hz=max_frequency_hz)
    md = proj.modes
    m_inv = proj.m_inv
    n = model.n_dof
    a = proj.left[:, n:] @ m_inv                                    # (n_modes, n_dof): modal force per unit f
    gram = b.T @ m_inv @ b
    g_inv_half = np.real(scipy.linalg.sqrtm(np.linalg.pinv(gram)))
    along_b = np.linalg.norm(a @ b @ g_inv_half, axis=1)
    total = np.sqrt(np.maximum(np.real(np.einsum("ki,ij,kj->k", a, model.M, np.conj(a))), 1e-300))
    e = along_b / total
    clusters = eigenvalue_clusters(md.eigenvalues)
    first = np.array([c[0] for c in clusters], dtype=np.int64)
    e_c = np.array([min(1.0, float(np.sqrt(np.sum(e[c] ** 2)))) for c in clusters])
    return Excitability(speed_rad_s=float(speed_rad_s), frequency_hz=md.frequency_hz[first],
                        damping_ratio=md.damping_ratio[first], labels=tuple(md.labels[i] for i in first),
                        excitability=e_c)


@dataclass(frozen=True)
class Crossing:
    """A defect line meeting an excitable mode: speed [rpm], line, mode label, frequency [Hz] there."""

    speed_rpm: float
    line_name: str
    mode_label: str
    frequency_hz: float


@dataclass(frozen=True)
class StabilityLimit:
    """A speed range [rpm] made unsafe by the stability rule (module notes): ``reason`` is ``"unstable"``
    (a mode grows somewhere in it) or ``"log decrement below M"`` (a hub mode: lateral, rocking or
    axial); ``mode_label`` the mode that crosses the limit at the range's start, and
    ``least_log_decrement`` the decrement of the mode furthest inside the limit on the grid speeds
    inside (``-inf``: a real positive eigenvalue, a divergence)."""

    start_rpm: float
    stop_rpm: float
    reason: str
    mode_label: str
    least_log_decrement: float


@dataclass(frozen=True, eq=False)
class SafeWindow:
    """Result of :func:`safe_operating_window`.

    Attributes
    ----------
    safe_ranges_rpm : list of (float, float)
        Maximal speed ranges ``(start, stop)`` [rpm] without interaction, ascending.
    crossings : list of Crossing
        Every crossing of a line with an excitable mode inside the speed grid, by speed.
    speed_rad_s : (n_speeds,) ndarray [rad/s]
        The speed grid.
    clearance_hz : (n_speeds,) ndarray [Hz]
        ``min_{i,k} (|f_i - f_k| - margin_k)`` at each grid speed; ``>= 0`` is safe.
    excitable_labels : tuple of str
        Labels of every mode found excitable somewhere on the grid (for reports).
    margin_description : str
        The margin used, e.g. ``"margin_hz=10"``.
    node_speed_rad_s : (n_nodes,) ndarray [rad/s]
        Speeds at which the modes were solved (the grid itself unless ``mode_nodes`` was given).
    branch_frequency_hz : dict of str to (n_nodes,) ndarray [Hz]
        Each excitable branch at the node speeds (NaN where the mode is not excitable), keyed by its
        label, with `` #2``, `` #3`` ... for the second, third mode of one label.
    stability_deficit : (n_speeds,) or (0,) ndarray
        At each grid speed the least damping ratio of every mode and, with a margin, of the hub modes
        minus the margin's damping ratio, whichever is lower (negative: unsafe). Empty when the rule was
        not solved: no margin and a passive model (module notes, "Stability"), nothing to take out.
    stability_limits : list of StabilityLimit
        The speed ranges the stability rule takes out of the window, ascending.
    min_log_decrement : float
        The stability margin used (0: only growing modes are unsafe).
    """

    safe_ranges_rpm: list[tuple[float, float]]
    crossings: list[Crossing]
    speed_rad_s: np.ndarray
    clearance_hz: np.ndarray
    excitable_labels: tuple[str, ...] = field(default=())
    margin_description: str = ""
    node_speed_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    branch_frequency_hz: dict[str, np.ndarray] = field(default_factory=dict)
    stability_deficit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stability_limits: list[StabilityLimit] = field(default_factory=list)
    min_log_decrement: float = 0.0

    def widest_range_rpm(self) -> tuple[float, float] | None:
        """The widest safe range, or None when there is none."""
        if not self.safe_ranges_rpm:
            return None
        return max(self.safe_ranges_rpm, key=lambda r: r[1] - r[0])


def _zero_crossing(x0: float, x1: float, g0: float, g1: float) -> float:
    return x0 if g1 == g0 else x0 + (x1 - x0) * g0 / (g0 - g1)


def _branches(exc: list[Excitability], threshold: float) -> dict[tuple[str, int], np.ndarray]:
    """Frequencies ``(n_speeds,)`` of each excitable branch, keyed ``(label, rank within label)``; NaN gaps."""
    n = len(exc)
    out: dict[tuple[str, int], np.ndarray] = {}
    for s, e in enumerate(exc):
        rank: dict[str, int] = {}
        for f, lab, ek in zip(e.frequency_hz, e.labels, e.excitability):
            if ek < threshold:
                continue
            r = rank.get(lab, 0)
            rank[lab] = r + 1
            out.setdefault((lab, r), np.full(n, np.nan))[s] = f
    return out


def true_runs(mask: npt.ArrayLike) -> list[tuple[int, int]]:
    """``(first, last)`` indices of each maximal run of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _branch_interpolant(x: np.ndarray, f: np.ndarray):
    """Cubic spline through the finite runs of ``f(x)``; NaN outside them (a run of one node is dropped)."""
    import scipy.interpolate   # here, not at import (scipy.optimize with it, about 0.4 s): the .rrd export has none

    runs = [(x[j], x[e], scipy.interpolate.CubicSpline(x[j:e + 1], f[j:e + 1]))
            for j, e in true_runs(np.isfinite(f)) if e > j]

    def value(s: npt.ArrayLike) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        out = np.full(s.shape, np.nan)
        for a, b, spline in runs:
            inside = (s >= a) & (s <= b)
            out[inside] = spline(s[inside])
        return out

    return value


def _brent(fn, a: float, b: float, fa: float, fb: float) -> float:
    """Root of ``fn`` in ``[a, b]`` (``fa``, ``fb`` of opposite sign or zero) to 1e-9 of the interval."""
    if fa == 0:
        return a
    if fb == 0:
        return b
    import scipy.optimize

    return float(scipy.optimize.brentq(fn, a, b, xtol=1e-9 * abs(b - a), rtol=1e-14))


def safe_operating_window(model: SpindleModel, speeds_rad_s: npt.ArrayLike, *,
                          lines: tuple[str, ...] | None = PAPER_LINES, n_harmonics: int = 1,
                          margin_hz: float | None = None, margin_fraction: float | None = None,
                          excitability_threshold: float = 1e-6, forces: npt.ArrayLike | None = None,
                          max_frequency_hz: float | None = None, mode_nodes: int | None = None,
                          min_log_decrement: float | None = None) -> SafeWindow:
    """Find the speeds at which no bearing defect line interacts with a bearing-excitable mode.

    Parameters
    ----------
    model : SpindleModel
    speeds_rad_s : (n_speeds,) array_like [rad/s]
        Ascending speed grid; the window is resolved to this grid (boundaries interpolated).
    lines : tuple of str, optional
        Defect line names of :meth:`~hdd_spindle_sim.model.bearings.DefectFrequencies.lines`;
        default the paper's four.
    n_harmonics : int, optional
        Harmonics ``k f``, ``k = 1..n_harmonics``, of each line.
    margin_hz : float, optional
        Interaction band half width [Hz]. Exactly one of ``margin_hz`` and ``margin_fraction``.
    margin_fraction : float, optional
        Half width as a fraction of the mode frequency.
    excitability_threshold : float, optional
        Modes with excitability (module notes, eq. 1) below this are ignored.
    forces : (n_dof, n_in) array_like, optional
        Excitation directions; default the wavy bearing's ``waviness_directions(model)``.
    max_frequency_hz : float, optional
        Highest mode considered; default 1.5 times the highest line frequency on the grid.
    mode_nodes : int, optional
        Solve the modes at this many evenly spaced speeds (first to last grid speed) and interpolate
        the branches (module notes, "Mode nodes"); default: at every grid speed.
    min_log_decrement : float, optional
        Stability margin (module notes, "Stability"); default the model config's
        (``bearings.fdb.min_log_decrement`` with fluid-dynamic bearings, 0 with ball bearings).

    Returns
    -------
    SafeWindow

    Raises
    ------
    ConfigError
        Both or neither margin, a negative margin, fewer than 2 or non-ascending speeds, fewer
        than 4 mode nodes.
    """
    speeds = _checked_speeds(speeds_rad_s, n_harmonics=n_harmonics, margin_hz=margin_hz,
                             margin_fraction=margin_fraction, excitability_threshold=excitability_threshold,
                             mode_nodes=mode_nodes)
    bearing = model.config.bearings
    margin_log_decrement = bearing.min_log_decrement if min_log_decrement is None else float(min_log_decrement)
    if bearing.type != "ball":      # no balls, no defect lines: the stability rule alone
        return _with_stability_rule(_whole_range(speeds), model, margin_log_decrement)
    line_names, line_rate = line_rates(bearing, lines, n_harmonics)
    f_lines = np.outer(speeds, line_rate)                                              # (n_speeds, n_lines)
    if max_frequency_hz is None:
        max_frequency_hz = default_max_frequency_hz(f_lines, margin_hz)
    nodes = mode_node_speeds(speeds, mode_nodes)
    exc = [bearing_excitability(model, float(s), forces=forces, max_frequency_hz=max_frequency_hz) for s in nodes]
    node_branches = _branches(exc, excitability_threshold)
    if mode_nodes is None:
        splines = None
        branches = node_branches
    else:
        splines = {key: _branch_interpolant(nodes, f) for key, f in node_branches.items()}
        branches = {key: fn(speeds) for key, fn in splines.items()}
    rpm = np.asarray(rad_s_to_rpm(speeds))
    clearance = np.full(len(speeds), np.inf)
    crossings: list[Crossing] = []
    for key, f_mode in branches.items():
        label = key[0]
        margin = np.full(len(speeds), margin_hz) if margin_hz is not None else margin_fraction * f_mode
        for i, name in enumerate(line_names):
            diff = f_lines[:, i] - f_mode
            clearance = np.fmin(clearance, np.abs(diff) - margin)
            with np.errstate(invalid="ignore"):
                change = np.isfinite(diff[:-1]) & np.isfinite(diff[1:]) & (
                    (diff[:-1] == 0) | (diff[:-1] * diff[1:] < 0))
            for s in np.flatnonzero(change):
                d0, d1 = diff[s], diff[s + 1]
                if splines is None:
                    x = _zero_crossing(rpm[s], rpm[s + 1], d0, d1)
                    fx = f_mode[s] + (f_mode[s + 1] - f_mode[s]) * (x - rpm[s]) / (rpm[s + 1] - rpm[s])
                else:
                    spline, rate = splines[key], line_rate[i]
                    xs = _brent(lambda v: rate * v - float(spline(v)), speeds[s], speeds[s + 1], d0, d1)
                    x, fx = float(rad_s_to_rpm(xs)), float(spline(xs))
                crossings.append(Crossing(speed_rpm=float(x), line_name=name, mode_label=label,
                                          frequency_hz=float(fx)))

    def clearance_at(v: float) -> float:
        """Interpolated clearance [Hz] at speed ``v`` [rad/s] (mode-node path only)."""
        c = np.inf
        for key, spline in splines.items():
            f = float(spline(v))
            m = margin_hz if margin_hz is not None else margin_fraction * f
            c = np.fmin(c, np.min(np.abs(line_rate * v - f)) - m)
        return float(c)

    def edge(s0: int, s1: int) -> float:
        if splines is None:
            return _zero_crossing(rpm[s0], rpm[s1], clearance[s0], clearance[s1])
        return float(rad_s_to_rpm(_brent(clearance_at, speeds[s0], speeds[s1], clearance[s0], clearance[s1])))
    window = window_from_grid(speeds, clearance, crossings, edge, node_branches, nodes, margin_hz, margin_fraction)
    return _with_stability_rule(window, model, margin_log_decrement)


def _checked_speeds(speeds_rad_s: npt.ArrayLike, *, n_harmonics: int, margin_hz: float | None,
                    margin_fraction: float | None, excitability_threshold: float,
                    mode_nodes: int | None) -> np.ndarray:
    """The speed grid [rad/s] as an array, once the window's arguments are checked (ConfigError otherwise,
    as :func:`safe_operating_window` lists)."""
    if (margin_hz is None) == (margin_fraction is None):
        raise ConfigError(f"margin_hz={margin_hz!r}, margin_fraction={margin_fraction!r}: give exactly one")
    margin_value = margin_hz if margin_hz is not None else margin_fraction
    if not (np.isfinite(margin_value) and margin_value >= 0):
        name = "margin_hz" if margin_hz is not None else "margin_fraction"
        raise ConfigError(f"{name}={margin_value!r}: must be a finite number >= 0")
    if int(n_harmonics) != n_harmonics or not 1 <= n_harmonics <= 10:
        raise ConfigError(f"n_harmonics={n_harmonics!r}: must be an integer in [1, 10]")
    if not (np.isfinite(excitability_threshold) and 0 < excitability_threshold <= 1):
        raise ConfigError(f"excitability_threshold={excitability_threshold!r}: must be in (0, 1]")
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    if len(speeds) < 2 or np.any(np.diff(speeds) <= 0):
        raise ConfigError(f"speeds_rad_s: {len(speeds)} speeds; need >= 2, strictly ascending")
    if mode_nodes is not None and (int(mode_nodes) != mode_nodes or mode_nodes < 4):
        raise ConfigError(f"mode_nodes={mode_nodes!r}: must be a whole number >= 4")
    return speeds


def line_rates(bearing, lines: tuple[str, ...] | None, n_harmonics: int) -> tuple[list[str], np.ndarray]:
    """Names of the defect lines and their frequencies per unit speed [Hz per rad/s]: every line is
    proportional to the speed (eq. 22-28), so ``np.outer(speeds, rates)`` is the lines on a grid."""
    unit = defect_frequencies(bearing, 1.0).lines(lines, int(n_harmonics))
    return [ln.name for ln in unit], np.array([ln.frequency_hz for ln in unit])


def default_max_frequency_hz(f_lines: np.ndarray, margin_hz: float | None) -> float:
    """The highest mode a window considers by default: 1.5 times the highest line on the grid (plus the margin)."""
    return 1.5 * float(np.max(f_lines)) + (margin_hz or 0.0)


def mode_node_speeds(speeds: np.ndarray, mode_nodes: int | None) -> np.ndarray:
    """Where the modes are solved: every grid speed, or ``mode_nodes`` evenly spaced ones (module notes)."""
    return speeds if mode_nodes is None else np.linspace(speeds[0], speeds[-1], int(mode_nodes))


def window_from_grid(speeds: np.ndarray, clearance: np.ndarray, crossings: list[Crossing],
                     edge: Callable[[int, int], float], node_branches: dict[tuple[str, int], np.ndarray],
                     nodes: np.ndarray, margin_hz: float | None, margin_fraction: float | None) -> SafeWindow:
    """The :class:`SafeWindow` from the clearance on the grid, the crossings and ``edge(s0, s1)``, the edge
    [rpm] between grid points ``s0`` and ``s1 = s0 + 1`` where the clearance changes sign."""
    rpm = np.asarray(rad_s_to_rpm(speeds))
    crossings.sort(key=lambda c: c.speed_rpm)
    safe = clearance >= 0
    ranges: list[tuple[float, float]] = []
    for s, e in true_runs(safe):
        start = rpm[s] if s == 0 else edge(s - 1, s)
        stop = rpm[e] if e == len(speeds) - 1 else edge(e, e + 1)
        ranges.append((float(start), float(stop)))
    # a crossing between two safe grid points (grid coarser than the margin band) still breaks a range
    for c in crossings:
        for k, (a, b) in enumerate(ranges):
            if a < c.speed_rpm < b:
                ranges[k:k + 1] = [(a, c.speed_rpm), (c.speed_rpm, b)]
                break
    labels = tuple(sorted({lab for lab, _ in node_branches}))
    desc = f"margin_hz={margin_hz:g}" if margin_hz is not None else f"margin_fraction={margin_fraction:g}"
    named = {(lab if r == 0 else f"{lab} #{r + 1}"): f for (lab, r), f in node_branches.items()}
    return SafeWindow(safe_ranges_rpm=ranges, crossings=crossings, speed_rad_s=speeds, clearance_hz=clearance,
                      excitable_labels=labels, margin_description=desc, node_speed_rad_s=nodes,
                      branch_frequency_hz=named)


def _whole_range(speeds: np.ndarray) -> SafeWindow:
    """The window of a spindle without defect lines before the stability rule: every grid speed is safe."""
    rpm = np.asarray(rad_s_to_rpm(speeds))
    desc = "stability rule only (fluid-dynamic bearings: no defect lines)"
    return SafeWindow(safe_ranges_rpm=[(float(rpm[0]), float(rpm[-1]))], crossings=[], speed_rad_s=speeds,
                      clearance_hz=np.full(len(speeds), np.inf), margin_description=desc, node_speed_rad_s=speeds)


def stability_limits(model: SpindleModel, speeds_rad_s: npt.ArrayLike,
                     min_log_decrement: float = 0.0) -> tuple[np.ndarray, list[StabilityLimit]]:
    """The stability deficit at each grid speed (:func:`~hdd_spindle_sim.solve.stability.stability_deficit`
    with the margin's damping ratio; negative: unsafe) and the speed ranges the stability rule makes unsafe (module notes, "Stability"), their edges refined
    between grid speeds by Brent's method."""
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    margin = damping_ratio_of_log_decrement(min_log_decrement) if min_log_decrement > 0 else 0.0
    deficit = least_damping_on_grid(model, speeds, margin)
    threshold = UNSTABLE_DAMPING_RATIO if margin == 0.0 else 0.0
    limits = []
    for first, last in true_runs(deficit < threshold):
        start, stop = speeds[first], speeds[last]
        if first > 0:
            start = damping_crossing(model, speeds[first - 1], speeds[first],
                                     crossing_target(deficit[first - 1], threshold), margin)
        if last < len(speeds) - 1:
            stop = damping_crossing(model, speeds[last], speeds[last + 1],
                                    crossing_target(deficit[last + 1], threshold), margin)
        run = slice(first, last + 1)
        grows = bool(np.any(least_damping_on_grid(model, speeds[run]) < UNSTABLE_DAMPING_RATIO)) if margin else True
        label, _ = least_damped_mode(model, float(start), margin)       # the mode that crosses into the range
        reason = "unstable" if grows else f"log decrement below {min_log_decrement:g}"
        _, lam = least_damping_at(model, float(speeds[first + int(np.argmin(deficit[run]))]), margin)
        worst = -2 * np.pi * lam.real / lam.imag if lam.imag > 0 else (-np.inf if lam.real > 0 else np.inf)
        limits.append(StabilityLimit(start_rpm=float(rad_s_to_rpm(start)), stop_rpm=float(rad_s_to_rpm(stop)),
                                     reason=reason, mode_label=label, least_log_decrement=float(worst)))
    return deficit, limits


def _with_stability_rule(window: SafeWindow, model: SpindleModel, min_log_decrement: float) -> SafeWindow:
    """``window`` with the stability rule's unsafe ranges taken out of its safe ranges (module notes); the
    window as it is when there is no margin and the model is passive (no mode can grow)."""
    if min_log_decrement == 0.0 and is_passive(model, window.speed_rad_s):
        return dataclasses.replace(window, min_log_decrement=0.0)
    deficit, limits = stability_limits(model, window.speed_rad_s, min_log_decrement)
    ranges = list(window.safe_ranges_rpm)
    for lim in limits:
        kept = []
        for a, b in ranges:
            if a < lim.start_rpm:
                kept.append((a, min(b, lim.start_rpm)))
            if b > lim.stop_rpm:
                kept.append((max(a, lim.stop_rpm), b))
        ranges = [(a, b) for a, b in kept if b > a]
    return dataclasses.replace(window, safe_ranges_rpm=ranges, stability_deficit=deficit, stability_limits=limits,
                               min_log_decrement=float(min_log_decrement))
