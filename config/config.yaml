# The paper's study, reproduced in full and extended to coexisting states:
# `snakemake -j2` renders Figs. 2-9.
# Validated against workflow/schemas/config.schema.yaml (unknown keys are
# rejected); the scene section is validated by granpipe.scene.

# Every simulation: this scene, with grains.N, tube.phi, drive.Gamma and
# drive.frequency_Hz set per point from the studies' grids below.
scene:
  grains:             # the paper's steel-like spheres, SPEC section 1
    diameter_m: 5.0e-3
    density_kg_m3: 7800.0
    youngs_modulus_Pa: 1.0e+10
    poisson_ratio: 0.3
  contact:
    eta_sep: 0.9      # kinetic-energy restitution; velocity restitution sqrt(0.9)
  integration:
    # The event integrator flies grains exactly between contacts and resolves
    # each contact with contact_steps steps of its closed-form duration. On
    # single collisions (Fig. 8(a), worst of three cases) 32 steps err by at
    # most 5.9e-7 and 128 by 4.7e-9, against 4.8e-6 for Verlet at the paper's
    # dt = 1e-8 s. What the figures draw is coarser: per-state E_t, impact
    # phases and state fractions over replicas. On those (Fig. 8(b), 16 starts
    # at Gamma = 19) every setting from 16 to 128 steps agrees with a 256-step
    # reference within the replicas' statistical resolution (state E_t within
    # about 1e-2, fractions within the distance that 16 starts cannot resolve),
    # so the pipeline takes 32, the package default: a margin over 16 at
    # little cost, and 2-3 times cheaper than 128.
    integrator: event
    contact_steps: 32
    periods: 1000             # the paper: 500 to reach the steady state ...
    transient_periods: 500    # ... and 500 analysed (impacts recorded)
  observables:
    energy: true
    impacts: true
    # contact episodes: most of a run file, and only Fig. 4 (and the contact
    # durations of its summary) reads them, so its study asks for them
    episodes: false

# What summarize_run analyses, in periods [first, last): the paper's windows,
# the second half and last tenth of its runs (what summarize_run takes when it
# is given none, granpipe.analysis.summary.default_windows). The workflow
# checks them against every study's run length when it plans.
analysis:
  window: [500, 1000]
  energy_window: [900, 1000]   # the paper averages energies over 900-1000

# Replicas (a study's `replicas: K`): replica 0 starts from the paper's start,
# replica r > 0 from a random start drawn from (seed, r): positions uniform over
# non-overlapping placements, velocities uniform in [-s A omega, s A omega]
# with s = velocity_scale (granpipe.starts).
replicas:
  seed: 20261216
  velocity_scale: 1.0

# A run ends in a state only if its final state lasted this many periods;
# otherwise it is unresolved (granpipe.analysis.states).
states:
  min_state_periods: 100

# How the runs of every study read for occupation are read
# (granpipe.analysis.occupation): blocks of 25 periods (its module docstring
# gives the evidence), the first 200 periods left out as the start-up, a
# block bootstrap of 1000 draws.
occupation:
  block_periods: 25
  skip_periods: 200
  bootstrap_draws: 1000
  seed: 20261216

# One simulate job per scan (f, N, phi) and Gamma bin of this width: batching
# amortises the start-up of each job (imports, loading compiled kernels);
# a narrower bin reruns fewer points when one Gamma changes.
batching:
  Gamma_bin_width: 20.0

# One study per figure. A grid is the product of its axes; an axis lists
# numbers and {from, to, step} ranges (both ends included, so step must
# divide to - from). A point that several studies share is simulated once and
# records what all of them ask for (observables: flags or-ed, trajectory
# windows joined, finest interval). A study of more than
# limits.points_per_study points (default 100000; about 0.3 ms a point on
# every snakemake call) is refused as a likely typo; set it to allow more:
#   limits: {points_per_study: 200000}
studies:
  fig2_positions:     # x_i(t) over periods 995-1000, six drives
    grid:
      Gamma: [15, 15.7, 16, 20, 25, 35]
      phi: [0.5]
      N: [5]
      f: [50]
    observables:
      trajectory_windows: [[995, 1000]]
      trajectory_interval_s: 1.0e-4
  fig4_collisions:    # close-ups of collisions: fine sampling
    grid:
      Gamma: [20]
      phi: [0.5]
      N: [5]
      f: [50]
    observables:
      episodes: true                  # contact bars and durations
      trajectory_windows: [[999, 1000]]
      trajectory_interval_s: 5.0e-7   # ~100 samples per contact
  # Gamma ranges from a coarse scan: at f = 50 Hz, N = 5 leaves NRM near
  # Gamma = 17 and is CRM from about 28; longer chains need more; at 25 Hz
  # the same Gamma means four times the amplitude and the modes come, and go,
  # at lower Gamma.
  fig3_phase:         # collision phase vs Gamma, N = 5
    grid:
      Gamma: [{from: 5, to: 40, step: 0.5}]
      phi: [0.5]
      N: [5]
      f: [50]
  fig5_energy:        # E_t / N^2 vs Gamma for N = 2..5; mode steps need the 0.5 grid
    grid:
      Gamma: [{from: 5, to: 40, step: 0.5}]
      phi: [0.5]
      N: [2, 3, 4, 5]
      f: [50]
  fig6_phase_diagram_phi:   # n over (phi, Gamma), N = 5
    grid:
      Gamma: [{from: 5, to: 40, step: 1}]
      phi: [0.3, 0.4, 0.5, 0.6, 0.7]
      N: [5]
      f: [50]
    replicas: 4         # coexistence per cell (N = 5 at 50 Hz costs ~0.2 s a run); Fig. 7's long
                        # chains at 25 Hz cost up to ~5 s a run, so it keeps the paper's one start
  # Figs. 5 and 9: the states of N = 2..5 over many starts, and sweeps up and
  # down. Its replicas run 2000 periods, read over the last 500 (energies the
  # last 100), the paper's windows moved to the end: at N = 5 the starts'
  # levels at period 1000 are still a mixture of start-up and hopping (at
  # Gamma 17 and 19 a total-variation distance of 0.20 and 0.25 from the
  # long-time occupation, twice what 16 draws from it give), and by period
  # 2000 they have converged at every Gamma measured (0.04-0.16, against
  # 0.08-0.12 for noise alone): README, "What the paper's protocol measures".
  # At N = 2-4 the states are attractors and any length reads the same.
  # Its points are simulations of their own (not Fig. 5's runs at 1000).
  coexistence:
    grid:
      Gamma: [{from: 5, to: 40, step: 1}]
      phi: [0.5]
      N: [2, 3, 4, 5]
      f: [50]
    replicas: 8         # a state holding a quarter of the starts is missed by 8 with probability 0.1
    periods: 2000
    transient_periods: 1500
    analysis:
      window: [1500, 2000]
      energy_window: [1900, 2000]
    continuation:
      directions: [up, down]
      periods_per_step: 300
      window: [100, 300]          # each step: 100 periods to settle, 200 analysed
      energy_window: [200, 300]
      seeds: true                 # also continue every state the replicas found at the previous Gamma
  # Figs. 10 and 11: at N = 5 the locked states are metastable and hop
  # between plateaus with lifetimes of 10^2.5-10^4 periods (issue 22), so the
  # occupation of each level and its residence times need long runs. The
  # study's runs are its own simulations (a run length of their own), read as
  # blocks from the start (impacts recorded throughout; the first
  # occupation.skip_periods left out) into results/sweeps/occupation.nc
  # (`occupation: true`; any study with a run length of its own may be read
  # so, into results/sweeps/<study>.nc, as config/fig7_long.yaml's long runs
  # on Fig. 7's grid are). One setting for all N: N = 5 needs 4 x 20,000
  # periods; N = 2-4 switch far less, so their runs mostly bound the lifetime
  # from below.
  occupation:
    grid:
      Gamma: [{from: 5, to: 40, step: 1}]
      phi: [0.5]
      N: [2, 3, 4, 5]
      f: [50]
    replicas: 4
    periods: 20000
    transient_periods: 0
    occupation: true
    observables:
      episodes: false
  # Fig. 7's single runs; config/fig7_long.yaml adds long runs on this grid
  # (study fig7_occupation, 0.5-0.6 CPU-hours), drawn beside them.
  fig7_phase_diagram_N:     # NRM / PRM / CRM over (N, Gamma), one grid per frequency
    grid:
      - Gamma: [{from: 1, to: 30, step: 1}]
        phi: [0.5]
        N: [{from: 1, to: 10, step: 1}]
        f: [25]
      - Gamma: [{from: 2, to: 60, step: 2}]
        phi: [0.5]
        N: [{from: 1, to: 10, step: 1}]
        f: [50]

# Fig. 8: what accuracy costs (granpipe.accuracy.accuracy_cost), each ladder
# a list of settings: Verlet's step dt_s [s], event's contact_steps.
accuracy:
  collisions:         # (a) single collisions against their closed form
    dt_s: [4.0e-8, 2.0e-8, 1.0e-8, 5.0e-9]
    contact_steps: [16, 24, 32, 40, 64, 128, 256]
    cases:            # [partner, approach speed (m/s), wall speed (m/s)]
      - [wall, 1.0, 0.0]
      - [wall, 1.0, 0.5]
      - [grain, 1.0, 0.0]
  steady_state:       # (b) one point's steady state as statistics over replicas
    Gamma: 19.0       # the point, where n = 2, 3 and disorder coexist; the rest of
    N: 5              # the scene is granpipe.scene's defaults
    phi: 0.5
    frequency_Hz: 50.0
    periods: 600
    transient_periods: 300
    replicas: 12                  # the same starts for every setting and the reference
    contact_steps: [16, 32, 64, 128]
    dt_s: [4.0e-8]
    verlet_replicas: 2            # Verlet costs ~100x: fewer starts ...
    verlet_periods: 200           # ... and periods
    verlet_transient_periods: 100
    reference_contact_steps: 256  # the reference
    seed: 20261216
    min_state_periods: 100
    bootstrap: 500

# Animations (granpipe.workflow.animations): a GIF of each state of a study
# from its recorded trajectory, and one of a state switch. GIF, because
# Snakemake's report shows a GIF in every browser (inside a small page of its
# own, granpipe.report.clip_page) where an MP4's H.264 needs codecs that not
# every browser build has. The switch is the first one of the first run of
# the switch study that has one (granpipe.clips); that study records no
# trajectory, so the clip's rule simulates that run again with a trajectory
# window around the switch.
animations:
  states:
    study: fig2_positions
    periods: [997, 1000]      # inside the study's trajectory window
  switch:
    study: coexistence
    periods_before: 2
    periods_after: 3
    trajectory_interval_s: 1.0e-4
  speed: 1.0                  # drive periods per second of video
  fps: 12
  size: [480, 270]            # pixels: a clip of 3-5 periods stays at a few hundred kB

# Presentation options of each figure (restyling reruns only that figure).
figures:
  fig2_positions:
    periods: [995, 1000]
  fig3_phase: {}
  fig4_collisions:
    closeup_periods: 0.01     # half-width of each close-up [T]
  fig5_energy: {}
  fig6_phase_diagram_phi: {}
  fig7_phase_diagram_N: {}
  fig8_accuracy_cost: {}
  fig9_hysteresis: {}
  fig10_occupation: {}
  fig11_residence: {}

# Per job, for cluster profiles: runtime [min], mem_mb [MB]; simulate's
# runtime is runtime_per_run times the runs in its batch, rounded up, and a
# continuation's runtime_per_step times its steps (each with its seeds).
# Runtimes are several times the slowest job of a full run on a loaded 2-core
# machine (python benchmarks/workflow_split.py): the slowest points (N = 8-10
# at 25 Hz, Gamma 20-30) took up to 40 s, an 11-point batch 270 s; summarize
# at most 11 s, aggregate 32 s, accuracy 66 s, a figure 7 s; every job's peak
# memory stayed under 450 MB.
resources:
  simulate: {runtime_per_run: 1.0, mem_mb: 2000}
  continuation: {runtime_per_step: 1.0, mem_mb: 2000}
  aggregate: {runtime: 3, mem_mb: 2000}
  accuracy: {runtime: 10, mem_mb: 2000}
  figure: {runtime: 1, mem_mb: 2000}
