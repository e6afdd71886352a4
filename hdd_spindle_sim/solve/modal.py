"""Complex modes of the spinning spindle at one speed, with engineering labels.

The ground-frame system ``M p'' + (Omega G1 + D) p' + K(Omega) p = 0`` is solved as the state-space
eigenproblem ``A x = lambda x`` (``x = [p; p']``). Each mode with ``Im(lambda) > 0`` is reported with its
frequency ``Im(lambda) / 2 pi``, damping ratio ``-Re(lambda) / |lambda|`` and a label built from where
its energy sits (``Re(v_g^H M_gg v_g)`` for groups ``g`` of coordinates):

- hub-dominated: ``lateral``, ``rocking`` or ``axial`` (rigid spindle on its bearings), with the
  ground-frame whirl direction for lateral and rocking;
- disk-dominated: the clamped-mode family ``(p, n)`` (nodal circles, nodal diameters); for ``n <= 1``
  and several disks, ``unbalanced`` (all disks in phase: couples with the hub) or ``balanced``
  (disks against each other: no net force or moment on the hub), Yang & Chen Sec. 6.1 and
  Shen & Ku, J. Appl. Mech. 64 (1997) 165-174; for ``n >= 1`` ``forward`` / ``backward``, the travel
  direction of the wave *relative to the disk*: a backward wave appears in the ground frame at
  ``f_rot - n f_spin`` (peaks D1, E1 of Fig. 7) and a forward one at ``f_rot + n f_spin``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ..model.spindle import TX, TY, X, Y, Z, SpindleModel
from ..units import TWO_PI

STANDING_TOLERANCE = 0.05  # below this share of travelling-wave content a mode has no direction


@dataclass(frozen=True)
class Modes:
    """Modes of ``model`` at ``speed_rad_s``, ascending in frequency.

    ``shapes`` is ``(n_dof, n_modes)`` complex (displacement part of the eigenvectors, unit M-norm);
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

    def __len__(self) -> int:
        return len(self.frequency_hz)

    def find(self, label: str) -> npt.NDArray[np.int64]:
        """Indices of the modes whose label is exactly ``label``."""
        return np.array([i for i, lab in enumerate(self.labels) if lab == label], dtype=np.int64)


def _energy(v: np.ndarray, m: np.ndarray, idx: list[int]) -> float:
    if not idx:
        return 0.0
    sub = v[idx]
    return float(np.real(np.conj(sub) @ m[np.ix_(idx, idx)] @ sub))


def _direction_relative_to_disk(travel: float, omega: float, n: int, speed: float) -> str:
    """Forward/backward of a ground-frame wave ``cos(n theta - travel |omega| t)`` relative to the disk."""
    return "forward" if travel * omega / n - speed > 0 else "backward"


def label_mode(model: SpindleModel, v: np.ndarray, omega: float, speed_rad_s: float) -> tuple[str, str, str, str, float]:
    """Return ``(label, family, group, direction, hub_fraction)`` of the mode shape ``v`` at ``omega`` [rad/s]."""
    m = model.M
    total = max(float(np.real(np.conj(v) @ m @ v)), 1e-300)
    hub = list(model.hub_dofs)
    hub_frac = _energy(v, m, hub) / total
    by_family: dict[tuple[int, int], list] = {}
    for fam in model.families:
        by_family.setdefault((fam.n_circles, fam.n_diameters), []).append(fam)
    fam_energy = {key: _energy(v, m, [i for f in fams for i in (f.cos_index, f.sin_index) if i is not None])
                  for key, fams in by_family.items()}
    hub_pos = {dof: k for k, dof in enumerate(model.hub_dofs)} if len(model.hub_dofs) == 5 else {}
    if hub_frac > 0.5 and hub_pos:
        lateral = _energy(v, m, [X, Y])
        tilt = _energy(v, m, [TX, TY])
        axial = _energy(v, m, [Z])
        family = max((lateral, "lateral"), (tilt, "rocking"), (axial, "axial"))[1]
        if family == "axial":
            return "axial", "axial", "", "", hub_frac
        whirl = (np.imag(np.conj(v[X]) * v[Y]) * m[X, X] + np.imag(np.conj(v[TX]) * v[TY]) * m[TX, TX])
        size = abs(v[X]) ** 2 * m[X, X] + abs(v[Y]) ** 2 * m[Y, Y] + abs(v[TX]) ** 2 * m[TX, TX] + abs(v[TY]) ** 2 * m[TY, TY]
        direction = "" if abs(whirl) < STANDING_TOLERANCE * size else ("forward" if whirl < 0 else "backward")
        return f"{family} {direction}".strip(), family, "", direction, hub_frac
    (p, n), _ = max(fam_energy.items(), key=lambda kv: kv[1])
    fams = by_family[(p, n)]
    family = f"({p},{n})"
    group = ""
    if n <= 1 and len(fams) > 1:
        cos = np.array([v[f.cos_index] for f in fams])
        sin = np.array([v[f.sin_index] for f in fams]) if n == 1 else np.zeros_like(cos)
        in_phase = (abs(cos.sum()) ** 2 + abs(sin.sum()) ** 2) / (len(fams) * (np.sum(abs(cos) ** 2 + abs(sin) ** 2)) + 1e-300)
        group = "unbalanced" if in_phase > 0.5 else "balanced"
    direction = ""
    if n >= 1:
        a = np.array([v[f.cos_index] for f in fams])
        b = np.array([v[f.sin_index] for f in fams])
        spin = float(np.sum(np.imag(np.conj(a) * b)))
        size = float(np.sum(abs(a) ** 2 + abs(b) ** 2))
        if abs(spin) >= STANDING_TOLERANCE * size and speed_rad_s != 0.0:
            travel = -1.0 if spin > 0 else 1.0        # b = -i a is a wave travelling towards +theta
            direction = _direction_relative_to_disk(travel, omega, n, speed_rad_s)
    label = " ".join(part for part in (family, group, direction) if part)
    return label, family, group, direction, hub_frac


def modes(model: SpindleModel, speed_rad_s: float, *, max_frequency_hz: float | None = None) -> Modes:
    """Complex modes of ``model`` at spin speed ``speed_rad_s`` [rad/s], labelled (module docstring)."""
    a, _ = model.state_space(speed_rad_s)
    lam, vec = scipy.linalg.eig(a)
    keep = np.imag(lam) > 1e-9 * np.max(np.abs(lam))
    if max_frequency_hz is not None:
        keep &= np.imag(lam) / TWO_PI <= max_frequency_hz
    lam, vec = lam[keep], vec[: model.n_dof, keep]
    order = np.argsort(np.imag(lam))
    lam, vec = lam[order], vec[:, order]
    norms = np.sqrt(np.real(np.einsum("ik,ij,jk->k", np.conj(vec), model.M, vec)))
    vec = vec / norms
    info = [label_mode(model, vec[:, k], float(np.imag(lam[k])), speed_rad_s) for k in range(len(lam))]
    return Modes(
        speed_rad_s=float(speed_rad_s), eigenvalues=lam, frequency_hz=np.imag(lam) / TWO_PI,
        damping_ratio=-np.real(lam) / np.abs(lam), shapes=vec,
        labels=tuple(i[0] for i in info), family=tuple(i[1] for i in info), group=tuple(i[2] for i in info),
        direction=tuple(i[3] for i in info), hub_energy_fraction=np.array([i[4] for i in info]))
