# Which bearing design widens the safe window of the paper's Example 2 around 7200 rpm?
#   hdd-spindle-rig study config/study_example2_bearing.yaml --out runs/study_example2_bearing
# Differential evolution over the radial stiffness and the contact angle (our bounds: the paper
# gives one design), maximising the distance from 7200 rpm to the nearer edge of its safe range.
config: paper_example2.yaml
method: optimise
seed: 5
parameters:
  bearings.radial_stiffness_n_m: {bounds: [1.5e7, 6.0e7]}
  bearings.contact_angle_deg: {bounds: [10.0, 35.0]}
objective: {maximise: safe_margin_rpm}
optimiser: {maxiter: 10, popsize: 6}
outputs:
  max_frequency_hz: 1500
  safe_window: {rpm: "6000:8500:10", target_rpm: 7200}
