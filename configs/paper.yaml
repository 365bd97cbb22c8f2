# The study of Sun, Chang, Kim, Appl. Sci. 2025, 15, 6789 (Section 4), as
# restored in MODEL.md. Units: SI (m, N, Pa, kg, s), temperatures in degC.
# Run: make all            (or: isu run --config configs/paper.yaml)
run:
  name: paper             # artifacts go to data/paper/
  data_dir: data
  jobs: 2                 # stages `isu run` / `make all` run side by side once their inputs are ready
  companion: terrain      # run folder of the terrain study (configs/terrain.yaml): both reports show both recommendations in both studies

model:
  eos: bb                 # bb (Beattie-Bridgeman) | ideal_isothermal | ideal_adiabatic | reference (CoolProp)
  charge: recharged       # recharged | relevelled | sealed (MODEL.md section 3)
  check_valve: compression  # the check valve opens in compression (Eq. 31 as printed)
  parameters:             # Table A1 (override any ISUParameters field here)
    V_ni: 1.230e-3        # gas volume at static [m^3]
    P_ni: 145.0e+5        # gas pressure at static [Pa]
    T_charge_C: 20.0      # charge temperature of relevelled / sealed [degC]
    L_JA: 0.3630          # wheel travel to full jounce [m]
    L_RE: -0.1200         # wheel travel to full rebound [m]
    A_o: 6.4e-3           # oil piston area [m^2]
    A_g: 6.4e-3           # gas piston area [m^2]
    x_static: -0.163      # wheel height below the arm pivot at static [m]
    g: 9.8                # gravity [m/s^2]
    N: 2.94e+4            # static wheel load [N]
    mu: 0.0               # piston/cylinder friction [-]
    A0: 136.2             # Beattie-Bridgeman constants of N2 (kPa, m^3/kmol, K)
    B0: 5.046e-2
    a: 2.617e-2
    b: -6.91e-3
    c: 4.2e+4
    R: 8.3145             # universal gas constant [kPa m^3/(kmol K)]
    M: 28.013             # molar mass of N2 [kg/kmol]
    rho: 850.0            # oil density [kg/m^3]
    Cz: 0.7               # discharge coefficient, orifices [-]
    Cd: 0.6               # discharge coefficient, check valve [-]
    k_stop: 1.0e+7        # travel-stop stiffness at the wheel [N/m] (not in the paper; MODEL.md section 6)
    c_stop: 7.5e+4        # travel-stop damping at full ramp [N s/m] (damping ratio ~0.22 on the stop; 0: lossless)
    d_stop: 1.0e-3        # penetration over which the stop damping ramps up from 0 (cubic step) [m]
  ride:
    max_step_s: 0.01      # largest RK4 step [s] (RideSettings' default, measured by benchmarks/step_size.py)
    min_steps_per_period: 32
    max_time_s: 300.0     # cap on simulated time of the start from rest [s] (either reading)
    max_orbit: 8          # longest steady-state orbit searched [forcing periods]
    window_orbits: 2      # reporting window [orbits]
    rms_rtol: 1.0e-4      # per-period RMS periodic to this relative tolerance
    state_tol: 1.0e-6     # phase-0 state periodic to this (scaled) tolerance
    shooting: true        # Newton shooting onto the orbit each start approaches
    start_travel: [-1.0, -0.5, 0.0, 0.25, 0.5]  # starts' wheel travel, fractions of the travel to the stop (-1: L_RE)
    start_velocity: [-0.5, 0.0, 0.5]  # starts' body velocity x_s'(0) [m/s]; each travel x each velocity (MODEL.md 6.1)
    start_max_time_s: 150.0  # cap on simulated time of every start but rest [s]
    law_table: true       # linkage's part of the force law from per-design splines (exact to 1e-9); false: exact at every stage

study:
  temperatures_C: [20, 70, 120]
  frequencies_Hz: [1, 2, 3]
  amplitude_m: 0.05       # Fig. 12 caption; configs/paper-a020.yaml runs 0.2 m
  robustness_weight: 3.0  # lambda in f1 = mu_RMS + lambda sigma_RMS
  deviation: population   # population | sample standard deviation
  rms_limit_m_s2: 25.0    # every condition's RMS acceleration <= this
  L2_min_m: 0.13          # installation limits of the derived crank length
  L2_max_m: 0.19
  orbit: worst            # worst: every steady state the starts reach (MODEL.md 7) | from_rest: the paper's reading

design_space:             # bounds (the paper gives none; these bracket its baseline and optimum)
  L1: [0.35, 0.60]        # crank-arm length [m]
  L3: [0.20, 0.36]        # connecting-rod length [m]
  Dz: [0.002, 0.006]      # orifice diameter [m]
  Dd: [0.004, 0.012]      # check-valve diameter [m]
  n: [2, 5]               # number of orifices (integer)

sample:
  n_samples: 380
  method: scipy-lhs       # scipy-lhs (random-cd optimised) | smt-ese | smt-maximin
  seed: 2025

simulate:
  n_jobs: 2
  batch_size: 10          # designs per worker call (x 9 conditions)
  backend: loky           # loky (this machine) | dask (a dask.distributed cluster)
  scheduler_address: null # e.g. tcp://scheduler-host:8786 with backend: dask
  max_failed_share: 0.5   # the stage fails if more designs than this share fail
  progress: true

fit:
  # gp_composed: a Kriging per condition and orbit regime, composed into f1 / max_rms / f2 (needs the
  # per-condition columns); gp_regimes: a stop-regime classifier and a Kriging per regime. Also available:
  # gp, kriging, kriging_regimes, rbf, rbf_regularized, quadratic (they did not win a response on this study)
  candidates: [gp_composed, gp_regimes]
  responses: [f1, f2, max_rms]
  test_fraction: 0.2
  cv_folds: 5
  criterion: r2           # r2 | rmse
  select_by: cv           # cv (the training split's k-fold CV) | test (the held-out split)
  cv_hyperparameters: fixed     # CV folds refit with the training-split fit's: fixed | warm | search
  final_hyperparameters: fixed  # the selected model refit on all designs: fixed | warm | search
  log_responses: false
  regime_reading: likeliest  # gp_regimes / gp_composed read the likelier regime's value, or the probability-weighted mean: expected
  inputs: features        # the metamodels see L1, L3, Dz sqrt(n / 2), Dd (n and Dz enter the model only as n Dz^2, Eq. 31) | design: the five variables
  n_jobs: 2               # processes: f1 and max_rms (the RMS Krigings) beside f2 (same results for any value)
  seed: 2025

sensitivity:
  n_base: 4096            # scipy.stats.sobol_indices n (a power of two)
  n_resamples: 200        # bootstrap resamples for the confidence intervals
  confidence: 0.95
  seed: 2025

optimize:
  pop_size: 100
  n_gen: 200
  restarts: 3             # NSGA-II runs pooled (the others from random populations, seeds seed + 1, ...): one run misses a branch of the front about half the time
  n_jobs: 2               # processes the pooled runs share (same results for any value)
  seed: 2025
  selection: knee         # knee | weighted | f1_bound | f2_bound
  weights: [0.5, 0.5]
  bound: null
  polish: slsqp           # slsqp | nelder-mead | none
  decision_share: 0.02    # the decision set: verified-front designs within 2 % of the front's range of the recommendation

refine:                   # adaptive infill between optimize and verify (pipeline/stages/refine.py)
  max_rounds: 6           # 0: refine off (the final front and optimum are the initial ones)
  batch_size: 10          # designs simulated per round: the chosen point, front points spread along it, ...
  boundary_designs: 2     # ... and up to this many near the predicted regime boundary (with a regime classifier)
  max_designs: 96         # infill budget: the rounds, the final, anchor and gap designs (samples 380 + infill + front check 20 + verified <= 500, half the audit's)
  tol_f1: 0.01            # converged: |relative error| at the chosen point (predicted before it was simulated)
  tol_f2: 0.01            #   within these for both objectives ...
  hv_share: 0.005         #   ... and the verified front's hypervolume grew by less than this share in the round
  uncertain_band: [0.2, 0.8]  # predicted probability of the stop regime counted as uncertain
  n_gen: 50               # each round's NSGA-II: from the last front (padded with random designs), this many generations
  hyperparameters: fixed  # each round's refit keeps the fit's hyperparameters: fixed | warm | search
  hyperparameters_after_miss: warm  # ... but after a refuted proposal searches them again from the current ones
  n_jobs: 2               # parallel simulations (same results for any value)
  seed: 2025              # the perturbations searched for boundary and miss designs
  miss_designs: 2         # designs around a refuted proposal (error above tol_f1 / tol_f2) in the next round
  final_designs: 30       # after the rounds, what is left of max_designs beyond the anchor and gap designs (up to this many): front designs by the final metamodels' hypervolume gain, then the regime boundary
  anchor_designs: 56      # kept from max_designs for last: a compass search on the full model from the verified front's extremes and knee (pipeline/moo/walk.py)
  gap_designs: 10         # kept from max_designs for the very last (what the walk leaves, up to this many): designs halfway across the verified front's largest gaps, in the metamodels' inputs (pipeline/moo/gaps.py)
  walk_minimax: false     # true: the f2 walker also takes trust-region steps along the kink of the nine side forces (pipeline/moo/minimax.py; README: measured on eleven seeds)
  proposal_stop_probability: 0.2  # the rounds' proposals keep this margin from the regime boundary (predicted stop probability)
  optimism: 1.0           # front designs by the hypervolume gain of their lower confidence bound (prediction - optimism x std)
  refuted_radius: 0.08    # the optimizer avoids this zone around each refuted proposal (Euclidean, unit cube)

verify:
  verify_front: true
  front_points: 20        # Pareto points simulated, spread along the front; all (or 0): every point

trajectories:             # the baseline runs the report's Figs. 7-12 draw
  amplitude_m: 0.2        # Figs. 10-11 of the paper use 0.2 m
  frequency_Hz: 3.0
  temperatures_C: [20, 120]

audit:                    # NSGA-II on the full model, on demand: `make audit` (not part of `make all`)
  pop_size: 40            # population x generations = 1,000 designs (x the study's conditions)
  n_gen: 25
  seed: 2025
  n_jobs: 2               # parallel simulations (same results for any value)
  batch_size: 10          # designs per worker call and per checkpoint (resumable after an interrupt)
  reference_factor: 1.1   # hypervolume reference point = this x the baseline's full-model (f1, f2) ...
  reference_point: null   # ... unless given here as [f1 m/s^2, f2 N]; the report compares both fronts on it

report:
  figure_dpi: 110

replicates:               # `make replicates`: the study on these sample seeds, each in its own run folder (not in make all)
  seeds: [1, 2, 3, 4, 5]
  reference_hypervolume: 7170.0  # the best front known (direct NSGA-II runs of 2,400 and 5,000 designs and four studies), same reference point
