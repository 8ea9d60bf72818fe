# Snakemake 9 profile for a SLURM cluster, through
# snakemake-executor-plugin-slurm (pip install -e ".[test]" brings it).
#   snakemake --profile profiles/slurm                  # the full study
#   snakemake --profile profiles/slurm -n               # what it would submit
# Run it on a login node, from the repository root, with the project's
# environment active; compute nodes must see the same file system.
# See docs/cluster.md. `snakemake -j2` on one machine ignores this file.

# Submit every job with sbatch instead of running it here.
executor: slurm

# At most this many cluster jobs queued or running at once.
jobs: 50

# CPUs of one cluster job. Grouped jobs (below) that do not fit run one
# after another inside it, so with 1 a group job is a serial batch. All
# rules are single-threaded; raise it (and mind the summed mem_mb) only if
# the site prefers fewer, wider jobs.
cores: 1

default-resources:
  # Site settings, the only ones: set them before the first run. The
  # workflow names no account or partition.
  slurm_account: "CHANGE-ME"        # sbatch -A; `sacctmgr show assoc user=$USER`
  slurm_partition: "CHANGE-ME"      # sbatch -p; `sinfo -s` lists them
  # Fallbacks for a rule that declares none; every rule of the workflow
  # declares its own runtime [min] and mem_mb [MB] from config resources:.
  runtime: 30
  mem_mb: 2000

# Grouping: each simulate batch (one scan, one Gamma bin, its runs and their
# summaries) is seconds to a minute of work, too little for a cluster job:
# group-components packs that many batches of group `points` into one cluster
# job, run in series (cores: 1); the batches of runs alone (simulate_runs:
# the occupation study's long runs, minutes each) join them, rather than
# being a cluster job each; continuation sweeps likewise (`sweeps`).
# Analysis, captions, figures and clips are short and come last: all of them
# form one job (every rule that reads their outputs must be in the group too,
# or Snakemake refuses the group as depending on itself from outside).
# Requested runtime of a group job = sum of its members' runtimes;
# mem_mb = the largest member's. Keep `groups` identical in
# profiles/slurm-ci/config.yaml (.ci/slurm/test.sh checks).
groups:
  - simulate=points
  - simulate_runs=points
  - continuation=sweeps
  - aggregate=finish
  - aggregate_states=finish
  - aggregate_occupation=finish
  - fit_phase=finish
  - caption=finish
  - figure=finish
  - animate_state=finish
  - animate_switch=finish
group-components:
  # 12 batches (~160 points of the full config, a few minutes) per job.
  - points=12
  # Continuation sweeps (one scan and direction each, ~1-2 minutes): 4 a job.
  - sweeps=4
  # More than the disconnected parts of the finishing stage: one job.
  - finish=40

# Let a compute node's file system show outputs to the login node [s].
latency-wait: 60
# Go on with independent jobs when one fails; the run still exits non-zero.
keep-going: true
# Redo jobs left incomplete by a killed or timed-out run.
rerun-incomplete: true

# Prefix of the SLURM job names, so `squeue --me` shows whose jobs these are.
slurm-jobname-prefix: granpipe
# Job status is polled with sacct, the plugin's default where accounting
# exists; on a cluster without slurmdbd see docs/cluster.md.
