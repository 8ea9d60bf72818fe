# The occupation study (Figs. 10-11, results/sweeps/occupation.nc) at E = 200 GPa,
# a steel's Young's modulus, in place of the paper's 10 GPa. Merged over
# config/config.yaml key by key (snakemake --configfile), so everything else
# is the default study: N = 2-5, phi = 0.5, f = 50 Hz, Gamma 5-40 in steps of
# 1, 4 runs of 20,000 periods a point.
#
# Why: Hertz contact durations scale as E^(-2/5) (SPEC section 2). At the
# paper's 10 GPa a grain meeting a wall at the free-flight speed v_g of
# Fig. 4's point (N = 5, Gamma = 20: v_g = 2.90 m/s) stays in contact
# 2.4e-3 T (closed form, granpipe.physics.contact_duration_s; grain-grain
# 2.1e-3 T), 20^(2/5) = 3.31 times the paper's quoted durations; at 200 GPa it
# is 7.3e-4 T (grain-grain 6.4e-4 T), the paper's "~1e-3 T"
# (tests/test_configs.py checks these numbers from this file). This overlay
# asks whether the hopping between levels, and the occupation, survive
# contacts 3.3 times shorter. The event integrator resolves every contact in
# contact_steps steps of its own duration, so a period costs about what it
# costs at 10 GPa, except in complete resonance: measured at N = 5 (CPU ms a
# period, 2 runs of 4000 periods; 200 GPa against 10 GPa, run one after the
# other on a loaded machine) 0.06-0.10 against 0.07-0.12 at Gamma 15, 0.21-0.22
# against 0.30-0.33 at 21, 0.31-0.47 against 0.36-0.47 at 30, but 0.82-0.84
# against 0.42-0.51 at 40 (10 impacts a period in both):
#   python benchmarks/bench_long_runs.py [--configfile config/steel.yaml] --n 5 \
#       --gamma 15 21 30 40 --periods 4000 --replicas 2
#
# The workflow writes every config's results under results/ (the paths are
# fixed, and `snakemake -d` cannot move them: the Snakefile's configfile is
# read from the working directory), and a changed scene reruns the batches
# in place. Run this overlay in a copy of the tree of its own, so that the
# default study's results are left alone:
#   git worktree add ../granpipe-steel && cd ../granpipe-steel
#   snakemake -j2 --configfile config/steel.yaml -- results/sweeps/occupation.nc \
#       results/figures/fig10_occupation.pdf results/figures/fig11_residence.pdf
# (the targets keep it to the occupation study; without them every study of
# config/config.yaml runs at 200 GPa.)
scene:
  grains:
    youngs_modulus_Pa: 2.0e+11
