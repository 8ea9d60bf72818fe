"""How a finished workflow run's time splits across rules, from Snakemake's benchmark files.

Reads every ``results/benchmarks/**/*.tsv`` (one per job, written by each
rule's ``benchmark:``) and prints, per rule: jobs, summed wall time [s], the
longest job [s], summed CPU time [s] and the largest peak memory (max_rss)
[MB], with each rule's share of the summed wall time. The wall time of the
run itself is not in these files: time the ``snakemake`` command.

    python benchmarks/workflow_split.py [results/benchmarks]
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path


def rule_of(path: Path, root: Path) -> str:
    """The rule a benchmark file belongs to: its first folder under root, or its stem."""
    parts = path.relative_to(root).parts
    return parts[0] if len(parts) > 1 else path.stem


def read_jobs(root: Path) -> dict[str, list[dict[str, float]]]:
    """{rule: [one row per job]}; a job benchmarked with repeats counts its last row."""
    jobs: dict[str, list[dict[str, float]]] = defaultdict(list)
    for path in sorted(root.rglob("*.tsv")):
        rows = list(csv.DictReader(path.open(), delimiter="\t"))
        if rows:
            row = rows[-1]
            jobs[rule_of(path, root)].append(
                {key: float(row[key]) for key in ("s", "cpu_time", "max_rss") if row.get(key) not in (None, "", "NA")})
    return dict(jobs)


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/benchmarks")
    jobs = read_jobs(root)
    if not jobs:
        sys.exit(f"no benchmark files under {root}")
    total = sum(job["s"] for rows in jobs.values() for job in rows)
    print(f"{'rule':<26}{'jobs':>6}{'wall s':>10}{'share':>8}{'longest s':>11}{'cpu s':>10}{'max_rss MB':>12}")
    for rule, rows in sorted(jobs.items(), key=lambda item: -sum(j["s"] for j in item[1])):
        wall = sum(j["s"] for j in rows)
        print(f"{rule:<26}{len(rows):>6}{wall:>10.1f}{wall / total:>8.1%}{max(j['s'] for j in rows):>11.1f}"
              f"{sum(j.get('cpu_time', 0.0) for j in rows):>10.1f}{max(j.get('max_rss', 0.0) for j in rows):>12.0f}")
    print(f"{'all jobs':<26}{sum(map(len, jobs.values())):>6}{total:>10.1f}")


if __name__ == "__main__":
    main()
