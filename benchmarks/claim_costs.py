"""Measure the cost of every claim and write the estimate a claims package ships for scheduling.

``kalman check -j N`` submits claims longest first, from the wall times of earlier
runs (:mod:`kalman.claims.schedule`).  A fresh install has none; it reads instead
the file ``claim-costs.json`` shipped beside the package's ``*.toml`` claims.  This
script writes that file from a measured run: the CPU seconds of every claim run
alone in a forked child (:func:`bench_claims.measure`, which depends little on the
load of a shared machine), rounded to 0.1 s.  The estimate only orders the
submission of the claims; no verdict, number or report depends on it.

Run from the repository root, on the installed paper:
``python benchmarks/claim_costs.py [--write]`` (``--write`` replaces
``checks/claim-costs.json``; without it the file is printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import bench_claims

HERE = Path(__file__).resolve().parent
#: the shipped estimate of the paper (the package ``kalman.checks`` lives in ``checks/``)
TARGET = HERE.parent / "checks" / "claim-costs.json"


def estimate() -> dict[str, object]:
    """The content of ``claim-costs.json``: how it was made, and the seconds by claim id."""
    measured = bench_claims.measure()
    return {
        "generated_by": "python benchmarks/claim_costs.py --write",
        "measure": "CPU seconds of each claim run alone in a forked child (bench_claims.py)",
        "seconds": {claim: round(cpu, 1) for claim, (cpu, _) in sorted(measured.items())},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"replace {TARGET.name}")
    args = parser.parse_args(argv)
    text = json.dumps(estimate(), indent=1) + "\n"
    if args.write:
        TARGET.write_text(text, encoding="utf-8")
        print(f"wrote {TARGET.relative_to(HERE.parent)}")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
