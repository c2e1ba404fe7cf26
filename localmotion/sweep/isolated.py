"""Run episode specs read as JSON lines from stdin, one at a time; write each record as one
JSON line to stdout.

The child interpreter of `localmotion.sweep.episodes.Interpreter`, for backends that allow one
simulation per process. Whatever an episode prints (Python or native code) goes to stderr, so
stdout holds only the records. The process ends at the end of its input, or as soon as the
process that started it (argument 1, its pid) is gone.
"""

from __future__ import annotations

import json
import os
import sys

from localmotion.sweep.episodes import EpisodeSpec, json_record, run_here
from localmotion.sweep.lifeline import exit_with_parent


def main() -> None:
    """Read the specs, run each here, write each record."""
    if len(sys.argv) > 1:
        exit_with_parent(int(sys.argv[1]))
    records = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # file descriptor 1 (print, a simulator's messages) now writes to stderr
    for line in sys.stdin:
        job = json.loads(line)
        record = run_here(EpisodeSpec(**job["spec"]), job["trace_ticks"], job.get("limit_s"))
        records.write(json.dumps(json_record(record)) + "\n")
        records.flush()


if __name__ == "__main__":
    main()
