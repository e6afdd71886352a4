"""The one residual function of a calibration: scaled parameters ``x`` -> residual vector.

The vector stacks up to three groups, each divided by its resolution ``sigma_g``:

* ``pole_frequency``: ``f_model - f_measured`` [Hz] of every identified pole (:mod:`.poles`), the
  model's mode found again by its shape (:func:`.poles.pair_modes`);
* ``pole_damping``: ``zeta_model / zeta_measured - 1`` of the same poles;
* ``frf``: ``sqrt(gamma^2) (H_model - H_measured) / rms_band |H_measured|``, real and imaginary
  parts, on every line of every resonance band (:mod:`.bands`), ``H_model`` the analytic receptance
  (by modal superposition, :func:`~hdd_spindle_sim.solve.frf.modal_receptance`: one
  eigendecomposition per speed serves the poles and every line) and ``gamma^2`` the measured coherence.

A residual whose group resolution is right is of order one; :mod:`.fit` sets ``sigma_g`` from the
rms of the group at the fit, never below the group's floor (:data:`SIGMA_FLOORS`): a pole's
frequency is not known better than a tenth of a frequency line (the local rational fits of
:mod:`~hdd_spindle_sim.analysis.modal_fit` miss the model's exact poles by up to that on
noise-free FRFs, through the neighbouring modes' tails), its damping not better than 1 %, an FRF
line not better than 1 % of its band (the impact-test estimate's accuracy at the resonances,
tests/analysis/test_rig_frf_accuracy.py).

The model at ``x`` is assembled from the config the parameters give (:class:`.parameters.ParameterSpace`);
the reduced disk is reused while no disk property but its damping changes.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict

import numpy as np
import numpy.typing as npt

from hdd_spindle_sim.analysis.waterfall import Waterfall
from hdd_spindle_sim.config import SpindleConfig
from hdd_spindle_sim.model.disk import DiskComponent, assemble_disk, with_density
from hdd_spindle_sim.model.spindle import SpindleModel, assemble_spindle
from hdd_spindle_sim.solve.frf import hammer_point, modal_receptance, vibrometer_point
from hdd_spindle_sim.units import TWO_PI

from .bands import Band
from .parameters import ParameterSpace
from .poles import IdentifiedPoles, pair_modes

__all__ = ["RESIDUAL_KINDS", "GROUPS", "SIGMA_FLOORS", "CalibrationResidual"]

RESIDUAL_KINDS = ("poles", "frf")
GROUPS = ("pole_frequency", "pole_damping", "frf")
SIGMA_FLOORS = {"pole_frequency": 0.1, "pole_damping": 0.01, "frf": 0.01}   # pole_frequency: x line spacing


class _ModelCache:
    """Assemble spindle models, keeping the last few reduced disks (they cost most of an assembly).

    A disk that differs from a kept one only in density (or damping, which the spindle assembly
    applies) is derived from it exactly (:func:`~hdd_spindle_sim.model.disk.with_density`).
    """

    def __init__(self, size: int = 8) -> None:
        self._disks: OrderedDict = OrderedDict()
        self._size = size

    def model(self, config: SpindleConfig) -> SpindleModel:
        key = dataclasses.replace(config.disk, modal_damping_ratio=0.0, density_kg_m3=1.0)
        disk: DiskComponent | None = self._disks.get(key)
        if disk is None:
            disk = assemble_disk(config.disk)
            self._disks[key] = disk
            if len(self._disks) > self._size:
                self._disks.popitem(last=False)
        else:
            self._disks.move_to_end(key)
        if disk.config.density_kg_m3 != config.disk.density_kg_m3:
            disk = with_density(disk, config.disk.density_kg_m3)
        return assemble_spindle(config, disk=disk)


class CalibrationResidual:
    """``(x) -> residual vector`` over every measured speed at once (module notes).

    Parameters
    ----------
    space : ParameterSpace
    waterfall : Waterfall
        The measurement.
    bands : list of Band
    poles : IdentifiedPoles, optional
        Needed for ``"poles"`` in ``kinds``.
    kinds : tuple of str
        Any of :data:`RESIDUAL_KINDS`.
    max_frequency_hz : float
        Highest model mode computed for the pairing [Hz].
    exponential_tau_s : float, optional
        Exponential window of the measured FRFs [s]; the model's receptance is windowed alike.
    """

    def __init__(self, space: ParameterSpace, waterfall: Waterfall, bands: list[Band], *,
                 poles: IdentifiedPoles | None, kinds: tuple[str, ...], max_frequency_hz: float,
                 exponential_tau_s: float | None = None) -> None:
        self.space = space
        self.tau = exponential_tau_s
        self.waterfall = waterfall
        self.bands = bands
        self.poles = poles if "poles" in kinds else None
        self.kinds = kinds
        self.max_frequency_hz = float(max_frequency_hz)
        self.n_evaluations = 0
        self._cache = _ModelCache()
        f = waterfall.frequency_hz
        self.line_spacing_hz = float(f[1] - f[0])
        self._frf_rows: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        band_ids = []
        if "frf" in kinds:
            for i in sorted({b.speed_index for b in bands}):
                mine = [b for b in bands if b.speed_index == i]
                band_ids += [np.full(len(b.lines), k, dtype=np.int64) for k, b in enumerate(bands)
                             if b.speed_index == i]
                lines = np.concatenate([b.lines for b in mine])
                norm = np.concatenate([np.full(len(b.lines), np.sqrt(np.mean(np.abs(waterfall.H[i, b.lines]) ** 2)))
                                       for b in mine])
                weight = np.sqrt(np.clip(waterfall.coherence[i, lines], 0.0, 1.0)) / norm
                self._frf_rows[i] = (lines, weight, waterfall.H[i, lines])
        self._band_ids = np.concatenate(band_ids) if band_ids else np.zeros(0, dtype=np.int64)
        self.groups = tuple(g for g in GROUPS if (g == "frf" and "frf" in kinds)
                            or (g != "frf" and self.poles is not None))
        self.sigma = {g: self.floor(g) for g in self.groups}

    def floor(self, group: str) -> float:
        """The smallest resolution ``sigma`` of ``group`` (module notes)."""
        return SIGMA_FLOORS[group] * (self.line_spacing_hz if group == "pole_frequency" else 1.0)

    def model(self, x: npt.ArrayLike) -> SpindleModel:
        """The spindle model at the scaled parameters ``x``."""
        return self._cache.model(self.space.config(x))

    def _points(self, model: SpindleModel) -> tuple[np.ndarray, np.ndarray]:
        hp, vp = hammer_point(model), vibrometer_point(model)
        return (model.point_vector(hp.disk_index, hp.radius_m, hp.angle_rad)[0],
                model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0])

    def paired_poles(self, model: SpindleModel) -> tuple[np.ndarray, np.ndarray]:
        """Damped frequency [Hz] and damping ratio of the model mode paired with each identified pole."""
        return self._evaluate(model, poles_only=True)[0]

    def _evaluate(self, model: SpindleModel, poles_only: bool = False):
        b, c = self._points(model)
        p = self.poles
        f_model = np.full(len(p) if p is not None else 0, np.nan)
        z_model = np.full(len(f_model), np.nan)
        frf_parts = []
        speeds = set() if p is None else set(np.unique(p.speed_index).tolist())
        if not poles_only:
            speeds |= set(self._frf_rows)
        top = TWO_PI * self.max_frequency_hz
        for i in sorted(speeds):
            mr = modal_receptance(model, float(self.waterfall.speed_rad_s[i]), b, c)
            if p is not None and i in p.index_of_speed:
                lam = mr.eigenvalues
                keep = np.flatnonzero((lam.imag > 0) & (lam.imag <= top))
                shapes, lam = mr.shapes[:, keep], lam[keep]
                freq = lam.imag / TWO_PI
                for j in p.index_of_speed[i]:
                    k = pair_modes(shapes, freq, p.reference_shapes[:, j], p.frequency_hz[j])
                    f_model[j], z_model[j] = freq[k], -lam[k].real / abs(lam[k])
            if not poles_only and i in self._frf_rows:
                lines, weight, h_meas = self._frf_rows[i]
                h = mr.H(self.waterfall.frequency_hz[lines], exponential_tau_s=self.tau)
                frf_parts.append(weight * (h - h_meas))
        return (f_model, z_model), frf_parts

    def raw(self, x: npt.ArrayLike, model: SpindleModel | None = None) -> dict[str, np.ndarray]:
        """Unscaled residuals by group at ``x`` (module notes for the units)."""
        self.n_evaluations += 1
        model = self.model(x) if model is None else model
        (f_model, z_model), frf_parts = self._evaluate(model, poles_only="frf" not in self.kinds)
        out: dict[str, np.ndarray] = {}
        if self.poles is not None:
            out["pole_frequency"] = f_model - self.poles.frequency_hz
            out["pole_damping"] = z_model / self.poles.damping_ratio - 1.0
        if "frf" in self.kinds:
            r = np.concatenate(frf_parts)
            out["frf"] = np.concatenate([r.real, r.imag])
        return out

    def scaled(self, raw: dict[str, np.ndarray]) -> np.ndarray:
        """The residual vector of unscaled group residuals ``raw``: each group over its ``sigma``."""
        return np.concatenate([raw[g] / self.sigma[g] for g in self.groups])

    def __call__(self, x: npt.ArrayLike) -> np.ndarray:
        return self.scaled(self.raw(x))

    def observation_change(self, r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
        """How much each observation differs between two scaled residual vectors, in resolutions.

        An observation is a pole's frequency or damping (``|r_a - r_b|`` of its entry), or one band
        of FRF lines (the rms over its lines of ``|r_a - r_b|``, real and imaginary part together).
        """
        d = np.asarray(r_a) - np.asarray(r_b)
        n_pole = 2 * len(self.poles) if self.poles is not None else 0
        out = [np.abs(d[:n_pole])]
        if "frf" in self.kinds and self._band_ids.size:
            n = self._band_ids.size
            mag2 = d[n_pole:n_pole + n] ** 2 + d[n_pole + n:n_pole + 2 * n] ** 2
            counts = np.bincount(self._band_ids)
            used = counts > 0
            out.append(np.sqrt(np.bincount(self._band_ids, weights=mag2)[used] / counts[used]))
        return np.concatenate(out)
