"""Run one episode spec read as JSON from stdin; write its record as one JSON line to stdout.

Used by `run_in_fresh_process` for backends that allow one simulation per process. The
process ends as soon as the process that started it (argument 1, its pid) is gone.
"""

from __future__ import annotations

import json
import sys

from localmotion.sweep.episodes import EpisodeSpec, json_record, run_here
from localmotion.sweep.lifeline import exit_with_parent


def main() -> None:
    """Read the spec, run it here, write the record."""
    if len(sys.argv) > 1:
        exit_with_parent(int(sys.argv[1]))
    job = json.loads(sys.stdin.read())
    record = run_here(EpisodeSpec(**job["spec"]), job["trace_ticks"], job.get("limit_s"))
    sys.stdout.write(json.dumps(json_record(record)) + "\n")


if __name__ == "__main__":
    main()
