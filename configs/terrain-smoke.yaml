# The terrain study (configs/terrain.yaml) shrunk so the whole pipeline runs in about a minute (used by the tests):
# one speed, two temperatures, one road, short runs.
problem: isu-terrain
run:
  name: terrain-smoke
terrain:
  speeds_m_s: [10]
  temperatures_C: [20, 120]
  seeds: [1]
  limit_speeds_m_s: [4, 8, 12]
  t_settle_s: 2.0
  t_window_s: 6.0
study:                    # the sinusoid smoke study's (configs/smoke.yaml), for the table of both studies
  temperatures_C: [20, 120]
  frequencies_Hz: [2]
  amplitude_m: 0.05
sample:
  n_samples: 30
  seed: 7
simulate:
  n_jobs: 2
  batch_size: 5
  progress: false
fit:
  candidates: [gp_composed, gp]
  cv_folds: 3
sensitivity:
  n_base: 512
  n_resamples: 20
optimize:
  pop_size: 24
  n_gen: 15
refine:
  max_rounds: 2
  batch_size: 4
  boundary_designs: 1
  max_designs: 8
  n_jobs: 2
verify:
  verify_front: true
  front_points: 6
audit:
  pop_size: 12
  n_gen: 4
  batch_size: 4
  n_jobs: 2
