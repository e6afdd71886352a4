# ForceBlock: a block of instrumented-hammer force samples.
# Units: SI. Force in N, angles in rad, radii in m, rate in Hz.
# header.stamp is the time of the first sample; sample k is at stamp + k / sample_rate_hz.

std_msgs/Header header
# Index of the first sample of this block in the continuous sample stream (0-based).
uint64 first_sample_index
# Sample rate [Hz].
float64 sample_rate_hz
# Which disk of the spindle stack is struck (0 = top disk).
uint8 disk_index
# Radial position of the impact point, ground-fixed [m].
float64 point_radius_m
# Angular position of the impact point, ground-fixed [rad].
float64 point_angle_rad
# Axial force samples applied to the disk [N].
float64[] force_n
# Number of impacts whose first nonzero sample lies in this block (scalar last: see ROS.md).
uint32 n_impacts_started
