"""Disk flutter on the virtual rig: the flutter forces' response, superposed on the rest of the plant.

Only with ``disk_flutter`` on (a PSD > 0) does the rig's
:class:`~hdd_spindle_sim.rig.simulator.SpindleSimulator` make a :class:`FlutterChannel`; otherwise
nothing changes, bit for bit. The model is linear, so the flutter's response is stepped by an
:class:`~hdd_spindle_sim.solve.time_response.ExactStepper` of its own (one input per loaded disk,
the sector-pressure directions of :func:`~hdd_spindle_sim.model.disk_flutter.flutter_directions`,
the same outputs as the rig's stepper) at the same held speeds, and added to the outputs: the
rig's other inputs keep their closed forms and their samples. The forces are the samples of
:class:`~hdd_spindle_sim.model.disk_flutter.FlutterForce` at the absolute sample indices, held
linearly between samples (first-order hold) as every rig input is; that hold passes a line at
``f`` with the amplitude gain ``sinc(f / fs)^2`` (0.5 % low at 650 Hz and 16384 Hz). The stepper starts
at rest with the force of sample ``-1`` (the period's last) as its previous input, so the force
history is the periodic one from the first interval on.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..model.disk_flutter import FlutterForce, flutter_directions
from ..solve.time_response import ExactStepper

FloatArray = npt.NDArray[np.float64]


def flutter_enabled(config) -> bool:
    """Whether the rig applies disk flutter (``disk_flutter.psd_n2_per_hz`` > 0)."""
    return config.disk_flutter.enabled


class FlutterChannel:
    """The flutter forces of one config's rig and their response at the rig's outputs (module docstring).

    Parameters
    ----------
    model : SpindleModel
    output_matrix : (n_out, 2 n_dof) ndarray
        The rig stepper's output rows (LDV displacement, velocity terms, probes).
    sample_rate_hz : float
    """

    def __init__(self, model, output_matrix: FloatArray, sample_rate_hz: float) -> None:
        self.force = FlutterForce.from_config(model.config)
        self.directions = flutter_directions(model)
        self.stepper = ExactStepper(model, self.directions, sample_rate_hz, output_matrix=output_matrix)
        self.stepper.u_last = self.force.samples(np.array([-1]))[0].copy()

    def step(self, index: npt.NDArray[np.int64], speed_rad_s: float) -> FloatArray:
        """The outputs ``(n, n_out)`` of the flutter's response at the samples ``index`` (consecutive,
        following the last stepped), stepped at the held speed ``speed_rad_s``."""
        self.stepper.set_speed(speed_rad_s)
        return self.stepper.step(self.force.samples(index))
