"""Which sweep steps of a spindle on fluid-dynamic bearings run at an unstable speed, and the growing mode.

A step is **unstable** when, at its speed, an eigenvalue of the state matrix lies in the right half
plane (damping ratio below :data:`~hdd_spindle_sim.solve.modal.UNSTABLE_DAMPING_RATIO`): its free
response grows as ``exp(Re(lambda) t)`` (oil whirl: cross-coupled journal stiffness feeding a forward
whirl; :mod:`~hdd_spindle_sim.solve.stability`). The growing mode is named by the least damped
eigenvalue's label (:func:`~hdd_spindle_sim.solve.stability.least_damped_mode`), with its damped
frequency, logarithmic decrement (negative) and growth rate ``Re(lambda)`` [1/s]. Ball bearings never
make a mode grow, so with them no step is looked at.

With ``bearings.fdb.on_unstable: stop`` the sweep ends before its first unstable step (:func:`sweep_plan`:
the rig does not spin the spindle into oil whirl); with ``continue`` (the default) it runs every step,
and the report marks the unstable ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..config import SpindleConfig
from ..model.spindle import SpindleModel
from ..solve.modal import UNSTABLE_DAMPING_RATIO
from ..solve.stability import least_damped_mode, least_damping_at
from ..units import rad_s_to_rpm, reported_rpm


@dataclass(frozen=True)
class GrowingMode:
    """The least damped mode at a speed where it grows (module docstring)."""

    speed_rad_s: float
    mode_label: str
    frequency_hz: float          # damped frequency Im(lambda) / 2 pi (0 for a divergence)
    log_decrement: float         # -2 pi Re(lambda) / Im(lambda) < 0 (-inf for a divergence)
    growth_rate_1_s: float       # Re(lambda) > 0

    def describe(self) -> str:
        """``"lateral forward grows at 60.0 Hz (log decrement -0.043)"``."""
        return (f"{self.mode_label} grows at {self.frequency_hz:.1f} Hz (log decrement "
                f"{self.log_decrement:.3g}, growth rate {self.growth_rate_1_s:.3g} 1/s)")

    def as_dict(self) -> dict:
        """The report's form (``log_decrement`` None for a divergence)."""
        return {"speed_rpm": reported_rpm(self.speed_rad_s), "mode_label": self.mode_label,
                "frequency_hz": self.frequency_hz,
                "log_decrement": self.log_decrement if math.isfinite(self.log_decrement) else None,
                "growth_rate_1_s": self.growth_rate_1_s}


def growing_mode(model: SpindleModel, speed_rad_s: float) -> GrowingMode | None:
    """The mode growing at ``speed_rad_s`` [rad/s], or None when every mode decays there (or the
    bearings are ball bearings)."""
    if model.fluid is None:
        return None
    zeta, lam = least_damping_at(model, float(speed_rad_s))
    if not zeta < UNSTABLE_DAMPING_RATIO:
        return None
    label, frequency_hz = least_damped_mode(model, float(speed_rad_s))
    log_dec = -2.0 * math.pi * lam.real / lam.imag if lam.imag > 0 else -math.inf
    return GrowingMode(speed_rad_s=float(speed_rad_s), mode_label=label, frequency_hz=frequency_hz,
                       log_decrement=float(log_dec), growth_rate_1_s=float(lam.real))


def unstable_steps(model: SpindleModel, speeds_rad_s: npt.ArrayLike) -> dict[int, GrowingMode]:
    """``{step_index: growing mode}`` of the steps at ``speeds_rad_s`` whose speed is unstable."""
    out = {}
    for i, w in enumerate(np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))):
        g = growing_mode(model, float(w))
        if g is not None:
            out[i] = g
    return out


def sweep_plan(config: SpindleConfig, model: SpindleModel) -> tuple[list[float], tuple[int, GrowingMode] | None]:
    """The speeds the sweep runs and, when ``bearings.fdb.on_unstable`` is ``stop`` and a planned step is
    unstable, ``(step_index, growing mode)`` of the first such step, where the sweep ends (before it)."""
    speeds = config.sweep.speeds_rad_s()
    if config.bearings.type != "fdb" or config.bearings.fdb.on_unstable != "stop":
        return speeds, None
    for i, w in enumerate(speeds):
        g = growing_mode(model, w)
        if g is not None:
            return speeds[:i], (i, g)
    return speeds, None


def stop_message(stop: tuple[int, GrowingMode]) -> str:
    """Where and why a sweep with ``on_unstable: stop`` ended (the second item of :func:`sweep_plan`)."""
    index, g = stop
    return f"sweep stopped before step_index {index} ({rad_s_to_rpm(g.speed_rad_s):.0f} rpm): unstable, {g.describe()}"


def steps_to_run(config: SpindleConfig) -> int:
    """How many steps the configured sweep runs (:func:`sweep_plan`; the model is built only for
    fluid-dynamic bearings with ``on_unstable: stop``)."""
    if config.bearings.type != "fdb" or config.bearings.fdb.on_unstable != "stop":
        return len(config.sweep.speeds_rad_s())
    from ..model.spindle import assemble_spindle

    return len(sweep_plan(config, assemble_spindle(config))[0])
