# Long runs on Fig. 7's grid, read for occupation (issue 22): N = 1-10 at
# phi = 0.5, f = 25 Hz with Gamma 1-30 in steps of 1 and f = 50 Hz with Gamma
# 2-60 in steps of 2 (the grid of studies.fig7_phase_diagram_N, written out
# again: tests/test_configs.py checks that the two agree), 2 runs of 5000
# periods a point. Merged over config/config.yaml key by key (snakemake
# --configfile), so it adds the study fig7_occupation and leaves every other
# study as it is:
#   snakemake -j2 --configfile config/fig7_long.yaml
# or, on a finished default run, only what it adds (its 60 batches,
# results/sweeps/fig7_occupation.nc, Fig. 7 and its caption):
#   snakemake -j2 --configfile config/fig7_long.yaml -- results/figures/fig7_phase_diagram_N.pdf
# Fig. 7 then draws, beside each frequency's panel of single runs, the most
# occupied level n of each (N, Gamma), in its mode's colour faded by its share
# of the time, and its caption quotes those shares; without this overlay Fig. 7
# is its single runs alone.
#
# Why these numbers: chains longer than N = 5 hop faster (issue 22: N = 7 at
# 50 Hz 1.3-1.7 switches per 1000 periods, residences of 170-1000 periods;
# N = 10 2.2-4.4, residences of 150-640), so Fig. 7's single runs of 1000
# periods at N = 6-10 are snapshots of the hopping. 2 x 5000 periods (9600
# analysed, after occupation.skip_periods) see some 20-40 switches at N = 10
# and about 15 dwells of its longest residences; at N <= 4, where the states
# switch far less (at most 0.17 per 1000 periods), the runs bound the
# lifetimes from below, as the occupation study's do.
#
# Cost, measured (CPU time of simulation and summary, granpipe.simulate on
# this study's scenes, on a 2-core machine at load 2-6):
#   python benchmarks/bench_grid_cost.py --configfile config/fig7_long.yaml \
#       --study fig7_occupation --n 1 2 4 6 8 10 --gammas-per-f 6 --periods 1000
# 0.02-2.1 ms a period (it grows with N and the level: 0.4 impacts a period
# at N = 10, Gamma 1, 20 at N = 10, 25 Hz, Gamma 30), interpolated over the
# grid: 1200 runs x 5000 periods = 6.0x10^6 periods, 0.54 CPU-hours (2.6 if
# every point cost its frequency's slowest, N = 10 at Gamma 30 and 60). The
# same from pairs of 5000-period runs (--n 4 10 --gammas-per-f 3 --periods
# 5000 --replicas 2): 0.59 CPU-hours. At the dearest corners, 5000-period
# runs cost what 1000-period runs do: N = 10, 25 Hz, Gamma 25 and 30:
# 1.85-1.86 and 2.01-2.12 ms a period (about 10 s a run); 50 Hz, N = 8-10,
# Gamma 40-60: 0.28-1.01 ms a period (N = 10, Gamma 60: 0.97-1.01). About
# 17 minutes on two idle cores, then, more than the default run
# (`snakemake -j2`) may take: hence an overlay. Reading the runs as levels
# (aggregate_occupation) costs under a CPU-minute.
# Memory and disk: a run is at most 5 MB in memory (N = 10, 25 Hz); a simulate
# job (Gamma bins of batching.Gamma_bin_width = 20: 60 jobs, up to 38 runs, at
# most about 4 CPU-min) holds its runs and their packed copy, under 0.4 GB
# (resources.simulate.mem_mb 2000); 0.9 GB of batch files in all
# (results/runs/f*_N*_phi0.5_p5000t0/).
studies:
  fig7_occupation:
    grid:
      - Gamma: [{from: 1, to: 30, step: 1}]
        phi: [0.5]
        N: [{from: 1, to: 10, step: 1}]
        f: [25]
      - Gamma: [{from: 2, to: 60, step: 2}]
        phi: [0.5]
        N: [{from: 1, to: 10, step: 1}]
        f: [50]
    replicas: 2
    periods: 5000
    transient_periods: 0
    occupation: true
