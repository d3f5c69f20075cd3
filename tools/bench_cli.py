#!/usr/bin/env python3
"""Benchmark of the ``snake`` command's start-up: ``snake --help`` vs ``import snake``.

Measures, each in a fresh interpreter and as CPU time (user + system, so that other jobs
on the machine do not count): the baseline ``python -c "import snake"``, then
``snake --help``, ``snake keygen --help`` and ``snake experiment --help``.
Target (issue 43, point 4): ``snake --help`` <= 1 s, i.e. close to the baseline (it
imports no command module); the ratio to the baseline is what compares across machines.

Usage: python tools/bench_cli.py [--repeat 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CASES = {
    "import snake (baseline)": ["-c", "import snake"],
    "snake --help": ["-m", "snake.cli", "--help"],
    "snake keygen --help": ["-m", "snake.cli", "keygen", "--help"],
    "snake experiment --help": ["-m", "snake.cli", "experiment", "--help"],
}


def cpu_seconds(argv: list[str]) -> float:
    """CPU time (user + system) of one ``python ARGV`` run [s]."""
    before = os.times()
    subprocess.run([sys.executable, *argv], check=True, stdout=subprocess.DEVNULL)
    after = os.times()
    return (after.children_user - before.children_user
            + after.children_system - before.children_system)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="runs per case (best is kept)")
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args = parser.parse_args()
    cpu_seconds(CASES["import snake (baseline)"])  # warm the file cache
    results = {name: min(cpu_seconds(argv) for _ in range(args.repeat))
               for name, argv in CASES.items()}
    base = results["import snake (baseline)"]
    for name, seconds in results.items():
        target = "(target <= 1 s)" if name == "snake --help" else ""
        print(f"{name:28s} {seconds:6.3f} s CPU  {seconds / base:5.2f}x baseline  {target}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
