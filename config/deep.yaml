# The occupation study at N = 5, deep: Gamma 10-40 in steps of 0.25, 8 runs of
# 10^5 periods a point, for a cluster (docs/cluster.md). Merged over
# config/config.yaml key by key (snakemake --configfile), so it replaces the
# occupation study's grid, runs and length and leaves every other study as it
# is; give the occupation targets (docs/cluster.md) to run only this study:
#   snakemake --profile profiles/slurm --configfile config/deep.yaml \
#       --group-components points=1 finish=40 -- results/sweeps/occupation.nc \
#       results/figures/fig10_occupation.pdf results/figures/fig11_residence.pdf
#
# Why these numbers (issue 22; README, "The states hop"):
# - Gamma 10-40. In the long runs at N = 5 level 0 still holds 58 % of the
#   time at Gamma 15 (0.13 switches per 1000 periods), levels I-IV take over
#   and hop fastest at 17-23 (0.5-0.7 switches per 1000 T), and at 40 level V
#   holds about 70 % with rare switches (0.03): complete resonance, the top of
#   the paper's range. 10 starts five below 15, so the first level's onset is
#   seen from its foot; the mode-I states that sweeps and seeds hold at 7-9
#   stay the default study's (Gamma 5-40 in steps of 1).
# - Steps of 0.25: a level's share moves to the next over about 2 in Gamma
#   (17 -> 19 -> 21), so the default study's steps of 1 put 2 points on each
#   change and these 8; each onset (where a level's share first exceeds the
#   level below's) is then located to a quarter.
# - 10^5 periods, 8 runs: the longest mean residences are 1.2-2.7x10^4
#   periods (level IV at 25 and 30, V at 40); a run of 10^5 periods sees
#   several exits from them where 20,000 see one or none, and 8 starts, twice
#   the default's 4, halve the variance of the bootstrap over runs.
#
# Cost, measured (CPU time of simulation and summary, 2 runs of 4000 periods
# at each of Gamma 10, 15, 17, 21, 25, 30, 40, on a 2-core machine at load ~8):
#   python benchmarks/bench_long_runs.py --configfile config/deep.yaml \
#       --gamma 10 15 17 21 25 30 40 --periods 4000 --replicas 2
# 0.05-0.6 ms a period (it grows with the level: 1.4 impacts a period at
# Gamma 10, 9.9 at 40), 0.30 ms on average over the grid: 968 runs x 10^5
# periods = 9.7x10^7 periods, 8.0 CPU-hours (14.4 if every point cost what
# Gamma 40 costs). A run is 0.5 CPU-min (0.9 at Gamma 40). One run of the
# full 10^5 periods at Gamma 30 (--gamma 30 --periods 100000 --replicas 1)
# took 0.40 ms a period (the 4000-period runs there: 0.36-0.41), 45 MB in
# memory, 14 MB in its file (the short runs' rate said 18), 390 MB peak RSS
# for the whole process.
# Memory: a run is 40 MB in memory (53 at Gamma 40), four fifths of it the
# per-impact rows; a simulate job holds its batch's 16 runs and packs them
# into one dataset, about 1.7 GB at most, plus the interpreter and the kernel's
# buffers (0.25 GB). Disk: 16 MB a run in its batch file (20 at Gamma 40),
# 15.7 GB of batch files in all (results/runs/f50_N5_phi0.5_p100000t0/);
# results/sweeps/occupation.nc itself is small.
#
# It passes every parse-time limit as it is: 121 points (limits.points_per_study
# 100,000), 968 runs (limits.runs_per_study 1,000,000), 10^5 periods a run
# (granpipe.scene's integration.periods up to 10^7).

# Gamma bins of 0.5: 2 points x 8 runs = 16 runs a simulate job (up to 14
# CPU-min, 1.7 GB), 61 jobs. The default's bins of 20 would put 80 points,
# 640 runs (25 GB in memory) in one job. The bins apply to every study: with
# the targets above only the occupation study runs.
batching:
  Gamma_bin_width: 0.5

studies:
  occupation:
    grid:
      Gamma: [{from: 10, to: 40, step: 0.25}]
      phi: [0.5]
      N: [5]
      f: [50]
    replicas: 8
    periods: 100000
    transient_periods: 0

# Requests per job (profiles/slurm): 3 min a run is 3.4 times the slowest
# measured rate (0.89 CPU-min a run at Gamma 40), so a batch asks for 48 min;
# 4 GB covers the 1.7 GB batch and the interpreter twice. aggregate_occupation
# reads all 968 runs (15.7 GB of batch files, up to 4 of them held at once,
# 3.4 GB) and bootstraps 121 points: measured at 0.06 CPU-hours of analysis,
# the rest is reading; 60 min and 8 GB leave room for a slow file system.
# These apply to every rule of their kind, in every study.
resources:
  simulate: {runtime_per_run: 3.0, mem_mb: 4000}
  aggregate: {runtime: 60, mem_mb: 8000}
