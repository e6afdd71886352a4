"""Per-step modal identification: every visible model mode's pole, fitted in the step's measured FRF.

At each sweep step the modes the hammer/vibrometer pair sees at the step's speed
(:func:`~hdd_spindle_sim.analysis.mode_tracking.visible_modes`) tell where to look. Each gets a
band ``f_k +/- w_k`` with ``w_k = BANDWIDTHS_PER_SIDE * zeta_k f_k`` (its half-power half width times
``2 * BANDWIDTHS_PER_SIDE``, with the damping the exponential window adds, and at least
``MIN_LINES_PER_SIDE`` lines); modes closer than ``GROUP_REACH`` band half widths (whose skirts
would bias each other's band) are fitted together over the union of their bands, one pole each, by
the rational-fraction fit :func:`~hdd_spindle_sim.analysis.modal_fit.fit_poles` weighted by the
coherence (every group of a step in one :func:`~hdd_spindle_sim.analysis.modal_fit.fit_bands` call).
The exponential window's pole shift is undone exactly (``lambda = lambda_w + 1/tau``). Each
identified pole is paired with the model mode nearest to it; a mode left without a pole is NaN.

A mode is **near a crossing** when a configured bearing defect line (``waviness.lines`` with
``waviness.n_harmonics``; only with waviness on) lies in the band it was fitted in or within
``waviness.window_margin_fraction`` of its frequency, or of a mode fitted together with it: the waviness response there is not caused by
the hammer, so the FRF and the fit are disturbed and the coherence drops. The lowest coherence over
the mode's fit band (near a crossing: up to and over the line) is given for every mode.

The model's frequency is the damped frequency ``Im(lambda) / 2 pi``, the identified one likewise
(:class:`~hdd_spindle_sim.analysis.modal_fit.ModalFit`), so the two compare directly.

Reference: J.P. Yang, S.X. Chen, Computers & Structures 80 (2002) 1409-1418, Sec. 6 (the modes and
the bearing lines); the fit and the window correction: :mod:`~hdd_spindle_sim.analysis.modal_fit`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from hdd_spindle_sim.analysis.frf_estimate import FrfEstimate
from hdd_spindle_sim.analysis.modal_fit import fit_bands
from hdd_spindle_sim.analysis.mode_tracking import visible_modes
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.bearings import line_frequencies
from hdd_spindle_sim.model.spindle import SpindleModel
from hdd_spindle_sim.solve.frf import hammer_point, vibrometer_point
from hdd_spindle_sim.units import TWO_PI

__all__ = ["StepModes", "identify_step_modes", "BANDWIDTHS_PER_SIDE", "MIN_LINES_PER_SIDE"]

BANDWIDTHS_PER_SIDE = 1.0   # fit band half width in half-power bandwidths (2 zeta f) of the mode
MIN_LINES_PER_SIDE = 3      # ... and at least this many lines each side
GROUP_REACH = 2.0           # modes closer than GROUP_REACH times their band half widths are fitted together
DISK_MODE_MARGIN = 1.15     # modes up to this factor above the highest (0,n) disk mode are identified


@dataclass(frozen=True, eq=False)
class StepModes:
    """Identified against model modes at one sweep step, one entry per visible mode (ascending).

    Attributes
    ----------
    step_index : int
    speed_rad_s : float [rad/s]
    labels : tuple of str
        Model mode labels (:func:`~hdd_spindle_sim.solve.modal.modes`).
    model_frequency_hz, model_damping_ratio : (n,) ndarray [Hz], [-]
        The model's eigenvalues at the step's speed.
    frequency_hz, damping_ratio : (n,) ndarray [Hz], [-]
        Identified (window-corrected); NaN where no pole was found.
    min_coherence : (n,) ndarray [-]
        Lowest coherence over the mode's fit band (near a crossing: extended over the line).
    crossing_lines : tuple of str
        Per mode: the bearing line near it (``""``: none), see the module notes.
    exponential_tau_s : float or None
        The exponential window undone on the poles [s].
    """

    step_index: int
    speed_rad_s: float
    labels: tuple[str, ...]
    model_frequency_hz: np.ndarray
    model_damping_ratio: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    min_coherence: np.ndarray
    crossing_lines: tuple[str, ...]
    exponential_tau_s: float | None = None

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def near_crossing(self) -> np.ndarray:
        """``(n,)`` bool: a bearing line is near the mode."""
        return np.array([bool(name) for name in self.crossing_lines], dtype=bool)

    @property
    def frequency_error(self) -> np.ndarray:
        """``f_identified / f_model - 1`` [-]."""
        return self.frequency_hz / self.model_frequency_hz - 1.0

    @property
    def damping_error(self) -> np.ndarray:
        """``zeta_identified / zeta_model - 1`` [-]."""
        return self.damping_ratio / self.model_damping_ratio - 1.0


_POINTS: dict[int, tuple[weakref.ref, np.ndarray, np.ndarray]] = {}   # id(model) -> (model, forces, outputs)


def _hammer_and_vibrometer(model: SpindleModel) -> tuple[np.ndarray, np.ndarray]:
    """The configured hammer's force vector and the vibrometer's output row of ``model``
    (:func:`~hdd_spindle_sim.analysis.mode_tracking.visible_modes`' defaults), kept per model: a step
    needs them each time, and they cost as much as a tenth of its fit."""
    got = _POINTS.get(id(model))
    if got is None or got[0]() is not model:
        hp, vp = hammer_point(model), vibrometer_point(model)
        forces = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]
        outputs = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
        for key in [k for k, v in _POINTS.items() if v[0]() is None]:   # models gone
            del _POINTS[key]
        got = _POINTS[id(model)] = (weakref.ref(model), forces, outputs)
    return got[1], got[2]


def _max_frequency_hz(labels, frequency_hz) -> float:
    """``DISK_MODE_MARGIN`` times the highest (0,n) disk mode among ``labels`` (else the highest mode) [Hz]."""
    disk = [f for f, lab in zip(frequency_hz, labels) if lab.startswith("(0,")]
    return DISK_MODE_MARGIN * (max(disk) if disk else float(np.max(frequency_hz)))


def identify_step_modes(model: SpindleModel, step_index: int, speed_rad_s: float, estimate: FrfEstimate, *,
                        visible_threshold: float = 0.01, max_frequency_hz: float | None = None) -> StepModes:
    """Identify the poles of the visible model modes in one step's FRF (module notes).

    Parameters
    ----------
    model : SpindleModel
        The rig's model (its config gives the bearing lines and the waviness margin).
    step_index : int
    speed_rad_s : float
        The step's measured speed [rad/s].
    estimate : FrfEstimate
        The step's FRF (receptance, ``H[0, 0]``, its coherence and ``exponential_tau_s``).
    visible_threshold : float, optional
        :func:`~hdd_spindle_sim.analysis.mode_tracking.visible_modes`' ``relative_threshold``.
    max_frequency_hz : float, optional
        Highest mode considered [Hz]; default 1.15 times the highest visible (0,n) disk mode below
        the FRF's Nyquist frequency.

    Returns
    -------
    StepModes
    """
    f = np.asarray(estimate.frequency_hz, dtype=float)
    if f.size < 8:
        raise ConfigError(f"estimate.frequency_hz: {f.size} lines; need >= 8 for a modal fit")
    df = float(f[1] - f[0])
    h = np.asarray(estimate.H)[0, 0]
    coh = np.asarray(estimate.coherence)[0, 0]
    tau = estimate.exponential_tau_s
    forces, outputs = _hammer_and_vibrometer(model)
    vis = visible_modes(model, speed_rad_s, max_frequency_hz=float(f[-1]) if max_frequency_hz is None
                        else min(float(f[-1]), max_frequency_hz), relative_threshold=visible_threshold,
                        forces=forces, outputs=outputs)
    keep = np.ones(len(vis.frequency_hz), dtype=bool)
    if max_frequency_hz is None and len(keep):
        keep = vis.frequency_hz <= _max_frequency_hz(vis.labels, vis.frequency_hz)
    fm, zm = vis.frequency_hz[keep], vis.damping_ratio[keep]
    labels = tuple(lab for lab, k in zip(vis.labels, keep) if k)
    n = len(fm)
    zeta_seen = zm + (0.0 if tau is None else 1.0 / (tau * TWO_PI * np.maximum(fm, 1e-9)))
    half = np.maximum(BANDWIDTHS_PER_SIDE * 2.0 * zeta_seen * fm, MIN_LINES_PER_SIDE * df)
    groups: list[list[int]] = []
    for k in range(n):
        if groups and fm[k] - GROUP_REACH * half[k] <= fm[groups[-1][-1]] + GROUP_REACH * half[groups[-1][-1]]:
            groups[-1].append(k)
        else:
            groups.append([k])
    freq, damp = np.full(n, np.nan), np.full(n, np.nan)
    band_of = np.zeros((n, 2))
    for g in groups:
        band_of[g] = (max(float(f[1]), float(fm[g[0]] - half[g[0]])),
                      min(float(f[-1]), float(fm[g[-1]] + half[g[-1]])))
    fits = fit_bands(f, h, [tuple(band_of[g[0]]) for g in groups], [len(g) for g in groups],
                     weights=np.maximum(coh, 1e-6), exponential_tau_s=tau) if groups else []
    for g, fit in zip(groups, fits):
        if isinstance(fit, ConfigError):
            continue   # too few lines in the band (a coarse FRF) or a pole the window correction refuses
        free = list(g)
        for fp, zp in sorted(zip(fit.frequency_hz, fit.damping_ratio), key=lambda p: min(abs(p[0] - fm[free]))
                             if free else 0.0):
            if not free:
                break
            j = min(free, key=lambda i: abs(fp - fm[i]))
            free.remove(j)
            freq[j], damp[j] = fp, zp
    lines = []
    cfg = model.config
    if cfg.waviness.enabled:
        lines = line_frequencies(cfg, speed_rad_s)
    crossing, min_coh = [], np.full(n, np.nan)
    near_of = [[(name, fl) for name, fl in lines if abs(fl - fm[k]) <= cfg.waviness.window_margin_fraction * fm[k]
                or band_of[k, 0] <= fl <= band_of[k, 1]] for k in range(n)]
    for g in groups:   # a joint fit shares the disturbance: every mode of the group is near the line
        shared = [x for k in g for x in near_of[k]]
        for k in g:
            near_of[k] = near_of[k] or shared
    for k in range(n):
        near = near_of[k]
        crossing.append(near[0][0] if near else "")
        band = np.abs(f - fm[k]) <= half[k]
        for _, fl in near:   # near a crossing: over the mode's band and the line
            band |= (f >= min(fm[k] - half[k], fl - df)) & (f <= max(fm[k] + half[k], fl + df))
        if np.any(band):
            min_coh[k] = float(np.min(coh[band]))
    return StepModes(step_index=int(step_index), speed_rad_s=float(speed_rad_s), labels=labels,
                     model_frequency_hz=np.asarray(fm, dtype=float), model_damping_ratio=np.asarray(zm, dtype=float),
                     frequency_hz=freq, damping_ratio=damp, min_coherence=min_coh, crossing_lines=tuple(crossing),
                     exponential_tau_s=tau)
