# The second problem: mixed-integer CONSTR (pipeline/problems/analytic.py), an analytic bi-objective problem
# with one integer variable, two constraints and a Pareto front known in closed form. Every stage runs on it
# in well under a minute (tests/integration/test_analytic_problem.py checks the verified front against it).
problem: constr-mi
run:
  name: constr-mi
sample:
  n_samples: 80
  seed: 11
simulate:
  n_jobs: 1               # the model is a closed form: a worker costs more than it saves
  batch_size: 40
  progress: false
fit:
  candidates: [gp, quadratic]
  log_responses: true     # log f2 = log(1 + x2) - log x1 + log g(x3): smooth and nearly additive
  cv_folds: 3
  n_jobs: 1
sensitivity:
  n_base: 256
  n_resamples: 20
optimize:
  pop_size: 60
  n_gen: 60
refine:
  max_rounds: 3
  batch_size: 8
  boundary_designs: 0
  max_designs: 30
  final_designs: 6
  n_gen: 30
  n_jobs: 1
verify:
  verify_front: true
  front_points: all       # the full model is cheap: verify every point of the predicted front
audit:
  pop_size: 20
  n_gen: 10
  batch_size: 20
  n_jobs: 1
