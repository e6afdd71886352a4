# ImpactCommand: ask the virtual hammer for one impact (half-sine force pulse), or a series of them.
# Units: SI. Force in N, durations and periods in s.

std_msgs/Header header
# Peak force of the pulse [N] (> 0).
float64 peak_force_n
# Duration of the pulse [s] (> 0).
float64 duration_s
# Caller-chosen identifier echoed in logs (the first impact's, when n_impacts > 1).
uint32 impact_id
# Impacts in the series (0 or 1: one), each period_s after the previous one.
uint32 n_impacts
# Time from one impact of the series to the next [s] (> 0 when n_impacts > 1).
float64 period_s
