"""Resonance bands of a measured waterfall: where the model's visible modes are, minus the bearing lines.

At each measured speed the modes the hammer/vibrometer pair sees
(:func:`~hdd_spindle_sim.analysis.mode_tracking.visible_modes`) of the initial model, between
``min_frequency_hz`` and ``max_frequency_hz``, each get a band ``f_k +- half_k`` with
``half_k = max(band_damping_widths * zeta_k f_k, band_lines * df)`` (``zeta_k f_k`` is the
half-power half width [Hz]; ``df`` the line spacing); overlapping bands merge, and a merged band
holds as many modes as distinct eigenvalue clusters fell into it. Lines within ``mask_lines * df``
(and at least 1.5 Hz) of a bearing defect line the rig excites (:func:`~hdd_spindle_sim.model.bearings.waviness_lines`)
are left out: a waviness tone is a forced response, not part of the FRF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdd_spindle_sim.analysis.mode_tracking import visible_modes
from hdd_spindle_sim.analysis.waterfall import Waterfall
from hdd_spindle_sim.errors import ConfigError
from hdd_spindle_sim.model.bearings import waviness_lines
from hdd_spindle_sim.model.spindle import SpindleModel

__all__ = ["Band", "resonance_bands"]


@dataclass(frozen=True, eq=False)
class Band:
    """One resonance band at one speed: its lines (indices into the frequency axis, bearing lines removed)."""

    speed_index: int
    band_hz: tuple[float, float]
    lines: np.ndarray
    labels: tuple[str, ...]
    model_frequency_hz: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.labels)


def resonance_bands(waterfall: Waterfall, model: SpindleModel, *, min_frequency_hz: float,
                    max_frequency_hz: float, band_damping_widths: float = 6.0, band_lines: float = 8.0,
                    mask_lines: float = 2.0, visibility_threshold: float = 1e-2) -> list[Band]:
    """Return the resonance bands of every speed of ``waterfall`` (module notes)."""
    f = waterfall.frequency_hz
    df = float(f[1] - f[0])
    out: list[Band] = []
    for i, speed in enumerate(waterfall.speed_rad_s):
        vm = visible_modes(model, float(speed), max_frequency_hz=max_frequency_hz * 1.2,
                           relative_threshold=visibility_threshold)
        keep = (vm.frequency_hz >= min_frequency_hz) & (vm.frequency_hz <= max_frequency_hz)
        fk, zk = vm.frequency_hz[keep], vm.damping_ratio[keep]
        labels = [lab for lab, k in zip(vm.labels, keep) if k]
        half = np.maximum(band_damping_widths * zk * fk, band_lines * df)
        tones = np.array([ln.frequency_hz for ln in waviness_lines(model, float(speed))[0]]) \
            if model.config.waviness.enabled else np.zeros(0)
        usable = np.isfinite(waterfall.H[i]) & (np.abs(waterfall.H[i]) > 0)
        if tones.size:
            usable &= np.min(np.abs(f[:, None] - tones[None, :]), axis=1) > max(mask_lines * df, 1.5)
        groups: list[list[int]] = []
        for k in np.argsort(fk):
            if groups and fk[k] - half[k] <= max(fk[j] + half[j] for j in groups[-1]):
                groups[-1].append(int(k))
            else:
                groups.append([int(k)])
        for g in groups:
            lo = max(min(fk[k] - half[k] for k in g), f[0])
            hi = min(max(fk[k] + half[k] for k in g), f[-1])
            lines = np.flatnonzero((f >= lo) & (f <= hi) & usable)
            if len(lines) >= 2 * len(g) + 3:
                out.append(Band(i, (float(lo), float(hi)), lines, tuple(labels[k] for k in g), fk[g]))
    if not out:
        raise ConfigError(f"measured FRFs: no resonance band of the model's visible modes between "
                          f"{min_frequency_hz:g} and {max_frequency_hz:g} Hz holds enough frequency lines")
    return out


def band_misfit(waterfall: Waterfall, model: SpindleModel, bands: list[Band], *,
                exponential_tau_s: float | None = None) -> np.ndarray:
    """``rms |H_model - H_measured| / rms |H_measured|`` of each band, ``H_model`` the analytic receptance
    (windowed as the measurement, ``exponential_tau_s``)."""
    from hdd_spindle_sim.solve.frf import hammer_point, modal_receptance, vibrometer_point

    hp, vp = hammer_point(model), vibrometer_point(model)
    b = model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0]
    c = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
    f = waterfall.frequency_hz
    out = np.empty(len(bands))
    receptances: dict[int, object] = {}
    for k, band in enumerate(bands):
        i = band.speed_index
        if i not in receptances:
            receptances[i] = modal_receptance(model, float(waterfall.speed_rad_s[i]), b, c)
        h_meas = waterfall.H[i, band.lines]
        h = receptances[i].H(f[band.lines], exponential_tau_s=exponential_tau_s)
        out[k] = np.sqrt(np.mean(np.abs(h - h_meas) ** 2) / np.mean(np.abs(h_meas) ** 2))
    return out


def consistent_bands(waterfall: Waterfall, model: SpindleModel, bands: list[Band], *, factor: float = 3.0,
                     floor: float = 0.02, exponential_tau_s: float | None = None) -> tuple[list[Band], np.ndarray]:
    """The bands whose misfit against ``model`` is at most ``max(factor * median, floor)``, and all misfits.

    With ``model`` close to the measured spindle, a band far worse than the typical one holds
    something the receptance does not describe (a bearing tone driving a resonance leaks far
    beyond its masked lines in a single rectangular record); it is left out of the fit.
    """
    misfit = band_misfit(waterfall, model, bands, exponential_tau_s=exponential_tau_s)
    limit = max(factor * float(np.median(misfit)), floor)
    kept = [b for b, m in zip(bands, misfit) if m <= limit]
    return (kept or bands), misfit
