# Reproduces every figure of the study (SPEC section 4): `snakemake -j2`.
# Stages: simulate -> summarize (steady state, modes, phases, energy) ->
# aggregate per study -> figures; see README.md, "Workflow layout".
from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml", set_default=False)


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/accuracy.smk"
include: "workflow/rules/figures.smk"


rule all:
    default_target: True
    input:
        all_targets(),
