"""Peak memory of every refusal in tests/test_hostile_input.py's command-line table.

    python benchmarks/hostile_memory.py

Each case runs as its own `python -m seqmotion` process; the table gives its exit code and peak
resident memory (ru_maxrss). The goal: every refusal under 1 GB.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_hostile_input import CLI_CASES, make_hostile_place


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        place = make_hostile_place(Path(tmp))
        for name, argv in CLI_CASES:
            args = [a.format(bad=place["bad"], out=place["out"]) for a in argv]
            script = ("import resource, sys\nfrom seqmotion.cli import main\n"
                      "try:\n    code = main(sys.argv[1:])\nexcept SystemExit as e:\n    code = e.code\n"
                      "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, code, file=sys.stderr)")
            done = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True)
            peak_kb, code = done.stderr.strip().splitlines()[-1].split()
            rows.append((name, int(code), int(peak_kb) / 1024))
    print("| case | exit | peak RSS (MB) |\n|---|---|---|")
    for name, code, peak in rows:
        print(f"| {name} | {code} | {peak:.0f} |")
    worst = max(rows, key=lambda r: r[2])
    print(f"\n{len(rows)} cases; the largest peak: {worst[0]} at {worst[2]:.0f} MB; "
          f"{sum(r[1] == 2 for r in rows)} exit 2")
    return 0 if worst[2] < 1024 else 1


if __name__ == "__main__":
    sys.exit(main())
