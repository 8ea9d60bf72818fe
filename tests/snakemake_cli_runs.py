"""Many `snakemake` command lines, each run by Snakemake's own console entry point.

A `snakemake -n` spends ~2 s of its ~2.6 s importing Snakemake and its
plugins. This process imports them once, then forks a child per command line;
the child changes to its working folder, sends its output to a file and calls
``snakemake.cli.main`` as the ``snakemake`` script does, so each run prints
and exits exactly as the real command would (exit status, message, no
traceback), in a process of its own that no other run has touched.

    python tests/snakemake_cli_runs.py CASES.json RESULTS.json [PARALLEL]

CASES.json maps a case name to [working folder, argument, ...]; RESULTS.json
receives {name: [exit status, stdout and stderr]}. PARALLEL children run at
a time (default 2).
"""

import json
import os
import sys
import traceback
from pathlib import Path

from snakemake.cli import main as snakemake_main
from snakemake.workflow import Workflow


def _child(workdir: str, argv: list[str], output: Path) -> None:
    """The forked run: never returns."""
    code = 1
    try:
        fd = os.open(output, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.chdir(workdir)
        Workflow._rundir = str(Path.cwd().absolute())   # taken at import: the folder the command starts in
        sys.argv = ["snakemake", *argv]
        try:
            snakemake_main(argv)
            code = 0
        except SystemExit as exit_:   # as the interpreter ends on it
            if exit_.code is None or isinstance(exit_.code, int):
                code = exit_.code or 0
            else:   # a message: printed, status 1
                print(exit_.code, file=sys.stderr)
                code = 1
    except BaseException:   # noqa: BLE001 - reported as the run's output, as the interpreter would
        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def run_all(cases: dict[str, list[str]], outputs: Path, parallel: int) -> dict[str, list]:
    outputs.mkdir(parents=True, exist_ok=True)
    pending = list(cases.items())
    running: dict[int, tuple[str, Path]] = {}
    results = {}
    while pending or running:
        while pending and len(running) < parallel:
            name, (workdir, *argv) = pending.pop(0)
            output = outputs / f"{len(results) + len(running)}.out"
            pid = os.fork()
            if pid == 0:
                _child(workdir, argv, output)
            running[pid] = (name, output)
        pid, status = os.wait()
        name, output = running.pop(pid)
        results[name] = [os.waitstatus_to_exitcode(status), output.read_text(errors="replace")]
    return results


if __name__ == "__main__":
    cases_path, results_path = Path(sys.argv[1]), Path(sys.argv[2])
    parallel = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    outcome = run_all(json.loads(cases_path.read_text()), results_path.with_suffix(".outputs"), parallel)
    results_path.write_text(json.dumps(outcome))
