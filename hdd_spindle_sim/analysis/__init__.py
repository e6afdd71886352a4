"""Signal analysis of measured (simulated) rig data: impact records, windows, FRF estimates.

Pure numpy/scipy; imports only point downward (see :mod:`hdd_spindle_sim`).
"""

from hdd_spindle_sim.analysis.frf_estimate import (
    AveragedSpectra,
    FrfEstimate,
    averaged_spectra,
    convert_frf,
    estimate_frf,
    frf_from_transient,
)
from hdd_spindle_sim.analysis.impacts import (
    ImpactRecord,
    accepted_records,
    cut_impact_records,
    detect_impacts,
)
from hdd_spindle_sim.analysis.windows import (
    ImpactWindow,
    exponential_tau_for_end_value,
    exponential_window,
    exponential_window_added_damping,
    exponential_window_damping_correction,
    exponential_window_pole_correction,
    force_window,
    impact_windows,
)

__all__ = [
    "AveragedSpectra",
    "FrfEstimate",
    "ImpactRecord",
    "ImpactWindow",
    "accepted_records",
    "averaged_spectra",
    "convert_frf",
    "cut_impact_records",
    "detect_impacts",
    "estimate_frf",
    "exponential_tau_for_end_value",
    "exponential_window",
    "exponential_window_added_damping",
    "exponential_window_damping_correction",
    "exponential_window_pole_correction",
    "force_window",
    "frf_from_transient",
    "impact_windows",
]
