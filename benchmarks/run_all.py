"""Run every ``benchmarks/bench_*.py`` (each as its own process) and collect their JSON.

Each benchmark script accepts ``--out DIR`` and writes ``DIR/<name>.json`` (figures plus
machine info, see ``_common.write_result``). Usage: ``python benchmarks/run_all.py --out DIR``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(HERE / "results"))
    parser.add_argument("--only", default="", help="run only benchmarks whose name contains this")
    args = parser.parse_args()
    scripts = sorted(p for p in HERE.glob("bench_*.py") if args.only in p.stem)
    failed = []
    for script in scripts:
        t0 = time.perf_counter()
        print(f"== {script.stem}", flush=True)
        rc = subprocess.call([sys.executable, str(script), "--out", args.out])
        print(
            f"== {script.stem}: {'ok' if rc == 0 else f'FAILED ({rc})'} "
            f"in {time.perf_counter() - t0:.1f} s",
            flush=True,
        )
        if rc:
            failed.append(script.stem)
    print(f"results in {args.out}")
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
