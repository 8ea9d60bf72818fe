# Loaded by Snakemake for every run of this workflow (a --profile adds to it).
# A job cut off by a crash or a kill leaves its output marked incomplete;
# rerun it instead of stopping with IncompleteFilesException.
rerun-incomplete: true
