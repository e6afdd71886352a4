"""Calibration of the spindle model to measured FRFs (``hdd-spindle-rig calibrate``).

Bounded nonlinear least squares of config keys on the identified poles and/or the FRFs in the
resonance bands of a measurement, over all its speeds at once, multi-start, with standard errors,
correlations and a report of what the data cannot identify. See :mod:`.calibration`.
"""

from hdd_spindle_sim.calibrate.calibration import Calibration, calibrate

__all__ = ["Calibration", "calibrate"]
