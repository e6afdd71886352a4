# Tolerance study of the paper's Example 2 (Yang & Chen 2002, Sec. 6.2): how robust is the safe
# operating window (nominal 7120-7953 rpm) to manufacturing tolerances?
#   hdd-spindle-rig study config/study_example2.yaml --out runs/study_example2
# The tolerances are ours (the paper gives none): typical of ball-bearing preload scatter, disk
# substrate thickness and alloy density, bearing contact angle and hub machining.
config: paper_example2.yaml          # relative to this file
method: monte_carlo
samples: 400
seed: 11
out_of_range: refuse                 # a sampled value outside a field's physical range stops the study
parameters:
  bearings.radial_stiffness_n_m: {dist: normal, mean: 3.0e7, std: 1.5e6}          # preload scatter: 5 %
  bearings.axial_stiffness_n_m: {dist: normal, mean: 2.5e7, std: 1.25e6}          # 5 %
  disk.thickness_m: {dist: uniform, low: 7.8e-4, high: 8.2e-4}                    # 0.8 mm +/- 20 um
  disk.density_kg_m3: {dist: truncated_normal, mean: 2700.0, std: 15.0, low: 2670.0, high: 2730.0}
  bearings.contact_angle_deg: {dist: triangular, low: 22.65, mode: 23.65, high: 24.65}
  hub.diametral_inertia_kg_m2: {dist: lognormal, mean: 2.38e-6, std: 7.0e-8}      # 3 %
outputs:
  modes_at_rpm: [7200]
  max_frequency_hz: 1500
  safe_window: {rpm: "6000:8500:10", target_rpm: 7500}
