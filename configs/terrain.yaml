# The terrain study (MODEL.md section 9): the ISU on ISO 8608 random roads, ride rated by ISO 2631-1's
# weighted RMS acceleration a_w, beside the paper's sinusoid study (configs/paper.yaml). Same design space,
# sampling, metamodels, optimizer and verification as that study. Units: SI, temperatures in degC.
# Run: make all CONFIG=configs/terrain.yaml   (or: isu run --config configs/terrain.yaml)
problem: isu-terrain

run:
  name: terrain           # artifacts go to data/terrain/
  data_dir: data
  jobs: 2
  companion: paper        # run folder of the sinusoid study (configs/paper.yaml): both reports show both recommendations in both studies

model:                    # the paper's ISU (Table A1 by default; override any ISUParameters field under parameters)
  eos: bb                 # bb (Beattie-Bridgeman) | ideal_isothermal | ideal_adiabatic | reference (CoolProp)
  charge: recharged       # recharged | relevelled | sealed (MODEL.md section 3)
  check_valve: compression

terrain:                  # MODEL.md section 9's defaults
  road_class: D           # ISO 8608 class of the conditions
  speeds_m_s: [5, 10, 15]
  temperatures_C: [20, 70, 120]   # conditions: every temperature x speed (nine)
  seeds: [1, 2, 3]        # one road per seed; each condition's figures pooled over its roads
  robustness_weight: 3.0  # lambda in f1 = mu_aw + lambda sigma_aw
  deviation: population
  L2_min_m: 0.13          # installation limits of the derived crank length
  L2_max_m: 0.19
  limit_class: E          # ride-limiting speed (reported, not optimised): class, a_w limit, grid, temperature
  limit_m_s2: 1.0
  limit_speeds_m_s: [2, 4, 6, 8, 10, 12, 14, 16, 18, 20]
  limit_temperature_C: 20
  sample_rate_Hz: 2000.0  # of x_s'' for the Wk filter (at least 2 kHz)
  samples_per_step: 4     # RK4 step 2 ms
  t_settle_s: 10.0
  t_window_s: 60.0
  start: static           # at rest on the road (MODEL.md 9)

design_space:             # the sinusoid study's bounds
  L1: [0.35, 0.60]
  L3: [0.20, 0.36]
  Dz: [0.002, 0.006]
  Dd: [0.004, 0.012]
  n: [2, 5]

sample:
  n_samples: 380          # as the paper's study
  method: scipy-lhs
  seed: 2025

simulate:
  n_jobs: 2
  batch_size: 10          # designs per worker call (x 9 conditions x 3 roads)
  backend: loky
  scheduler_address: null
  max_failed_share: 0.5
  progress: true

fit:
  # gp_composed: a Kriging per condition (and stop regime) of a_w and of the side force, composed into f1
  # (mu + lambda sigma) and f2 (max); gp_regimes: a stop-regime classifier and a Kriging per regime; gp: one Kriging
  candidates: [gp_composed, gp_regimes, gp]
  responses: [f1, f2]
  test_fraction: 0.2
  cv_folds: 5
  criterion: r2
  select_by: cv
  cv_hyperparameters: fixed
  final_hyperparameters: fixed
  log_responses: false
  regime_reading: likeliest
  n_jobs: 2
  seed: 2025

sensitivity:
  n_base: 4096
  n_resamples: 200
  confidence: 0.95
  seed: 2025

optimize:
  pop_size: 100
  n_gen: 200
  seed: 2025
  selection: knee
  weights: [0.5, 0.5]
  bound: null
  polish: slsqp
  decision_share: 0.02

refine:
  max_rounds: 6
  batch_size: 10
  boundary_designs: 2
  max_designs: 80
  tol_f1: 0.01
  tol_f2: 0.01
  hv_share: 0.005
  uncertain_band: [0.2, 0.8]
  n_gen: 50
  hyperparameters: fixed
  hyperparameters_after_miss: warm
  n_jobs: 2
  seed: 2025
  miss_designs: 2
  final_designs: 30
  proposal_stop_probability: 0.2
  optimism: 1.0
  refuted_radius: 0.08

verify:
  verify_front: true
  front_points: 20        # each verified design also gets its ride-limiting speed (MODEL.md 9)

audit:                    # NSGA-II on the full model, on demand: `make audit CONFIG=configs/terrain.yaml`
  pop_size: 40
  n_gen: 25
  seed: 2025
  n_jobs: 2
  batch_size: 10
  reference_factor: 1.1
  reference_point: null

report:
  figure_dpi: 110
