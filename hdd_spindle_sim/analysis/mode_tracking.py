"""Peak picking on a spin-up waterfall, tracking of the peaks across speeds, and their model labels.

Three steps (Yang & Chen 2002, Sec. 6.1: peaks A1-E2 of Fig. 7 are identified by their modes):

1. **Peaks** (:func:`pick_peaks`): the peaks ``scipy.signal.find_peaks`` finds on ``20 log10 |H|``
   (:mod:`~hdd_spindle_sim.analysis.peak_finding`; so the
   prominence is a ratio, in dB, the same for a 1e-6 and a 1e-3 m/N peak), refined to sub-bin
   frequency by a parabola through the three highest lines in dB.
2. **Tracks** (:func:`track_modes`): speed by speed, each open track predicts its next frequency by
   linear extrapolation of its last two points and takes the nearest unclaimed peak within
   ``max_jump_hz`` (greedy, closest pairs first); unclaimed peaks open new tracks; a track that has
   found no peak for ``max_gap_steps`` steps is closed.
3. **Labels**: at each speed, the model's modes that the hammer/vibrometer pair *sees*
   (:func:`visible_modes`) are candidates; each track point takes the label of the nearest one,
   and the track takes the label most of its points got. A mode is visible when its estimated
   peak receptance ``|R_k| / |Re lambda_k|`` is at least ``relative_threshold`` times the largest
   one, with ``R_k = (c v_k)(w_k^H [0; M^-1 b])`` the residue of the state-space mode ``k``
   (right eigenvector ``v_k``, left eigenvector ``w_k``, ``w_k^H v_k = 1``), ``b`` the hammer's and
   ``c`` the vibrometer's point vector. Residues of a degenerate cluster (equal eigenvalues, e.g.
   the three balanced (0,1) backward modes of four disks) are summed, which makes them
   independent of the basis the eigensolver picks inside the cluster.

Reference: J.P. Yang, S.X. Chen, Computers & Structures 80 (2002) 1409-1418, Sec. 6.1, Fig. 7-8.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from hdd_spindle_sim.analysis.peak_finding import peaks_and_prominences
from hdd_spindle_sim.analysis.waterfall import Waterfall
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.spindle import SpindleModel
from hdd_spindle_sim.solve.frf import hammer_point, vibrometer_point
from hdd_spindle_sim.solve.modal import Modes, damping_ratio, kept_modes, labels_of, modes_of_eigensystem
from hdd_spindle_sim.units import TWO_PI, magnitude_db

__all__ = ["ModalProjection", "modal_projection", "eigenvalue_clusters", "VisibleModes", "visible_modes",
           "Peaks", "pick_peaks", "ModeTrack", "track_modes"]

CLUSTER_RTOL = 1e-6  # eigenvalues closer than this (relative) form one degenerate cluster


@dataclass(frozen=True, eq=False)
class ModalProjection:
    """Modes of a model at one speed with their state-space right and left eigenvectors.

    Attributes
    ----------
    modes : Modes
        As :func:`hdd_spindle_sim.solve.modal.modes` returns them (``Im(lambda) > 0``, ascending).
    right : (2 n_dof, n_modes) complex ndarray
        State eigenvectors ``[v; lambda v]`` (columns), as the eigensolver returned them.
    left : (n_modes, 2 n_dof) complex ndarray
        Rows of ``V^-1`` for the full eigenvector matrix ``V``: ``left[k] @ right[:, k] = 1``,
        ``left[k] @ right[:, j] = 0`` otherwise, also inside degenerate clusters.
    m_inv : (n_dof, n_dof) ndarray [1/kg]
    """

    modes: Modes
    right: np.ndarray
    left: np.ndarray
    m_inv: np.ndarray

    def modal_force(self, forces: npt.ArrayLike) -> np.ndarray:
        """``w_k^H [0; M^-1 f]`` of generalised forces ``forces`` ``(n_dof, n_in)``: ``(n_modes, n_in)``."""
        return _modal_force(self.left, self.m_inv, forces)

    def residues(self, forces: npt.ArrayLike, outputs: npt.ArrayLike) -> np.ndarray:
        """Residues ``(c v_k)(w_k^H [0; M^-1 b])`` [m/(N s)], ``(n_modes, n_out, n_in)``."""
        return _residues(self.right, self.modal_force(forces), outputs)


def _modal_force(left: np.ndarray, m_inv: np.ndarray, forces: npt.ArrayLike) -> np.ndarray:
    n = m_inv.shape[0]
    return left[:, n:] @ (m_inv @ np.asarray(forces, dtype=float).reshape(n, -1))


def _residues(right: np.ndarray, modal_force: np.ndarray, outputs: npt.ArrayLike) -> np.ndarray:
    c = np.atleast_2d(np.asarray(outputs, dtype=float))
    return np.einsum("ok,ki->koi", c @ right[: right.shape[0] // 2], modal_force)


def _eigensystem(model: SpindleModel, speed_rad_s: float, max_frequency_hz: float | None):
    """``(lambda, V, kept, M^-1)``: the state matrix's eigenpairs and the indices of the modes kept."""
    a, m_inv = model.state_space(speed_rad_s)
    lam, vec = scipy.linalg.eig(a)
    return lam, vec, kept_modes(lam, max_frequency_hz), m_inv


def modal_projection(model: SpindleModel, speed_rad_s: float, *,
                     max_frequency_hz: float | None = None) -> ModalProjection:
    """Return the modes of ``model`` at ``speed_rad_s`` [rad/s] with right and left eigenvectors.

    The state matrix ``A`` of ``x' = A x + [0; M^-1] f`` (eq. 31 in first-order form) is
    diagonalised as ``A = V diag(lambda) V^-1``; left eigenvectors are the rows of ``V^-1``.
    """
    lam, vec, idx, m_inv = _eigensystem(model, speed_rad_s, max_frequency_hz)
    md = modes_of_eigensystem(model, speed_rad_s, lam, vec, max_frequency_hz=max_frequency_hz)
    return ModalProjection(modes=md, right=vec[:, idx], left=np.linalg.inv(vec)[idx], m_inv=m_inv)


def eigenvalue_clusters(eigenvalues: npt.ArrayLike, rtol: float = CLUSTER_RTOL) -> list[np.ndarray]:
    """Group indices of (ascending) eigenvalues into degenerate clusters ``|l_i - l_j| <= rtol |l_i|``."""
    lam = np.asarray(eigenvalues)
    out: list[list[int]] = []
    for i in range(len(lam)):
        if out and abs(lam[i] - lam[out[-1][0]]) <= rtol * abs(lam[i]):
            out[-1].append(i)
        else:
            out.append([i])
    return [np.array(c, dtype=np.int64) for c in out]


@dataclass(frozen=True, eq=False)
class VisibleModes:
    """Model modes seen at a response point from a force point, one entry per degenerate cluster.

    Attributes
    ----------
    speed_rad_s : float [rad/s]
    frequency_hz : (n,) ndarray [Hz]
        Damped frequencies ``Im(lambda) / 2 pi``.
    damping_ratio : (n,) ndarray [-]
    labels : tuple of str
        :func:`~hdd_spindle_sim.solve.modal.modes` label of the cluster's first mode.
    peak_receptance_m_per_n : (n,) ndarray [m/N]
        ``|sum_k R_k| / |Re lambda|`` over the cluster: the height of the mode's peak in ``|H|``.
    """

    speed_rad_s: float
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    labels: tuple[str, ...]
    peak_receptance_m_per_n: np.ndarray


def visible_modes(model: SpindleModel, speed_rad_s: float, *, max_frequency_hz: float | None = None,
                  relative_threshold: float = 1e-3, forces: npt.ArrayLike | None = None,
                  outputs: npt.ArrayLike | None = None) -> VisibleModes:
    """Return the modes the hammer (or ``forces``) excites and the vibrometer (or ``outputs``) sees.

    Parameters
    ----------
    model : SpindleModel
    speed_rad_s : float [rad/s]
    max_frequency_hz : float, optional
        Only modes up to this frequency are considered.
    relative_threshold : float, optional
        Keep clusters whose peak receptance is ``>= relative_threshold`` times the largest one.
    forces : (n_dof,) or (n_dof, n_in) array_like, optional
        Generalised force direction(s); default the configured hammer point. Several columns: the
        residue norm over them is used.
    outputs : (n_dof,) or (n_out, n_dof) array_like, optional
        Output row(s); default the configured vibrometer point.

    Returns
    -------
    VisibleModes
    """
    if not (np.isfinite(relative_threshold) and 0.0 <= relative_threshold <= 1.0):
        raise ConfigError(f"relative_threshold={relative_threshold!r}: must be in [0, 1]")
    if forces is None:
        hp = hammer_point(model)
        forces = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]
    if outputs is None:
        vp = vibrometer_point(model)
        outputs = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
    # modal_projection's modes, but only the visible ones labelled (labels_of: a label needs the mode
    # and its degenerate cluster only)
    lam, vec, idx, m_inv = _eigensystem(model, speed_rad_s, max_frequency_hz)
    eig = lam[idx]
    res = _residues(vec[:, idx], _modal_force(np.linalg.inv(vec)[idx], m_inv, forces), outputs)
    clusters = eigenvalue_clusters(eig)
    peak = np.array([np.linalg.norm(res[c].sum(axis=0)) / abs(eig[c[0]].real) for c in clusters])
    if len(peak) == 0:
        keep = np.zeros(0, dtype=bool)
    else:
        keep = peak >= relative_threshold * np.max(peak)
    first = np.array([c[0] for c in clusters], dtype=np.int64)[keep]
    return VisibleModes(speed_rad_s=float(speed_rad_s), frequency_hz=np.imag(eig[first]) / TWO_PI,
                        damping_ratio=damping_ratio(eig[first]),
                        labels=labels_of(model, speed_rad_s, eig, vec[: model.n_dof, idx], first),
                        peak_receptance_m_per_n=peak[keep])


@dataclass(frozen=True, eq=False)
class Peaks:
    """Peaks of one FRF magnitude: line index, sub-bin frequency [Hz], height [dB re 1 m/N], prominence [dB]."""

    index: np.ndarray
    frequency_hz: np.ndarray
    magnitude_db: np.ndarray
    prominence_db: np.ndarray


def pick_peaks(frequency_hz: npt.ArrayLike, H: npt.ArrayLike, *, prominence_db: float = 6.0,
               min_frequency_hz: float | None = None, max_frequency_hz: float | None = None,
               min_distance_hz: float = 0.0) -> Peaks:
    """Find the peaks of ``|H|`` on ``20 log10 |H|`` as ``scipy.signal.find_peaks`` finds them
    (:func:`~hdd_spindle_sim.analysis.peak_finding.peaks_and_prominences`).

    Parameters
    ----------
    frequency_hz : (n_freq,) array_like [Hz]
        Uniformly spaced.
    H : (n_freq,) array_like
        One FRF (complex or magnitude).
    prominence_db : float, optional
        Minimum topographic prominence of a peak [dB].
    min_frequency_hz, max_frequency_hz : float, optional
        Search band; default the whole axis.
    min_distance_hz : float, optional
        Minimum spacing of two peaks [Hz] (``find_peaks``' ``distance``).

    Returns
    -------
    Peaks
        Frequencies refined by a parabola through the peak line and its neighbours (in dB).
    """
    f = np.asarray(frequency_hz, dtype=float)
    db = magnitude_db(np.asarray(H).reshape(-1))
    if db.shape != f.shape:
        raise ConfigError(f"H.shape={np.shape(H)}: must be (n_freq,)=({len(f)},)")
    if not (np.isfinite(prominence_db) and prominence_db > 0):
        raise ConfigError(f"prominence_db={prominence_db!r}: must be a finite number > 0")
    df = f[1] - f[0] if len(f) > 1 else 1.0
    distance = max(1, int(round(min_distance_hz / df))) if min_distance_hz > 0 else None
    idx, prom = peaks_and_prominences(db, prominence_db, distance=distance)
    lo = -np.inf if min_frequency_hz is None else min_frequency_hz
    hi = np.inf if max_frequency_hz is None else max_frequency_hz
    sel = (f[idx] >= lo) & (f[idx] <= hi) & (idx > 0) & (idx < len(f) - 1)
    idx, prom = idx[sel], prom[sel]
    y0, y1, y2 = db[idx - 1], db[idx], db[idx + 1]
    denom = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(denom < 0, 0.5 * (y0 - y2) / denom, 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    return Peaks(index=idx, frequency_hz=f[idx] + delta * df, magnitude_db=y1 - 0.25 * (y0 - y2) * delta,
                 prominence_db=prom)


@dataclass(frozen=True, eq=False)
class ModeTrack:
    """One tracked peak across speeds, labelled with the model mode it belongs to.

    Attributes
    ----------
    label : str
        Model label (e.g. ``"(0,1) unbalanced backward"``); ``""`` when no visible model mode was
        within ``label_tolerance_hz`` of most of its points.
    speed_rad_s : (n_points,) ndarray [rad/s]
    frequency_hz : (n_points,) ndarray [Hz]
        Peak frequency picked from the measured waterfall.
    damping_ratio : (n_points,) ndarray [-]
        Identified by :func:`~hdd_spindle_sim.analysis.modal_fit.fit_poles` at each point, or NaN.
    model_frequency_hz : (n_points,) ndarray [Hz]
        Damped frequency of the model mode ``label`` at each speed (nearest if several), or NaN.
    magnitude_db : (n_points,) ndarray [dB re 1 m/N]
        Peak height.
    """

    label: str
    speed_rad_s: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    model_frequency_hz: np.ndarray
    magnitude_db: np.ndarray

    def __len__(self) -> int:
        return len(self.speed_rad_s)


def _link_peaks(speeds: np.ndarray, peaks: list[Peaks], max_jump_hz: float, max_gap_steps: int) -> list[list]:
    """Nearest-neighbour linking: tracks as lists of ``(step, peak index in that step)``."""
    tracks: list[list[tuple[int, int]]] = []
    open_ids: list[int] = []
    for step, pk in enumerate(peaks):
        candidates = []
        for t in open_ids:
            pts = tracks[t]
            s_last, j_last = pts[-1]
            f_last = peaks[s_last].frequency_hz[j_last]
            if len(pts) >= 2:
                s_prev, j_prev = pts[-2]
                slope = (f_last - peaks[s_prev].frequency_hz[j_prev]) / (speeds[s_last] - speeds[s_prev])
                predicted = f_last + slope * (speeds[step] - speeds[s_last])
            else:
                predicted = f_last
            for j, fj in enumerate(pk.frequency_hz):
                d = abs(fj - predicted)
                if d <= max_jump_hz:
                    candidates.append((d, t, j))
        candidates.sort()
        used_t, used_j = set(), set()
        for _, t, j in candidates:
            if t in used_t or j in used_j:
                continue
            tracks[t].append((step, j))
            used_t.add(t)
            used_j.add(j)
        for j in range(len(pk.frequency_hz)):
            if j not in used_j:
                tracks.append([(step, j)])
        open_ids = [t for t in range(len(tracks)) if step - tracks[t][-1][0] <= max_gap_steps]
    return tracks


def track_modes(waterfall: Waterfall, model: SpindleModel | None = None, *, prominence_db: float = 6.0,
                max_jump_hz: float = 15.0, max_gap_steps: int = 2, min_track_length: int = 3,
                min_frequency_hz: float | None = None, max_frequency_hz: float | None = None,
                label_tolerance_hz: float = 25.0, visibility_threshold: float = 1e-3,
                fit_damping: bool = False, fit_half_band_hz: float = 8.0,
                exponential_tau_s: float | None = None) -> list[ModeTrack]:
    """Pick peaks at every speed of ``waterfall``, link them into tracks, label them from ``model``.

    Parameters
    ----------
    waterfall : Waterfall
    model : SpindleModel, optional
        For labels and model frequencies; without it every label is ``""``.
    prominence_db, min_frequency_hz, max_frequency_hz
        Passed to :func:`pick_peaks`.
    max_jump_hz : float, optional
        Largest distance between a track's predicted and its next picked frequency [Hz].
    max_gap_steps : int, optional
        Speed steps a track may miss before it is closed.
    min_track_length : int, optional
        Shorter tracks are dropped.
    label_tolerance_hz : float, optional
        A peak farther than this from every visible model mode gets no label [Hz].
    visibility_threshold : float, optional
        ``relative_threshold`` of :func:`visible_modes`.
    fit_damping : bool, optional
        Identify the damping of every point with a one-mode
        :func:`~hdd_spindle_sim.analysis.modal_fit.fit_poles` in ``+-fit_half_band_hz``.
    exponential_tau_s : float, optional
        Exponential window of the estimate, undone in the fit.

    Returns
    -------
    list of ModeTrack
        Ordered by their mean frequency.
    """
    if not (np.isfinite(max_jump_hz) and max_jump_hz > 0):
        raise ConfigError(f"max_jump_hz={max_jump_hz!r}: must be a finite number > 0")
    speeds, f = waterfall.speed_rad_s, waterfall.frequency_hz
    peaks = [pick_peaks(f, row, prominence_db=prominence_db, min_frequency_hz=min_frequency_hz,
                        max_frequency_hz=max_frequency_hz) for row in waterfall.H]
    links = [t for t in _link_peaks(speeds, peaks, max_jump_hz, max_gap_steps) if len(t) >= min_track_length]
    f_top = (max_frequency_hz or f[-1]) + 2 * label_tolerance_hz
    visible = ([visible_modes(model, float(s), max_frequency_hz=f_top, relative_threshold=visibility_threshold)
                for s in speeds] if model is not None else None)
    if fit_damping:
        from hdd_spindle_sim.analysis.modal_fit import fit_poles
    out = []
    for link in links:
        steps = np.array([s for s, _ in link])
        fr = np.array([peaks[s].frequency_hz[j] for s, j in link])
        mag = np.array([peaks[s].magnitude_db[j] for s, j in link])
        votes = []
        for s, fj in zip(steps, fr):
            if visible is None or len(visible[s].frequency_hz) == 0:
                votes.append("")
                continue
            d = np.abs(visible[s].frequency_hz - fj)
            k = int(np.argmin(d))
            votes.append(visible[s].labels[k] if d[k] <= label_tolerance_hz else "")
        label = Counter(votes).most_common(1)[0][0]
        model_f = np.full(len(steps), np.nan)
        if visible is not None and label:
            for i, (s, fj) in enumerate(zip(steps, fr)):
                cand = np.array([fv for fv, lab in zip(visible[s].frequency_hz, visible[s].labels) if lab == label])
                if cand.size:
                    model_f[i] = cand[np.argmin(np.abs(cand - fj))]
        zeta = np.full(len(steps), np.nan)
        if fit_damping:
            for i, (s, fj) in enumerate(zip(steps, fr)):
                try:
                    fit = fit_poles(f, waterfall.H[s], band_hz=(fj - fit_half_band_hz, fj + fit_half_band_hz),
                                    n_modes=1, exponential_tau_s=exponential_tau_s)
                except ConfigError:
                    continue
                if len(fit.damping_ratio) and abs(fit.frequency_hz[0] - fj) <= fit_half_band_hz:
                    zeta[i] = fit.damping_ratio[0]
        out.append(ModeTrack(label=label, speed_rad_s=speeds[steps], frequency_hz=fr, damping_ratio=zeta,
                             model_frequency_hz=model_f, magnitude_db=mag))
    out.sort(key=lambda t: float(np.mean(t.frequency_hz)))
    return out
