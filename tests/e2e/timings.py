"""Summarise the browser tests' waits: ``python tests/e2e/timings.py FILE``.

``FILE`` holds the JSON lines the tests append with ``SDSRM_E2E_TIMINGS=FILE`` (see
:mod:`harness`); prints, per wait, how often it ran, its median and its worst time.
"""

from __future__ import annotations

import json
import statistics
import sys
from collections import defaultdict


def main(path: str) -> None:
    seconds: dict[str, list[float]] = defaultdict(list)
    with open(path, encoding="utf-8") as f:
        for line in f:
            row = json.loads(line)
            seconds[row["wait"]].append(float(row["seconds"]))
    print(f"{'wait':48s} {'n':>4s} {'p50 s':>8s} {'worst s':>8s}")
    for what, values in seconds.items():
        print(f"{what:48s} {len(values):4d} {statistics.median(values):8.2f} {max(values):8.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
