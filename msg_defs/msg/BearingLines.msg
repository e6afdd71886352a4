# BearingLines: ball-bearing defect / waviness excitation frequencies at the current speed.
# Units: SI. Speed in rad/s, frequencies in Hz.

std_msgs/Header header
# Spin speed the lines were computed for [rad/s].
float64 speed_rad_s
# Line names, e.g. "ftf", "bpfo", "bpfi", "bsf" (same length as frequency_hz).
string[] names
# Line frequencies [Hz].
float64[] frequency_hz
# Whirl direction of each line: +1 forward, -1 backward, 0 none.
int8[] direction
# Number of lines (= len(names)) (scalar last: see ROS.md).
uint8 n_lines
