# Frf: an estimated frequency-response function (receptance) from hammer force to LDV response.
# Units: SI. Frequencies in Hz, speed in rad/s, receptance in m/N; coherence is dimensionless (0..1).

std_msgs/Header header
# Spin speed at which the FRF was measured [rad/s].
float64 speed_rad_s
# Index of the sweep step this FRF belongs to (0-based).
uint32 step_index
# Number of impacts averaged.
uint32 n_averages
# Estimator: "H1" (Pxy/Pxx), "H2" (Pyy/Pyx) or "Hv".
string estimator
# Response quantity of the numerator: "displacement".
string response_quantity
# Frequency axis [Hz].
float64[] frequency_hz
# Real part of the receptance [m/N] (same length as frequency_hz).
float64[] response_real_m_per_n
# Imaginary part of the receptance [m/N] (same length as frequency_hz).
float64[] response_imag_m_per_n
# Ordinary coherence, dimensionless in [0, 1] (same length as frequency_hz).
float64[] coherence
# Frequency resolution of the estimate [Hz] (scalar last: see ROS.md).
float64 frequency_resolution_hz
