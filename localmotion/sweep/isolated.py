"""Run one episode spec read as JSON from stdin; write its record as one JSON line to stdout.

Used by `run_in_fresh_process` for backends that allow one simulation per process.
"""

from __future__ import annotations

import json
import sys

from localmotion.sweep.episodes import EpisodeSpec, run_here


def main() -> None:
    """Read the spec, run it here, write the record."""
    spec = EpisodeSpec(**json.loads(sys.stdin.read()))
    sys.stdout.write(json.dumps(run_here(spec)) + "\n")


if __name__ == "__main__":
    main()
