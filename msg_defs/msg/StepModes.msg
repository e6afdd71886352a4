# StepModes: the modes identified in one sweep step's FRF, each beside the model's (the analyzer's
# per-step modal fit, hdd_spindle_sim.analysis.step_modes). One entry per visible model mode.
# Units: SI. Frequencies are damped frequencies Im(lambda)/2pi in Hz, damping ratios dimensionless.
# A mode not identified has identified[i] = 0 and 0 in frequency_hz and damping_ratio (no NaN:
# Foxglove's readers and plots flag non-finite values); min_coherence is 0 for a mode with no fit
# band. Layout: as Frf.msg, each float64[] follows a scalar that leaves its length word ending on an
# 8-byte boundary (empty arrays decode the same in every CDR reader).

std_msgs/Header header
# Spin speed of the step [rad/s].
float64 speed_rad_s
# Index of the sweep step (0-based), as in Frf.step_index.
uint32 step_index
# The model's damped frequencies at the step's speed [Hz].
float64[] model_frequency_hz
# Number of visible model modes (the length of every array).
uint32 n_modes
# The model's damping ratios [-].
float64[] model_damping_ratio
# Number of modes identified (the ones in identified).
uint32 n_identified
# Identified damped frequencies [Hz] (0: not identified).
float64[] frequency_hz
# Number of modes near a bearing-line crossing (non-empty crossing_lines).
uint32 n_near_crossing
# Identified damping ratios [-], the exponential window's damping removed exactly.
float64[] damping_ratio
# 1 if an exponential window was undone on the poles.
uint32 window_corrected
# Lowest coherence over each mode's fit band [-].
float64[] min_coherence
# Time constant of the exponential window undone [s] (0: none).
float64 exponential_tau_s
# Model mode labels, e.g. "(0,1) unbalanced backward".
string[] labels
# Per mode: the bearing defect line near it ("" if none).
string[] crossing_lines
# Per mode: 1 if identified in this step's FRF, 0 if not.
uint8[] identified
