"""Steady-state runout predicted from the model, without simulation: RRO orders and NRRO lines per sensor.

At a constant speed ``Omega`` the rotor angle is ``phi = Omega t`` and every source is a sum of
sinusoids, so each sensor's steady state follows from the receptances
(:func:`~hdd_spindle_sim.solve.frf.receptance`) at the source's frequency:

- **RRO, order 1**: the static unbalance, the couple unbalance and the disk skew
  (:mod:`~hdd_spindle_sim.model.runout_forcing`) through the receptance at ``Omega``, plus the
  order-1 kinematic runout (disk runout on the LDV, hub eccentricity on the probes);
- **RRO, order k >= 2**: kinematic only (the disk's and the hub's out-of-roundness);
- **NRRO lines**: each configured waviness line (eq. 22-30, :mod:`~hdd_spindle_sim.model.bearings`)
  through the receptance at the line's frequency; its amplitude (the line phases are arbitrary);
- **NRRO of disk flutter** (:mod:`~hdd_spindle_sim.model.disk_flutter`): a random force on each
  loaded disk ``d`` with the one-sided PSD ``S(f)``, the disks independent, so each sensor's flutter
  response has the variance ``sigma^2 = int sum_d |H_d(f)|^2 S(f) df`` over the band
  (:func:`flutter_nrro_rms_m`). It is Gaussian and not synchronous, so a record's NRRO 3-sigma is
  ``3 sigma`` when flutter dominates the NRRO.

Each order is ``c_k`` with the sensor reading ``sum_k Re(c_k e^{i k phi})`` = ``A_k cos(k phi + psi_k)``:
``amplitude_m = |c_k|`` (zero-to-peak) and ``phase_deg = angle(c_k)``, of a cosine of the rotor angle
from the index (docs/runout.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.integrate
import scipy.linalg

from ..model.bearings import waviness_directions, waviness_lines, waviness_phasors
from ..model.disk_flutter import flutter_directions, flutter_psd_n2_per_hz
from ..model.runout_forcing import (SENSORS, RotatingSources, kinematic_phasors, load_directions, load_phasors,
                                    probe_rows)
from ..model.spindle import SpindleModel
from ..units import TWO_PI
from .frf import receptance, vibrometer_point


@dataclass(frozen=True)
class PredictedOrder:
    """One RRO order of one sensor: ``c_k`` [m] and, for order 1, the part of each source."""

    order: int
    phasor_m: complex
    sources_m: dict[str, complex]

    @property
    def amplitude_m(self) -> float:
        return float(abs(self.phasor_m))

    @property
    def phase_deg(self) -> float:
        return float(np.degrees(np.angle(self.phasor_m)))


@dataclass(frozen=True)
class PredictedLine:
    """One NRRO (waviness) line of one sensor: its name, frequency [Hz] and amplitude [m] (zero-to-peak)."""

    name: str
    frequency_hz: float
    amplitude_m: float


@dataclass(frozen=True)
class RunoutPrediction:
    """Predicted steady-state runout at ``speed_rad_s``, by sensor (:data:`SENSORS`); ``flutter_rms_m``
    the rms [m] of the disk flutter's NRRO per sensor (empty without flutter)."""

    speed_rad_s: float
    orders: dict[str, list[PredictedOrder]]
    lines: dict[str, list[PredictedLine]]
    flutter_rms_m: dict[str, float]


def sensor_rows(model: SpindleModel) -> npt.NDArray[np.float64]:
    """Output rows ``(3, n_dof)`` of :data:`SENSORS`: the LDV's axial displacement, the probes' u_x, u_y."""
    vp = vibrometer_point(model)
    ldv = model.point_vector(vp.disk_index, vp.radius_m, vp.angle_rad)[0]
    return np.vstack([ldv, probe_rows(model)])


def _source_phasors(model: SpindleModel, speed_rad_s: float) -> dict[str, npt.NDArray[np.complex128]]:
    """Order-1 response ``(3,)`` of each forcing source (static, couple, skew) at ``speed_rad_s``."""
    h = receptance(model, speed_rad_s, speed_rad_s / TWO_PI, load_directions(model), sensor_rows(model))[:, :, 0]
    src = RotatingSources.from_config(model.config)
    parts = {"unbalance_static": RotatingSources(src.static_kg_m, 0j, 0j),
             "unbalance_couple": RotatingSources(0j, src.couple_kg_m2 - src.skew_kg_m2, 0j),
             "disk_skew": RotatingSources(0j, src.skew_kg_m2, src.skew_kg_m2)}
    return {name: h @ load_phasors(part, speed_rad_s) for name, part in parts.items()}


def _orders(model: SpindleModel, speed_rad_s: float) -> dict[str, list[PredictedOrder]]:
    forced = _source_phasors(model, speed_rad_s)
    kinematic = kinematic_phasors(model.config)
    out: dict[str, list[PredictedOrder]] = {}
    for j, sensor in enumerate(SENSORS):
        orders_k = sorted({1, *kinematic[sensor]})
        rows = []
        for k in orders_k:
            parts = {name: complex(v[j]) for name, v in forced.items()} if k == 1 else {}
            parts["kinematic"] = kinematic[sensor].get(k, 0j)
            rows.append(PredictedOrder(order=k, phasor_m=complex(sum(parts.values())), sources_m=parts))
        out[sensor] = rows
    return out


def _lines(model: SpindleModel, speed_rad_s: float) -> dict[str, list[PredictedLine]]:
    cfg = model.config
    if not cfg.waviness.enabled:
        return {sensor: [] for sensor in SENSORS}
    lines, amps = waviness_lines(model, speed_rad_s)
    phasors = waviness_phasors(lines, amps, cfg.bearings.contact_angle_rad)      # (n_lines, 3)
    freqs = np.array([line.frequency_hz for line in lines])
    h = receptance(model, speed_rad_s, freqs, waviness_directions(model), sensor_rows(model))  # (3, 3, n_lines)
    response = np.einsum("oif,fi->of", h, phasors)
    return {sensor: [PredictedLine(line.name, float(line.frequency_hz), float(abs(response[j, i])))
                     for i, line in enumerate(lines)] for j, sensor in enumerate(SENSORS)}


#: Grid lines per half-power half-width of the sharpest mode near the band (Simpson's rule on the
#: receptance's squared magnitude: below 1e-4 of a resonance's area).
LINES_PER_HALF_WIDTH = 8


def flutter_grid_hz(model: SpindleModel, speed_rad_s: float) -> npt.NDArray[np.float64]:
    """An odd number of uniform frequencies over the flutter band, fine enough for every mode near it:
    ``LINES_PER_HALF_WIDTH`` lines per half-power half-width ``|Re lambda| / 2 pi`` (at least 401
    lines, at most 2**20)."""
    fl = model.config.disk_flutter
    band = fl.f_high_hz - fl.f_low_hz
    lam = scipy.linalg.eigvals(model.state_space(speed_rad_s)[0])
    f_mode, half = np.abs(lam.imag) / TWO_PI, np.abs(lam.real) / TWO_PI
    near = (f_mode > fl.f_low_hz - 20 * half) & (f_mode < fl.f_high_hz + 20 * half) & (half > 0)
    step = min([band / 400.0, *(half[near] / LINES_PER_HALF_WIDTH)])
    n = int(min(2**20, np.ceil(band / step))) // 2 * 2 + 1
    return np.linspace(fl.f_low_hz, fl.f_high_hz, n)


def flutter_nrro_rms_m(model: SpindleModel, speed_rad_s: float) -> dict[str, float]:
    """The rms [m] of each sensor's response to the disk flutter at ``speed_rad_s``:
    ``sqrt(int sum_d |H_d(f)|^2 S df)`` over the band, ``H_d`` the receptance from disk ``d``'s
    sector-pressure force to the sensor (module docstring); empty without flutter."""
    fl = model.config.disk_flutter
    if not fl.enabled:
        return {}
    f = flutter_grid_hz(model, speed_rad_s)
    h = receptance(model, speed_rad_s, f, flutter_directions(model), sensor_rows(model))   # (3, n_disks, n_f)
    variance = scipy.integrate.simpson(np.sum(np.abs(h) ** 2, axis=1) * flutter_psd_n2_per_hz(model.config, f), x=f,
                                       axis=-1)
    return {sensor: float(np.sqrt(v)) for sensor, v in zip(SENSORS, variance)}


def predict_runout(model: SpindleModel, speed_rad_s: float, *, flutter: bool = True) -> RunoutPrediction:
    """Steady-state RRO orders and NRRO lines of every sensor at ``speed_rad_s`` (module docstring);
    ``flutter=False`` leaves out the disk flutter's rms (its eigenvalues and band integral)."""
    return RunoutPrediction(speed_rad_s=float(speed_rad_s), orders=_orders(model, speed_rad_s),
                            lines=_lines(model, speed_rad_s),
                            flutter_rms_m=flutter_nrro_rms_m(model, speed_rad_s) if flutter else {})
