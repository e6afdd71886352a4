# BearingLines: ball-bearing defect / waviness excitation frequencies at the current speed.
# Units: SI. Speed in rad/s, frequencies in Hz.
# Layout: Fast CDR aligns to 8 bytes after the length word of an EMPTY float64[], other CDR
# readers (rosbags, mcap_ros2) do not. So each float64[] follows a small scalar that leaves its
# length word ending on an 8-byte boundary; then empty arrays decode the same everywhere
# (checked by tests/nodes/test_interfaces.py). Keep this when adding fields.

std_msgs/Header header
# Spin speed the lines were computed for [rad/s].
float64 speed_rad_s
# Number of lines (= len(frequency_hz) = len(names) = len(direction)).
uint8 n_lines
# Line frequencies [Hz].
float64[] frequency_hz
# Whirl direction of each line: +1 forward, -1 backward, 0 none.
int8[] direction
# Line names, e.g. "ftf", "bpfo", "bpfi", "bsf".
string[] names
