"""A benchmark's measurement in a process of its own (a script's last line of JSON)."""

import json
import subprocess
import sys


def run_json(code, args, *, env, cwd):
    """Run ``python -c code args...`` and return the JSON object its last line prints."""
    done = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code, *map(str, args)],
        env=env,
        cwd=cwd,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])
