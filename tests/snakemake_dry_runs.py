"""Many Snakemake dry runs in one process, through Snakemake's own API.

`snakemake -n` pays ~2 s of start-up per config; the bad-input table has
dozens of workflow cells. This runs each config's dry run as `snakemake -n
--configfile` does (the Snakefile's configfile, then the given one; schema
validation; parse-time code; the DAG), in a separate process so that the
parse-time code (which sets environment variables) never touches the tests'
own, and records each error's message, or None for a config that was accepted.

    python tests/snakemake_dry_runs.py WORKDIR CASES.json RESULTS.json

CASES.json maps a case name to a config file.
"""

import contextlib
import io
import json
import sys
from pathlib import Path


def dry_run(workdir: Path, configfile: Path) -> str | None:
    from snakemake.api import SnakemakeApi
    from snakemake.settings.types import ConfigSettings, DAGSettings, ResourceSettings

    try:
        with contextlib.redirect_stdout(io.StringIO()), SnakemakeApi() as api:
            workflow = api.workflow(resource_settings=ResourceSettings(cores=1),
                                    config_settings=ConfigSettings(configfiles=[configfile]),
                                    snakefile=workdir / "Snakefile", workdir=workdir)
            workflow.dag(DAGSettings()).execute_workflow(executor="dryrun")
    except (Exception, SystemExit) as err:   # what `snakemake -n` would report, and exit non-zero for
        return f"{type(err).__name__}: {err}"
    return None


def main(workdir: str, cases: str, results: str) -> None:
    root = Path(workdir).resolve()
    configs = json.loads(Path(cases).read_text())
    outcome = {name: dry_run(root, Path(path).resolve()) for name, path in configs.items()}
    Path(results).write_text(json.dumps(outcome))


if __name__ == "__main__":
    main(*sys.argv[1:])
