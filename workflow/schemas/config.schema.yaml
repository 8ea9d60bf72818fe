$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  granpipe workflow configuration. Every object rejects unknown keys; the
  scene section is checked key by key by granpipe.scene.Scene.from_dict.
type: object
additionalProperties: false
required: [scene, analysis, replicas, states, occupation, batching, studies, accuracy, figures, resources]

$defs:
  period_window:
    description: "[first, last) periods"
    type: array
    items: {type: number, minimum: 0}
    minItems: 2
    maxItems: 2
  range:
    description: "from, from + step, ..., to (both ends included)"
    type: object
    additionalProperties: false
    required: [from, to, step]
    properties:
      from: {type: number}
      to: {type: number}
      step: {type: number, exclusiveMinimum: 0}
  axis:
    type: array
    minItems: 1
    items:
      anyOf:
        - {type: number}
        - {$ref: "#/$defs/range"}
  grid:
    description: the product of its axes
    type: object
    additionalProperties: false
    required: [Gamma, phi, N, f]
    properties:
      Gamma: {$ref: "#/$defs/axis", description: "A (2 pi f)^2 / g"}
      phi: {$ref: "#/$defs/axis", description: "filling fraction N d / L"}
      N: {$ref: "#/$defs/axis", description: "number of grains"}
      f: {$ref: "#/$defs/axis", description: "drive frequency [Hz]"}
  study:
    type: object
    additionalProperties: false
    required: [grid]
    dependentRequired: {periods: [transient_periods], transient_periods: [periods]}
    properties:
      grid:
        description: one grid, or a list of grids whose points are joined
        anyOf:
          - {$ref: "#/$defs/grid"}
          - {type: array, minItems: 1, items: {$ref: "#/$defs/grid"}}
      replicas:
        description: >-
          runs per point: replica 0 from the paper's start, replicas 1..K-1 from
          seeded random starts (granpipe.starts); default 1
        type: integer
        minimum: 1
      continuation:
        description: >-
          sweeps along Gamma in each direction: a step starts from the previous
          step's final state (the first from the paper's start) and is analysed
          over its window; with seeds, each Gamma is also started from every
          state the replicas found at the previous Gamma of the sweep
        type: object
        additionalProperties: false
        required: [directions, periods_per_step, window, energy_window, seeds]
        properties:
          directions:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [up, down]}
          periods_per_step: {type: integer, minimum: 2}
          window: {$ref: "#/$defs/period_window", description: "[first, last) periods of a step"}
          energy_window: {$ref: "#/$defs/period_window", description: "[first, last) periods of a step"}
          seeds: {type: boolean}
      periods:
        description: >-
          the length of this study's runs [periods], in place of
          scene.integration.periods: its points are simulations of their own
          (the occupation study's long runs); needs transient_periods
        type: integer
        minimum: 2
      transient_periods:
        description: >-
          periods before impacts are recorded in this study's runs, in place of
          scene.integration.transient_periods; needs periods
        type: integer
        minimum: 0
      analysis:
        description: >-
          the analysis windows of this study's runs, in place of the config's
          analysis (the coexistence study read at period 2000); needs periods
          and transient_periods, and the same windows as any other study of
          that run length (checked by granpipe.workflow.plan.length_analysis)
        type: object
        additionalProperties: false
        required: [window, energy_window]
        properties:
          window: {$ref: "#/$defs/period_window"}
          energy_window: {$ref: "#/$defs/period_window"}
      occupation:
        description: >-
          read this study's runs as levels (granpipe.analysis.occupation, with
          the config's occupation settings) into results/sweeps/<study>.nc: the
          time in each level, residence times, switches; needs periods and
          transient_periods, and a study with no other role (checked by
          granpipe.workflow.plan.check_occupation_studies); default false
        type: boolean
      observables:
        description: what this study's points record on top of scene.observables
        type: object
        additionalProperties: false
        properties:
          energy: {type: boolean}
          impacts: {type: boolean}
          episodes: {type: boolean}
          trajectory_windows:
            type: array
            items: {$ref: "#/$defs/period_window"}
          trajectory_interval_s: {type: number, exclusiveMinimum: 0}
  verlet_steps:
    description: Verlet steps dt [s]
    type: array
    items: {type: number, exclusiveMinimum: 0}
  event_steps:
    description: event integrator settings, steps per contact duration
    type: array
    items: {type: integer, minimum: 1}
  resources:
    type: object
    additionalProperties: false
    required: [runtime, mem_mb]
    properties:
      runtime: {type: integer, minimum: 1, description: "[min]"}
      mem_mb: {type: integer, minimum: 1}

properties:
  scene:
    description: >-
      the base scene (sections of granpipe.scene); grains.N, tube, drive.Gamma
      and drive.frequency_Hz are set per point
    type: object
    additionalProperties: false
    properties:
      grains:
        type: object
        not: {required: [N]}
      drive:
        type: object
        not: {anyOf: [{required: [Gamma]}, {required: [amplitude_m]}, {required: [frequency_Hz]}]}
      contact: {type: object}
      effects: {type: object}
      integration: {type: object}
      observables: {type: object}
      initial: {type: object}
  analysis:
    type: object
    additionalProperties: false
    required: [window, energy_window]
    properties:
      window: {$ref: "#/$defs/period_window"}
      energy_window: {$ref: "#/$defs/period_window"}
  replicas:
    description: how replicas start (granpipe.starts)
    type: object
    additionalProperties: false
    required: [seed, velocity_scale]
    properties:
      seed: {type: integer, minimum: 0, description: "with the replica index, seeds each start"}
      velocity_scale: {type: number, minimum: 0, description: "start velocities within +- this times A omega"}
  states:
    description: which final states count as where a run ended (granpipe.analysis.states)
    type: object
    additionalProperties: false
    required: [min_state_periods]
    properties:
      min_state_periods: {type: integer, minimum: 1, description: "shortest final state [periods]"}
  occupation:
    description: >-
      how the runs of every study read for occupation (a study's occupation:
      true) are read as levels and spans
      (granpipe.analysis.occupation.detect_states and occupation_dataset)
    type: object
    additionalProperties: false
    required: [block_periods, skip_periods, bootstrap_draws, seed]
    properties:
      block_periods: {type: integer, minimum: 1, description: "periods per block [periods]"}
      skip_periods: {type: integer, minimum: 0, description: "start-up transient left out [periods]"}
      bootstrap_draws: {type: integer, minimum: 1, description: "draws of the occupation's block bootstrap"}
      seed: {type: integer, minimum: 0, description: "the bootstrap's seed"}
  batching:
    type: object
    additionalProperties: false
    required: [Gamma_bin_width]
    properties:
      Gamma_bin_width: {type: number, exclusiveMinimum: 0}
  studies:
    type: object
    additionalProperties: false
    required: [fig2_positions, fig3_phase, fig4_collisions, fig5_energy,
               fig6_phase_diagram_phi, fig7_phase_diagram_N, coexistence, occupation]
    properties:
      coexistence: {$ref: "#/$defs/study", description: "the states behind Figs. 5 and 9"}
      occupation: {$ref: "#/$defs/study", description: "long runs behind Figs. 10 and 11"}
      fig7_occupation:
        $ref: "#/$defs/study"
        description: >-
          optional (config/fig7_long.yaml): long runs on Fig. 7's grid, read as
          levels; Fig. 7 draws their most occupied level beside its replicas
      fig2_positions: {$ref: "#/$defs/study"}
      fig3_phase: {$ref: "#/$defs/study"}
      fig4_collisions: {$ref: "#/$defs/study"}
      fig5_energy: {$ref: "#/$defs/study"}
      fig6_phase_diagram_phi: {$ref: "#/$defs/study"}
      fig7_phase_diagram_N: {$ref: "#/$defs/study"}
  limits:
    type: object
    additionalProperties: false
    properties:
      points_per_study:
        type: integer
        minimum: 1
        description: >-
          the most points a study may have (default 100000,
          granpipe.workflow.config.POINTS_PER_STUDY_LIMIT)
      runs_per_study:
        type: integer
        minimum: 1
        description: >-
          the most runs a study may make: points x replicas, and its sweeps'
          steps with their seeds; Fig. 8's ladders count as one (default
          1000000, granpipe.workflow.config.RUNS_PER_STUDY_LIMIT)
  accuracy:
    description: >-
      Fig. 8's ladders (granpipe.accuracy.accuracy_cost), each key an argument
      of granpipe.accuracy.collision_ladder or steady_state_ladder
    type: object
    additionalProperties: false
    required: [collisions, steady_state]
    properties:
      collisions:
        description: (a) single collisions against their closed form
        type: object
        additionalProperties: false
        required: [dt_s, contact_steps, cases]
        properties:
          dt_s: {$ref: "#/$defs/verlet_steps"}
          contact_steps: {$ref: "#/$defs/event_steps"}
          cases:
            description: one collision per case
            type: array
            minItems: 1
            items:
              type: array
              description: "[partner, approach speed (m/s), wall speed (m/s)]"
              prefixItems:
                - {enum: [wall, grain]}
                - {type: number, exclusiveMinimum: 0}
                - {type: number}
              minItems: 3
              maxItems: 3
      steady_state:
        description: (b) one point's steady-state statistics over replicas against a fine event run
        type: object
        additionalProperties: false
        required: [Gamma, N, phi, frequency_Hz, periods, transient_periods, replicas, contact_steps,
                   dt_s, verlet_replicas, verlet_periods, verlet_transient_periods,
                   reference_contact_steps, seed, min_state_periods, bootstrap]
        properties:
          Gamma: {type: number, exclusiveMinimum: 0, description: "A (2 pi f)^2 / g"}
          N: {type: integer, minimum: 1, description: number of grains}
          phi: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: filling fraction}
          frequency_Hz: {type: number, exclusiveMinimum: 0, description: "drive frequency [Hz]"}
          periods: {type: integer, minimum: 1, description: periods of each event run}
          transient_periods: {type: integer, minimum: 0, description: of those, not recorded}
          contact_steps: {$ref: "#/$defs/event_steps"}
          dt_s: {$ref: "#/$defs/verlet_steps"}
          replicas: {type: integer, minimum: 1, description: starts run by each event setting}
          verlet_replicas: {type: integer, minimum: 1, description: starts run by each Verlet setting}
          seed: {type: integer, minimum: 0, description: seeds the starts (granpipe.starts)}
          min_state_periods: {type: integer, minimum: 1, description: "shortest final state [periods]"}
          bootstrap: {type: integer, minimum: 1, description: resamples for the 95 % intervals}
          verlet_periods: {type: integer, minimum: 1, description: periods of each Verlet run}
          verlet_transient_periods: {type: integer, minimum: 0}
          reference_contact_steps: {type: integer, minimum: 1, description: the reference event run}
  animations:
    description: the clips of granpipe.workflow.animations (none without this section)
    type: object
    additionalProperties: false
    required: [states, switch, speed, fps, size]
    properties:
      states:
        description: a clip of each point of a study, from its recorded trajectory
        type: object
        additionalProperties: false
        required: [study, periods]
        properties:
          study: {type: string, description: a study whose points record a trajectory window}
          periods: {$ref: "#/$defs/period_window", description: "[first, last] periods of each clip"}
      switch:
        description: a clip of a state switch among a study's runs, simulated again around it
        type: object
        additionalProperties: false
        required: [study, periods_before, periods_after, trajectory_interval_s]
        properties:
          study: {type: string}
          periods_before: {type: number, minimum: 0, description: "[periods] before the switch"}
          periods_after: {type: number, minimum: 0, description: "[periods] after the switch"}
          trajectory_interval_s: {type: number, exclusiveMinimum: 0, description: "[s] between samples"}
      speed: {type: number, minimum: 1.0e-3, maximum: 1.0e+3, description: "drive periods per second of video"}
      fps: {type: number, minimum: 1, maximum: 50, description: "frames per second (a GIF: at most 50)"}
      size:
        description: "[width, height] pixels, each even (granpipe.animation.SIZE_RANGE_PX)"
        type: array
        items: {type: integer, minimum: 160, maximum: 3840, multipleOf: 2}
        minItems: 2
        maxItems: 2
  figures:
    type: object
    additionalProperties: false
    required: [fig2_positions, fig3_phase, fig4_collisions, fig5_energy,
               fig6_phase_diagram_phi, fig7_phase_diagram_N, fig8_accuracy_cost, fig9_hysteresis,
               fig10_occupation, fig11_residence]
    properties:
      fig2_positions:
        type: object
        additionalProperties: false
        properties:
          periods: {$ref: "#/$defs/period_window"}
      fig3_phase: {type: object, additionalProperties: false}
      fig4_collisions:
        type: object
        additionalProperties: false
        properties:
          closeup_periods: {type: number, exclusiveMinimum: 0, description: "half-width [T]"}
      fig5_energy: {type: object, additionalProperties: false}
      fig6_phase_diagram_phi: {type: object, additionalProperties: false}
      fig7_phase_diagram_N: {type: object, additionalProperties: false}
      fig8_accuracy_cost: {type: object, additionalProperties: false}
      fig9_hysteresis: {type: object, additionalProperties: false}
      fig10_occupation: {type: object, additionalProperties: false}
      fig11_residence: {type: object, additionalProperties: false}
  resources:
    type: object
    additionalProperties: false
    required: [simulate, continuation, aggregate, accuracy, figure]
    properties:
      simulate:
        type: object
        additionalProperties: false
        required: [runtime_per_run, mem_mb]
        properties:
          runtime_per_run: {type: number, exclusiveMinimum: 0, description: "[min]"}
          mem_mb: {type: integer, minimum: 1}
      continuation:
        type: object
        additionalProperties: false
        required: [runtime_per_step, mem_mb]
        properties:
          runtime_per_step: {type: number, exclusiveMinimum: 0, description: "[min]"}
          mem_mb: {type: integer, minimum: 1}
      aggregate: {$ref: "#/$defs/resources"}
      accuracy: {$ref: "#/$defs/resources"}
      figure: {$ref: "#/$defs/resources"}
