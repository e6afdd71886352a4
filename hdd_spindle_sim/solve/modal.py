"""Complex modes of the spinning spindle at one speed, with engineering labels.

The ground-frame system ``M p'' + (Omega G1 + D + C_b) p' + K(Omega) p = 0`` is solved as the state-space
eigenproblem ``A x = lambda x`` (``x = [p; p']``). Each mode with ``Im(lambda) > 0`` is reported with its
damped frequency ``Im(lambda) / 2 pi``, damping ratio ``zeta = -Re(lambda) / |lambda|``, logarithmic
decrement ``delta = -2 pi Re(lambda) / Im(lambda)`` (the log of the ratio of two successive peaks of the
free response; ``delta = 2 pi zeta / sqrt(1 - zeta^2)``) and a label built from where its energy sits
(``Re(v_g^H M_gg v_g)`` for groups ``g`` of coordinates):

- hub-dominated: ``lateral``, ``rocking`` or ``axial`` (rigid spindle on its bearings), with the
  ground-frame whirl direction for lateral and rocking when spinning (at rest forward and backward
  whirl coincide, so the pair has none);
- disk-dominated: the clamped-mode family ``(p, n)`` (nodal circles, nodal diameters); for ``n <= 1``
  and several disks, ``unbalanced`` (all disks in phase: couples with the hub) or ``balanced``
  (disks against each other: no net force or moment on the hub), Yang & Chen Sec. 6.1 and
  Shen & Ku, J. Appl. Mech. 64 (1997) 165-174; for ``n >= 1`` ``forward`` / ``backward``, the travel
  direction of the wave *relative to the disk*: a backward wave appears in the ground frame at
  ``f_rot - n f_spin`` (peaks D1, E1 of Fig. 7) and a forward one at ``f_rot + n f_spin``.

Stability: with ball bearings ``D`` is symmetric and positive semi-definite and ``G1`` skew, so no mode
grows. Fluid-dynamic bearings' cross-coupled stiffness (``K_b`` not symmetric) feeds energy into
forward whirl: a mode whose damping ratio falls below :data:`UNSTABLE_DAMPING_RATIO` grows (``zeta < 0``,
``delta < 0``); :mod:`.stability` finds the least damped eigenvalue of all ``2 n`` (also those above a
``max_frequency_hz`` and real ones: a real positive eigenvalue is a static divergence) and the onset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ..model.spindle import TX, TY, X, Y, Z, SpindleModel
from ..units import TWO_PI

STANDING_TOLERANCE = 0.05  # below this share of travelling-wave content a mode has no direction
#: A mode with a damping ratio below this grows: far below the round-off of a conservative system's
#: eigenvalues (|zeta| < 1e-11 for the paper's undamped spindle), far above any physical margin.
UNSTABLE_DAMPING_RATIO = -1e-8


@dataclass(frozen=True)
class Modes:
    """Modes of ``model`` at ``speed_rad_s``, ascending in frequency.

    ``frequency_hz`` is the damped frequency ``Im(lambda) / 2 pi``; ``damping_ratio`` and
    ``log_decrement`` are negative for a growing mode (module docstring). ``shapes`` is
    ``(n_dof, n_modes)`` complex (displacement part of the eigenvectors, unit M-norm);
    ``hub_energy_fraction`` the share of the mode's ``v^H M v`` in the hub coordinates.
    """

    speed_rad_s: float
    eigenvalues: npt.NDArray[np.complex128]
    frequency_hz: npt.NDArray[np.float64]
    damping_ratio: npt.NDArray[np.float64]
    shapes: npt.NDArray[np.complex128]
    labels: tuple[str, ...]
    family: tuple[str, ...]
    group: tuple[str, ...]
    direction: tuple[str, ...]
    hub_energy_fraction: npt.NDArray[np.float64]
    log_decrement: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.frequency_hz)

    def find(self, label: str) -> npt.NDArray[np.int64]:
        """Indices of the modes whose label is exactly ``label``."""
        return np.array([i for i, lab in enumerate(self.labels) if lab == label], dtype=np.int64)


def _energies(v: np.ndarray, m: np.ndarray, idx: list[int]) -> np.ndarray:
    """``Re(v_g^H M_gg v_g)`` of the coordinates ``idx`` for every column of ``v``."""
    if not idx:
        return np.zeros(v.shape[1])
    sub = v[idx]
    return np.real(np.sum(np.conj(sub) * (m[np.ix_(idx, idx)] @ sub), axis=0))


def _direction_relative_to_disk(travel: float, omega: float, n: int, speed: float) -> str:
    """Forward/backward of a ground-frame wave ``cos(n theta - travel |omega| t)`` relative to the disk."""
    return "forward" if travel * omega / n - speed > 0 else "backward"


def _whirl(x: complex, y: complex) -> float:
    """``Im(conj(x) y)``: negative for a forward (counter-clockwise seen from +z) whirl of ``(x, y)``."""
    return float(np.imag(np.conj(x) * y))


def family_groups(model: SpindleModel) -> dict[tuple[int, int], list]:
    """The mode families of every disk grouped by ``(p, n)``, in the model's order."""
    by_family: dict[tuple[int, int], list] = {}
    for fam in model.families:
        by_family.setdefault((fam.n_circles, fam.n_diameters), []).append(fam)
    return by_family


def family_coordinates(families: list) -> list[int]:
    """The coordinates (cos, then sin where there is one) of ``families``."""
    return [i for f in families for i in (f.cos_index, f.sin_index) if i is not None]


def label_modes(model: SpindleModel, shapes: np.ndarray, omegas: np.ndarray,
                speed_rad_s: float) -> list[tuple[str, str, str, str, float]]:
    """``(label, family, group, direction, hub_fraction)`` of each mode shape (columns of ``shapes``)."""
    m = model.M
    total = np.maximum(_energies(shapes, m, list(range(model.n_dof))), 1e-300)
    hub_frac = _energies(shapes, m, list(model.hub_dofs)) / total
    full_hub = len(model.hub_dofs) == 5
    if full_hub:
        rigid = {"lateral": _energies(shapes, m, [X, Y]), "rocking": _energies(shapes, m, [TX, TY]),
                 "axial": _energies(shapes, m, [Z])}
    by_family = family_groups(model)
    keys = list(by_family)
    fam_energy = np.array([_energies(shapes, m, family_coordinates(by_family[key])) for key in keys])
    out = []
    for k in range(shapes.shape[1]):
        v, omega = shapes[:, k], float(omegas[k])
        if hub_frac[k] > 0.5 and full_hub:
            family = max(rigid, key=lambda name: rigid[name][k])
            if family == "axial":
                out.append(("axial", "axial", "", "", hub_frac[k]))
                continue
            whirl = _whirl(v[X], v[Y]) * m[X, X] + _whirl(v[TX], v[TY]) * m[TX, TX]
            size = (abs(v[X]) ** 2 + abs(v[Y]) ** 2) * m[X, X] + (abs(v[TX]) ** 2 + abs(v[TY]) ** 2) * m[TX, TX]
            # at rest the forward and backward whirls coincide (no gyroscopic split): no direction
            standing = speed_rad_s == 0.0 or abs(whirl) < STANDING_TOLERANCE * size
            direction = "" if standing else ("forward" if whirl < 0 else "backward")
            out.append((f"{family} {direction}".strip(), family, "", direction, hub_frac[k]))
            continue
        p, n = keys[int(np.argmax(fam_energy[:, k]))]
        fams = by_family[(p, n)]
        group = ""
        cos = np.array([v[f.cos_index] for f in fams])
        sin = np.array([v[f.sin_index] for f in fams]) if n >= 1 else np.zeros_like(cos)
        if n <= 1 and len(fams) > 1:
            in_phase = (abs(cos.sum()) ** 2 + abs(sin.sum()) ** 2) / (
                len(fams) * np.sum(abs(cos) ** 2 + abs(sin) ** 2) + 1e-300)
            group = "unbalanced" if in_phase > 0.5 else "balanced"
        direction = ""
        if n >= 1 and speed_rad_s != 0.0:
            spin = float(np.sum(np.imag(np.conj(cos) * sin)))
            if abs(spin) >= STANDING_TOLERANCE * float(np.sum(abs(cos) ** 2 + abs(sin) ** 2)):
                travel = -1.0 if spin > 0 else 1.0        # sin = -i cos is a wave travelling towards +theta
                direction = _direction_relative_to_disk(travel, omega, n, speed_rad_s)
        family = f"({p},{n})"
        out.append((" ".join(x for x in (family, group, direction) if x), family, group, direction, hub_frac[k]))
    return out


def _degenerate_runs(eigenvalues: np.ndarray, rtol: float = 1e-9) -> list[range]:
    """Runs of modes (ascending in frequency) whose eigenvalues are within ``rtol`` of the run's first."""
    lam = np.asarray(eigenvalues)
    runs, k = [], 0
    while k < len(lam):
        j = k
        while j + 1 < len(lam) and abs(lam[j + 1] - lam[k]) <= rtol * abs(lam[k]):
            j += 1
        runs.append(range(k, j + 1))
        k = j + 1
    return runs


def _undirect_degenerate(info: list[tuple], runs: list[range]) -> list[tuple]:
    """Drop the direction of modes in a degenerate cluster (``runs``: :func:`_degenerate_runs`, positions
    in ``info``) whose members disagree on it.

    A forward and a backward whirl with one eigenvalue (e.g. the lateral pair of a centred stack on ball
    bearings, which no gyroscopic term splits) can mix into any combination, so no direction is
    meaningful for them. Cross-coupled fluid journals give the forward and backward whirl the same
    frequency but different damping: distinct eigenvalues, each with its direction.
    """
    info = list(info)
    for cluster in runs:
        by_family: dict[str, set] = {}
        for i in cluster:
            by_family.setdefault(info[i][1], set()).add(info[i][3])
        for i in cluster:
            label, family, group, direction, hub = info[i]
            if len(by_family[family]) > 1:
                info[i] = (" ".join(x for x in (family, group) if x), family, group, "", hub)
    return info


def damping_ratio(eigenvalues: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``zeta = -Re(lambda) / |lambda|`` of each eigenvalue (negative: the mode grows; 0 for ``lambda = 0``)."""
    lam = np.asarray(eigenvalues)
    size = np.abs(lam)
    return np.divide(-np.real(lam), size, out=np.zeros(lam.shape), where=size > 0)


def log_decrement(eigenvalues: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``delta = -2 pi Re(lambda) / Im(lambda)`` of each eigenvalue with ``Im(lambda) != 0``: the natural
    log of the ratio of two successive peaks of the mode's free response (negative: the mode grows)."""
    lam = np.asarray(eigenvalues)
    return -2.0 * np.pi * np.real(lam) / np.imag(lam)


def modes(model: SpindleModel, speed_rad_s: float, *, max_frequency_hz: float | None = None) -> Modes:
    """Complex modes of ``model`` at spin speed ``speed_rad_s`` [rad/s], labelled (module docstring)."""
    lam, vec = scipy.linalg.eig(model.state_space(speed_rad_s)[0])
    return modes_of_eigensystem(model, speed_rad_s, lam, vec, max_frequency_hz=max_frequency_hz)


def kept_modes(eigenvalues: npt.ArrayLike, max_frequency_hz: float | None = None) -> np.ndarray:
    """Indices of the eigenvalues :func:`modes` keeps (positive damped frequency, up to
    ``max_frequency_hz``), ascending in frequency."""
    lam = np.asarray(eigenvalues)
    keep = np.imag(lam) > 1e-9 * np.max(np.abs(lam))
    if max_frequency_hz is not None:
        keep &= np.imag(lam) / TWO_PI <= max_frequency_hz
    idx = np.flatnonzero(keep)
    return idx[np.argsort(np.imag(lam[idx]), kind="stable")]


def _unit_shapes(model: SpindleModel, vec: np.ndarray) -> np.ndarray:
    """The displacement parts ``vec`` (columns) scaled to unit ``M``-norm."""
    return vec / np.sqrt(np.real(np.einsum("ik,ij,jk->k", np.conj(vec), model.M, vec)))


def modes_of_eigensystem(model: SpindleModel, speed_rad_s: float, eigenvalues: npt.ArrayLike,
                         eigenvectors: npt.ArrayLike, *, max_frequency_hz: float | None = None) -> Modes:
    """:func:`modes` from the eigenvalues and (state-space) eigenvectors of ``model.state_space(speed_rad_s)``
    already computed (a caller that also needs the left eigenvectors solves the eigenproblem once)."""
    idx = kept_modes(eigenvalues, max_frequency_hz)
    lam = np.asarray(eigenvalues)[idx]
    vec = _unit_shapes(model, np.asarray(eigenvectors)[: model.n_dof, idx])
    info = _undirect_degenerate(label_modes(model, vec, np.imag(lam), speed_rad_s), _degenerate_runs(lam))
    return Modes(
        speed_rad_s=float(speed_rad_s), eigenvalues=lam, frequency_hz=np.imag(lam) / TWO_PI,
        damping_ratio=damping_ratio(lam), log_decrement=log_decrement(lam), shapes=vec,
        labels=tuple(i[0] for i in info), family=tuple(i[1] for i in info), group=tuple(i[2] for i in info),
        direction=tuple(i[3] for i in info), hub_energy_fraction=np.array([i[4] for i in info]))


def labels_of(model: SpindleModel, speed_rad_s: float, eigenvalues: npt.ArrayLike, shapes: npt.ArrayLike,
              which: npt.ArrayLike) -> tuple[str, ...]:
    """The :class:`Modes` labels of the modes ``which`` only, out of the kept modes (``eigenvalues``
    ascending, ``shapes`` their displacement parts, any scale) that :func:`modes_of_eigensystem` labels
    all: each mode is labelled from its own shape, and a degenerate cluster's rule from the cluster
    alone, so only the clusters holding ``which`` are labelled (a caller that needs a few labels)."""
    lam = np.asarray(eigenvalues)
    runs = [r for r in _degenerate_runs(lam) if any(i in r for i in np.asarray(which).tolist())]
    cols = [i for r in runs for i in r]
    if not cols:
        return ()
    vec = _unit_shapes(model, np.asarray(shapes)[:, cols])
    info = label_modes(model, vec, np.imag(lam[cols]), speed_rad_s)
    pos = {c: k for k, c in enumerate(cols)}
    info = _undirect_degenerate(info, [range(pos[r.start], pos[r.start] + len(r)) for r in runs])
    return tuple(info[pos[int(i)]][0] for i in np.asarray(which))
