# ForceBlock: a block of instrumented-hammer force samples.
# Units: SI. Force in N, angles in rad, radii in m, rate in Hz.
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
# Radial position of the impact point, ground-fixed [m].
float64 point_radius_m
# Angular position of the impact point, ground-fixed [rad].
float64 point_angle_rad
# Which disk of the spindle stack is struck, counted upward along the spin axis: 0 = the
# lowest disk, n_disks - 1 = the top disk (config stack.n_disks; the rig uses the top disk).
uint8 disk_index
# Axial force samples applied to the disk [N].
float64[] force_n
# Number of impacts whose first nonzero sample lies in this block (scalar last).
uint32 n_impacts_started
