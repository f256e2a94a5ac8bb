"""Parent memory of a campaign run against its size (run by ``make bench``).

Runs a campaign of N short jobs (a 15 m straight at 35 km/h, a Stanley gain swept
over N values) in a fresh interpreter with the process pool and prints the
parent's peak resident memory, for N = 100 and N = 2,000.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile

SCRIPT = """
import resource, sys, tempfile
from pathbench.campaign.schema import loads_campaign
from pathbench.execution.runner import run_campaign
n = int(sys.argv[1])
c = loads_campaign('''
name: mem
courses: [{{kind: straight, length: 15}}]
speeds_kmh: [35]
trackers: {{stanley: {{k: {{linspace: [0.5, 5.0, %d]}}}}}}
''' % n)
s = run_campaign(c, sys.argv[2], workers=2)
print(n, s.ran, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", help="also write {jobs: MB} to this JSON file")
    args = ap.parse_args(argv)
    print("parent peak resident memory vs campaign size (process pool, 2 workers):")
    found: dict[str, float] = {}
    for n in (100, 2000):
        with tempfile.TemporaryDirectory() as tmp:
            code = SCRIPT.replace("{{", "{").replace("}}", "}")
            cmd = [sys.executable, "-c", code, str(n), tmp]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True)
            jobs, ran, rss = out.stdout.split()
            print(f"  {int(jobs):6d} jobs ({ran} run): {float(rss):6.0f} MB")
            found[jobs] = float(rss)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(found, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
