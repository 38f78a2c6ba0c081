"""The cost of a Python call against the Rust batch API it wraps, in one run.

    cargo build --release --example batch_timing
    python python/bench/overhead.py [N] [ROUNDS]

Alternates the Rust example (residual_into on N points, timed inside the
process, with one output buffer reused across calls and with a new one per
call) and shearfree.residual on the same N points (timed around the call,
so it includes broadcasting, formula parsing, the orientation survey,
unpacking the results into arrays and the reshape), ROUNDS times each, and
prints the medians and their ratio. The scene is the example's:
omega = 0.5 erfc((r - 1 + 0.4 z^2)/0.15), mu = 0.4 (1 - 0.75 theta^2),
N points along r in [0.5, 1.5] at z = 0.3.
"""

import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

import shearfree

ROOT = pathlib.Path(__file__).resolve().parents[2]


def rust_seconds(n, repeats, *mode):
    exe = ROOT / "target" / "release" / "examples" / "batch_timing"
    out = subprocess.run([str(exe), str(n), str(repeats), *mode], check=True,
                         capture_output=True, text=True).stdout.split("\n")
    rows = [line.split() for line in out if line.strip()]
    assert all(int(r[1]) == n for r in rows), rows
    return [float(r[0]) for r in rows[1:]]  # the first call warms up


def python_seconds(n, repeats, **kw):
    r = 0.5 + np.arange(n) / max(n - 1, 1)
    z = np.full(n, 0.3)
    times = []
    for _ in range(repeats + 1):
        t = time.perf_counter()
        res = shearfree.residual(r, z, omega="0.5*erfc((r - 1 + 0.4*z^2)/0.15)",
                                 mu="0.4*(1 - 0.75*theta^2)", **kw)
        times.append(time.perf_counter() - t)
        assert int((res["status"] == 0).sum()) == n
    return times[1:]


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    rust, fresh, py, py_given = [], [], [], []
    for _ in range(rounds):
        rust += rust_seconds(n, 3)
        fresh += rust_seconds(n, 3, "fresh")
        py += python_seconds(n, 2)
        py_given += python_seconds(n, 2, orientation="as-given")
    mr, mf, mp, mg = (statistics.median(x) for x in (rust, fresh, py, py_given))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"N = {n} points, {len(rust)} Rust and {len(py)} Python timings per method (medians)")
    print(f"Rust residual_into, output buffer reused:    {mr:.4f} s")
    print(f"Rust residual_into, new buffer per call:     {mf:.4f} s  ratio {mf / mr:.3f}")
    print(f"shearfree.residual (orientation='auto'):     {mp:.4f} s  ratio {mp / mr:.3f} "
          f"({mp / mf:.3f} of the new-buffer call)")
    print(f"shearfree.residual (orientation='as-given'): {mg:.4f} s  ratio {mg / mr:.3f} "
          f"({mg / mf:.3f} of the new-buffer call)")


if __name__ == "__main__":
    main()
