# ImpactCommand: ask the virtual hammer for one impact (half-sine force pulse).
# Units: SI. Force in N, duration in s.

std_msgs/Header header
# Peak force of the pulse [N] (> 0).
float64 peak_force_n
# Duration of the pulse [s] (> 0).
float64 duration_s
# Caller-chosen identifier echoed in logs.
uint32 impact_id
