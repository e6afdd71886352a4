# Runout: the runout of one sensor at one step of a runout sweep (sweep.mode runout).
# The step's angle-locked record (revolutions x samples_per_revolution samples on the rotor angle
# from the index) analysed: RRO by synchronous averaging, NRRO = total - RRO, the RRO orders, the
# bearing lines by least squares at their frequencies, the largest unexplained NRRO peaks
# (docs/runout.md; report.json key "runout" holds the same numbers).
# Units: SI. Displacements in m (zero-to-peak amplitudes), speed in rad/s, frequencies in Hz.
# Phases in degrees (as the report gives them) of a cosine of the rotor angle, counted from the index in the direction of rotation.
# header.stamp is the sim time of the last sample of the step's record.
# Layout: each float64[] follows a 4-byte scalar that leaves its length word ending on an 8-byte
# boundary, as in LdvBlock (checked by tests/nodes/test_interfaces.py). Keep this when adding fields.

std_msgs/Header header
# Spin speed of the step [rad/s].
float64 speed_rad_s
# Index of the sweep step (0-based).
uint32 step_index
# The RRO: the averaged revolution, samples_per_revolution samples from the index [m].
float64[] rro_m
# Whole revolutions in the record.
uint32 revolutions
# Amplitude of RRO orders 1, 2, ... [m].
float64[] order_amplitude_m
# Angle-locked samples per revolution.
uint32 samples_per_revolution
# Phase of RRO orders 1, 2, ... [deg].
float64[] order_phase_deg
# Number of known bearing lines (= len(line_names)).
uint32 n_lines
# Frequency of each known line [Hz].
float64[] line_frequency_hz
# Lines that fall on a harmonic (not told from RRO: line_on_harmonic).
uint32 n_lines_on_harmonic
# Amplitude of each known line by least squares at its frequency [m]; 0 on a harmonic.
float64[] line_amplitude_m
# Number of unexplained NRRO peaks.
uint32 n_peaks
# Frequency of each unexplained NRRO peak [Hz].
float64[] peak_frequency_hz
# The sensor: 0 ldv_axial, 1 probe_x, 2 probe_y (as the name in sensor).
uint32 sensor_index
# Amplitude of each unexplained NRRO peak [m].
float64[] peak_amplitude_m
# Peak-to-peak of the RRO, with and without its 1x [m].
float64 rro_peak_to_peak_m
float64 rro_peak_to_peak_without_1x_m
# Three times the unbiased standard deviation of the NRRO [m].
float64 nrro_3sigma_m
# The spread over revolutions at each angle, its maximum over angle [m].
float64 nrro_peak_to_peak_m
# The NRRO's amplitude spectrum (zero-to-peak, rectangular window over the record's whole
# revolutions) at the frequencies k * nrro_spectrum_resolution_hz, k = 0, 1, ... (empty in older bags).
# Its resolution: the spin frequency over the revolutions [Hz].
float64 nrro_spectrum_resolution_hz
# Number of NRRO spectrum lines (= len(nrro_spectrum_m)).
uint32 n_nrro_spectrum
# The NRRO amplitude spectrum [m].
float64[] nrro_spectrum_m
# The sensor's name: ldv_axial, probe_x or probe_y.
string sensor
# Names of the known lines (eq. 22-28: outer_backward, ...).
string[] line_names
# 1 where a line falls on a harmonic (its amplitude is unknown, not 0), else 0; no NaN on the
# wire (Foxglove's readers flag non-finite values).
uint8[] line_on_harmonic
