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
verify:
  verify_front: true
