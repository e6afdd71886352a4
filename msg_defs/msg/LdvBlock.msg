# LdvBlock: a block of virtual laser-Doppler-vibrometer (LDV) samples.
# The LDV measures the axial (out-of-plane) disk-surface motion at a ground-fixed spot.
# Units: SI. Displacement in m, velocity in m/s, angles in rad, radii in m, rate in Hz.
# header.stamp is the time of the first sample; sample k is at stamp + k / sample_rate_hz.
# Layout: Fast CDR aligns to 8 bytes after the length word of an EMPTY float64[], other CDR
# readers (rosbags, mcap_ros2) do not. So each float64[] follows a small scalar that leaves its
# length word ending on an 8-byte boundary; then empty arrays decode the same everywhere
# (checked by tests/nodes/test_interfaces.py). Keep this when adding fields.

std_msgs/Header header
# Index of the first sample of this block in the continuous sample stream (0-based).
uint64 first_sample_index
# Sample rate [Hz].
float64 sample_rate_hz
# Radial position of the laser spot, ground-fixed [m].
float64 spot_radius_m
# Angular position of the laser spot, ground-fixed [rad].
float64 spot_angle_rad
# Which disk of the spindle stack is measured, counted upward along the spin axis: 0 = the
# lowest disk, n_disks - 1 = the top disk (config stack.n_disks; the rig uses the top disk).
uint8 disk_index
# Axial displacement samples [m].
float64[] displacement_m
# Number of samples in this block (= len(displacement_m)).
uint32 n_samples
# Axial velocity samples [m/s] (same length as displacement_m, or empty if not measured).
float64[] velocity_m_s
# Standard deviation of the added measurement noise on displacement [m] (scalar last).
float64 noise_floor_m
