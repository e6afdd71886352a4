# LdvBlock: a block of virtual laser-Doppler-vibrometer (LDV) samples.
# The LDV measures the axial (out-of-plane) disk-surface motion at a ground-fixed spot.
# Units: SI. Displacement in m, velocity in m/s, angles in rad, radii in m, rate in Hz.
# header.stamp is the time of the first sample; sample k is at stamp + k / sample_rate_hz.

std_msgs/Header header
# Index of the first sample of this block in the continuous sample stream (0-based).
uint64 first_sample_index
# Sample rate [Hz].
float64 sample_rate_hz
# Which disk of the spindle stack is measured (0 = top disk).
uint8 disk_index
# Radial position of the laser spot, ground-fixed [m].
float64 spot_radius_m
# Angular position of the laser spot, ground-fixed [rad].
float64 spot_angle_rad
# Axial displacement samples [m].
float64[] displacement_m
# Axial velocity samples [m/s] (same length as displacement_m).
float64[] velocity_m_s
# Standard deviation of the added measurement noise on displacement [m] (scalar last: see ROS.md).
float64 noise_floor_m
