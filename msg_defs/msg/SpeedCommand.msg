# SpeedCommand: ask the spindle to ramp to a new speed.
# Units: SI. Speed in rad/s, ramp rate in rad/s^2.

std_msgs/Header header
# Target spin speed [rad/s] (>= 0).
float64 target_speed_rad_s
# Magnitude of the speed ramp rate [rad/s^2] (> 0).
float64 ramp_rate_rad_s2
