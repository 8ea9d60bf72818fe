# Profile for the one-node test cluster of .ci/slurm/start.sh, used by
# .ci/slurm/test.sh with config/smoke.yaml. Same grouping as
# profiles/slurm; differs where a cluster without accounting needs it.

# Submit every job with sbatch.
executor: slurm

# Enough to keep the node's CPUs busy.
jobs: 4

# CPUs of one cluster job; grouped jobs run in series inside it.
cores: 1

default-resources:
  # The test cluster's only partition (start.sh). No account: it has no
  # accounting, and the plugin then submits without -A.
  slurm_partition: ci
  # Fallbacks; every rule declares its own (config/smoke.yaml resources:).
  runtime: 10
  mem_mb: 1000

# As in profiles/slurm (test.sh fails if they differ).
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
  # The smoke config's 17 batches in 5 cluster jobs, so grouping is tested.
  # The finishing stage's parts 5 to a job: several jobs share the node's two
  # CPUs (one job of all ran its 30 short jobs in series, 3 of the test's 5 min).
  - points=4
  - sweeps=2
  - finish=5

# Same machine, same file system: no need to wait long for outputs [s].
latency-wait: 5

# Without slurmdbd, sacct fails and the plugin would wait forever; squeue
# sees finished jobs for MinJobAge (300 s in start.sh's slurm.conf).
slurm-status-command: squeue
# First status check after 5 s instead of 40; must stay below MinJobAge / 3,
# or the plugin switches back to sacct.
slurm-init-seconds-before-status-checks: 5
# Keep the SLURM log of every job: test.sh reads them to prove that each
# job ran inside a SLURM allocation.
slurm-keep-successful-logs: true
