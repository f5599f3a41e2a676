"""End-to-end time of the paper's run, sampled and continuous.

Times the whole command, as a user runs it::

    python -m ftc run paper --out DIR --execution discrete   # Ts = 1 ms
    python -m ftc run paper --out DIR                        # integrator

in fresh interpreters (imports, designs, thresholds, the three loops,
results.json, the figures, report.html and the exports), the two in turn
so that a drift of the machine's speed reaches both, and prints their
medians, the discrete run against its goal (under 5 s) and the ratio
discrete/continuous.  The stages are read from the command's progress
lines: the time from one line to the next, medians over the repetitions.
Numba's compiled kernel is cached per machine: the first sampled run
after installing or changing ``ftc/_kernel.py`` compiles it and is not
counted (``--warmup``).

Usage::

    python benchmarks/end_to_end.py [--repeat 3] [--warmup 1]
        [--workers N]
"""

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 5.0
STAGE = re.compile(r"^\[\s*([0-9.]+) s\] (.*)$")


def run(execution, out, workers=None):
    """Wall time of one command and its stages (label -> seconds)."""
    cmd = [sys.executable, '-m', 'ftc', 'run', 'paper', '--out', str(out)]
    if execution == 'discrete':
        cmd += ['--execution', 'discrete']
    if workers:
        cmd += ['--workers', str(workers)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    marks = [(float(m[1]), m[2]) for m in map(STAGE.match,
                                              proc.stderr.splitlines()) if m]
    stages = {}
    for (t, label), (t_next, _) in zip(marks, marks[1:]):
        label = _stage(label)
        stages[label] = stages.get(label, 0.0) + t_next - t
    # The progress clock starts after the imports and stops at the last
    # stage, the outputs: both are the rest of the wall time.
    stages['imports and writing the outputs'] = wall - marks[-1][0]
    return wall, stages


def _stage(label):
    if label.startswith('simulating'):
        return 'simulating the loops'
    if label.startswith('thresholds'):
        return 'thresholds and fault signatures'
    return 'designs'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--warmup', type=int, default=1,
                        help="uncounted sampled runs first (numba's cache)")
    parser.add_argument('--workers', type=int,
                        help="passed to the command (default: its own)")
    args = parser.parse_args(argv)
    times = {'discrete': [], 'continuous': []}
    stages = {'discrete': [], 'continuous': []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.warmup):
            run('discrete', Path(tmp) / f"warm{k}", args.workers)
        for k in range(args.repeat):
            for execution in times:
                wall, st = run(execution, Path(tmp) / f"{execution}{k}",
                               args.workers)
                times[execution].append(wall)
                stages[execution].append(st)
    med = {e: statistics.median(v) for e, v in times.items()}
    for e in times:
        print(f"run paper --execution {e}: median {med[e]:.1f} s "
              f"({', '.join(f'{t:.1f}' for t in times[e])})")
        for label in stages[e][0]:
            print(f"    {label:32s} "
                  f"{statistics.median(s[label] for s in stages[e]):5.1f} s")
    print(f"discrete: {med['discrete']:.1f} s [< {GOAL_S:g} s]; "
          f"discrete/continuous {med['discrete'] / med['continuous']:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
