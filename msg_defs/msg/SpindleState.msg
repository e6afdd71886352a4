# SpindleState: low-rate state of the virtual spindle.
# Units: SI. Speeds in rad/s, angle in rad.

std_msgs/Header header
# Current spin speed [rad/s].
float64 speed_rad_s
# Speed the spindle is ramping towards [rad/s].
float64 target_speed_rad_s
# Spin angle of the rotor, wrapped to [0, 2*pi) [rad].
float64 spin_angle_rad
# True once the speed has reached the target and transients have decayed.
bool settled
# True if the bearing-waviness excitation is enabled.
bool waviness_on
# Hammer impacts the rig has started so far (rises in the state that follows an impact's start).
uint32 n_impacts_started
# A command stamped t takes effect at sim time t + command_lead_s [s]; 0: on arrival.
float64 command_lead_s
