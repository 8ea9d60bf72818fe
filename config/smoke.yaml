# A tiny sweep that exercises every rule in a few minutes (CI, .ci/run):
# `snakemake -j2 --configfile config/smoke.yaml`. Few periods and two or three
# points per study: it checks the plumbing, not the physics. Snakemake merges
# this file over config/config.yaml key by key, so it sets every key it needs.
scene:
  contact:
    eta_sep: 0.9
  integration:
    integrator: event
    contact_steps: 64
    periods: 40
    transient_periods: 20
  observables:
    energy: true
    impacts: true
    episodes: false   # Fig. 4's study asks for them

analysis:
  window: [20, 40]
  energy_window: [30, 40]

states:
  min_state_periods: 10

batching:
  Gamma_bin_width: 10.0

studies:
  fig2_positions:
    grid: {Gamma: [15, 20], phi: [0.5], N: [5], f: [50]}
    observables:
      trajectory_windows: [[38, 40]]
      trajectory_interval_s: 1.0e-4
  fig4_collisions:
    grid: {Gamma: [20], phi: [0.5], N: [5], f: [50]}
    observables:
      episodes: true
      trajectory_windows: [[39, 40]]
      trajectory_interval_s: 1.0e-6
  fig3_phase:
    grid: {Gamma: [{from: 16, to: 24, step: 4}], phi: [0.5], N: [5], f: [50]}
  fig5_energy:
    grid: {Gamma: [16, 24], phi: [0.5], N: [2, 5], f: [50]}
  fig6_phase_diagram_phi:
    grid: {Gamma: [16, 24], phi: [0.4, 0.5], N: [5], f: [50]}
    replicas: 2
  fig7_phase_diagram_N:
    grid: {Gamma: [16, 24], phi: [0.5], N: [1, 2], f: [25, 50]}
    replicas: 2
  coexistence:        # read later than the other studies, as the full config's is
    grid: {Gamma: [16, 20, 24], phi: [0.5], N: [2, 5], f: [50]}
    replicas: 3
    periods: 60
    transient_periods: 40
    analysis:
      window: [40, 60]
      energy_window: [50, 60]
    continuation:
      directions: [up, down]
      periods_per_step: 30
      window: [10, 30]
      energy_window: [20, 30]
      seeds: true
  occupation:        # one batch: 2 points x 2 runs of 600 periods, 16 blocks each
    grid: {Gamma: [12, 16], phi: [0.5], N: [3], f: [50]}
    replicas: 2
    periods: 600
    transient_periods: 0
    occupation: true

occupation:
  block_periods: 25
  skip_periods: 200
  bootstrap_draws: 200
  seed: 1

accuracy:            # two settings per integrator, a few periods
  collisions:
    dt_s: [2.0e-8, 1.0e-8]
    contact_steps: [16, 40]
    cases: [[wall, 1.0, 0.0], [wall, 1.0, 0.5], [grain, 1.0, 0.0]]
  steady_state:
    Gamma: 20.0
    N: 5
    phi: 0.5
    frequency_Hz: 50.0
    periods: 20
    transient_periods: 10
    replicas: 3
    contact_steps: [16, 40]
    dt_s: [2.0e-8]
    verlet_replicas: 1
    verlet_periods: 10
    verlet_transient_periods: 5
    reference_contact_steps: 128
    seed: 1
    min_state_periods: 5
    bootstrap: 20

animations:
  states:
    study: fig2_positions
    periods: [38, 40]
  switch:
    study: coexistence
    periods_before: 1
    periods_after: 1
    trajectory_interval_s: 2.0e-4
  speed: 1.0
  fps: 8
  size: [320, 180]

figures:
  fig2_positions:
    periods: [38, 40]
  fig3_phase: {}
  fig4_collisions:
    closeup_periods: 0.01
  fig5_energy: {}
  fig6_phase_diagram_phi: {}
  fig7_phase_diagram_N: {}
  fig8_accuracy_cost: {}
  fig9_hysteresis: {}
  fig10_occupation: {}
  fig11_residence: {}

resources:
  simulate: {runtime_per_run: 1, mem_mb: 1000}
  continuation: {runtime_per_step: 1, mem_mb: 1000}
  aggregate: {runtime: 5, mem_mb: 1000}
  accuracy: {runtime: 5, mem_mb: 1000}
  figure: {runtime: 5, mem_mb: 1000}
