# The paper's study shrunk so the whole pipeline runs in about a minute (used by the tests).
run:
  name: smoke
study:
  temperatures_C: [20, 120]
  frequencies_Hz: [2]
  amplitude_m: 0.05
sample:
  n_samples: 40
  seed: 7
simulate:
  n_jobs: 2
  batch_size: 5
  progress: false
fit:
  cv_folds: 3
sensitivity:
  n_base: 512
  n_resamples: 20
optimize:
  pop_size: 24
  n_gen: 15
refine:                   # a small infill budget: the whole pipeline stays near a minute
  max_rounds: 3
  batch_size: 4
  boundary_designs: 1
  max_designs: 12
  n_jobs: 2
verify:
  verify_front: true
  front_points: 8
audit:                    # `make audit CONFIG=configs/smoke.yaml`: a tiny budget of NSGA-II on the full model
  pop_size: 12
  n_gen: 4
  batch_size: 4
  n_jobs: 2
