"""The Python frame against the Rust batch call it wraps, and its memory.

    cargo build --release --example batch_timing
    python python/bench/frame_overhead.py [N] [ROUNDS] [--json]

Alternates the Rust example in its `frame` mode (bulk_frame on N points,
timed inside the process) and shearfree.frame on the same N points (timed
around the call: broadcasting, formula parsing, the orientation survey and
the arrays), ROUNDS times each, all outputs and with
outputs=("kappa1", "kappa3"), and prints the medians and their ratios.
The memory a point costs is the peak resident set of a fresh process
during one call on 2e6 points above its resident set before the call (the
coordinates already made; Linux: the peak is reset through
/proc/self/clear_refs), per point. The scene is overhead.py's: omega = 0.5 erfc((r - 1 +
0.4 z^2)/0.15), N points along r in [0.5, 1.5] at z = 0.3.
"""

import json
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
OMEGA = "0.5*erfc((r - 1 + 0.4*z^2)/0.15)"
CURVATURES = ("kappa1", "kappa3")


def rust_seconds(n, repeats):
    exe = ROOT / "target" / "release" / "examples" / "batch_timing"
    out = subprocess.run([str(exe), str(n), str(repeats), "frame"], check=True,
                         capture_output=True, text=True).stdout.split("\n")
    rows = [line.split() for line in out if line.strip()]
    assert all(int(r[1]) == n for r in rows), rows
    return [float(r[0]) for r in rows[1:]]  # the first call warms up


def points(n):
    return 0.5 + np.arange(n) / max(n - 1, 1), np.full(n, 0.3)


def python_seconds(n, repeats, outputs=None):
    r, z = points(n)
    times = []
    for _ in range(repeats + 1):
        t = time.perf_counter()
        res = shearfree.frame(r, z, omega=OMEGA, outputs=outputs)
        times.append(time.perf_counter() - t)
        assert int((res["status"] == 0).sum()) == n
    return times[1:]


MEMORY_PROBE = """
import sys, numpy as np, shearfree
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
n = int(sys.argv[1]); outputs = None if sys.argv[2] == "all" else tuple(sys.argv[2].split(","))
r = 0.5 + np.arange(n) / (n - 1); z = np.full(n, 0.3)
shearfree.frame(r[:1000], z[:1000], omega=sys.argv[3], outputs=outputs)
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak resident set (VmHWM) starts again from the current one
before = status("VmRSS:")
res = shearfree.frame(r, z, omega=sys.argv[3], outputs=outputs)
print((status("VmHWM:") - before) / n)
"""


def bytes_per_point(outputs, n=2_000_000):
    arg = "all" if outputs is None else ",".join(outputs)
    out = subprocess.run([sys.executable, "-c", MEMORY_PROBE, str(n), arg, OMEGA],
                         check=True, capture_output=True, text=True).stdout
    return float(out.strip())


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 1_000_000
    rounds = int(args[1]) if len(args) > 1 else 5
    rust, py_all, py_k = [], [], []
    for _ in range(rounds):
        rust += rust_seconds(n, 3)
        py_all += python_seconds(n, 2)
        py_k += python_seconds(n, 2, CURVATURES)
    mr, ma, mk = (statistics.median(x) for x in (rust, py_all, py_k))
    report = {
        "points": n, "rounds": rounds,
        "rust_frame_s": mr, "python_frame_s": ma, "python_frame_curvatures_s": mk,
        "frame_overhead": ma / mr, "frame_curvatures_overhead": mk / mr,
        "bytes_per_point": {"all": bytes_per_point(None),
                            "theta,kappa1,kappa3": bytes_per_point(CURVATURES)},
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores",
        "python": platform.python_version(), "numpy": np.__version__,
    }
    if "--json" in sys.argv:
        print(json.dumps(report))
        return
    print(f"machine: {report['machine']}, Python {report['python']}, numpy {report['numpy']}")
    print(f"N = {n} points, {len(rust)} Rust and {len(py_all)} Python timings per method (medians)")
    print(f"Rust bulk_frame:                              {mr:.4f} s")
    print(f"shearfree.frame, all outputs:                 {ma:.4f} s  ratio {ma / mr:.3f}")
    print(f"shearfree.frame, outputs=('kappa1','kappa3'): {mk:.4f} s  ratio {mk / mr:.3f}")
    b = report["bytes_per_point"]
    print(f"memory a point: all outputs {b['all']:.0f} B, theta and the curvatures "
          f"{b['theta,kappa1,kappa3']:.0f} B")


if __name__ == "__main__":
    main()
