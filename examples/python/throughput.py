#!/usr/bin/env python3
"""The vectorised ik / fk against a Python loop over the single call (not a test: figures to read).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/throughput.py [N]

N poses (default 100 000) in and around the service area; each figure is the best of three runs.
"""

import os
import platform
import sys
import time

import numpy as np

import tripod


def best(f, runs=3):
    t = []
    for _ in range(runs):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
    r = tripod.Robot()
    rng = np.random.default_rng(1)
    lo, hi = r.phi_range
    q = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(0.8, 1.6, n), rng.uniform(-0.5, 0.8, n), rng.uniform(lo, hi, n)])
    l = r.ik(q)
    rows_q, rows_l = list(q), list(l)

    def loop_fk():
        for x in rows_l:
            try:
                r.fk(x)
            except tripod.Error:
                pass

    figures = [
        ("ik, vectorised", best(lambda: r.ik(q))),
        ("ik, Python loop", best(lambda: [r.ik(x) for x in rows_q], 1)),
        ("ik + limits mask, vectorised", best(lambda: r.ik(q, return_mask=True))),
        ("fk, vectorised", best(lambda: r.fk(l))),
        ("fk, Python loop", best(loop_fk, 1)),
    ]
    cpu = "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print("tripod %s, Python %s, numpy %s, %d poses; %s, %d cores" % (tripod.__version__, platform.python_version(),
                                                                     np.__version__, n, cpu, os.cpu_count()))
    for name, t in figures:
        print("  %-30s %8.1f ms  %10.0f calls/s  %7.0f ns each" % (name, t * 1e3, n / t, t / n * 1e9))
    print("  speed-up: ik %.0fx, fk %.0fx" % (figures[1][1] / figures[0][1], figures[4][1] / figures[3][1]))


if __name__ == "__main__":
    main()
