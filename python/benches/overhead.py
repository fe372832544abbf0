"""What the Python layer costs: Model.simulate against the same run made entirely in Rust
(the library call, timed inside the extension) and against the CLI's whole process; and
the cost per call of a Python torque callable (it crosses the GIL).

    python python/benches/overhead.py [--repeat 7] [--cli target/release/kanegen]

Prints medians over the repeats, measured in one run (the machine is shared: compare the
ratios, not the absolute times).
"""

import argparse
import os
import statistics
import subprocess
import tempfile
import time

import kanegen

p = argparse.ArgumentParser()
p.add_argument("--repeat", type=int, default=7)
p.add_argument("--cli", default=os.path.join(os.path.dirname(__file__), "..", "..", "target",
                                             "release", "kanegen"))
a = p.parse_args()


def median_time(f, repeat=a.repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


beam = kanegen.load("kane1987_beam")
beam.simulate(dt_out=0.01)  # warm up (page in the code)
# Interleaved, so that a change of the machine's load hits both alike.
rust_times, py_times, layer = [], [], []
for _ in range(a.repeat):
    rust_times.append(kanegen._rust_simulate_seconds("kane1987_beam", dt_out=0.01))
    t0 = time.perf_counter()
    run = beam.simulate(dt_out=0.01)
    py_times.append(time.perf_counter() - t0)
    # What the Python layer adds to this very call: all but the run's own wall time.
    layer.append(py_times[-1] - run.stats["wall_s"])
rust, py = statistics.median(rust_times), statistics.median(py_times)
rows = len(run)
print(f"kane1987_beam, dt_out = 0.01 ({rows} rows), median of {a.repeat} interleaved runs:")
print(f"  Rust library call (same run, in the extension)      {rust * 1e3:9.2f} ms"
      f"   (min {min(rust_times) * 1e3:.2f})")
print(f"  Model.simulate (Python, NumPy columns)              {py * 1e3:9.2f} ms"
      f"   (min {min(py_times) * 1e3:.2f})   {py / rust:6.3f} x the Rust call")
print(f"  of which the Python layer (threads, arrays, stats)  {statistics.median(layer) * 1e3:9.2f} ms"
      f"   {statistics.median(layer) / py * 100:5.1f} % of the call")
if os.path.isfile(a.cli):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "beam.csv")
        cli = median_time(lambda: subprocess.run(
            [a.cli, "simulate", "kane1987_beam", "--dt-out", "0.01", "--out", out],
            check=True, capture_output=True))
    print(f"  CLI whole process (kanegen simulate --out)          {cli * 1e3:9.2f} ms"
          f"   Model.simulate is {cli / py:6.3f} x faster")
else:
    print(f"  (no CLI at {a.cli}: build it with cargo build --release)")

# A Python torque callable against the built-in law it equals (slew_pd's PD).
slew = kanegen.load("slew_pd")
calls = [0]


def pd(t, theta, omega, q, u):
    calls[0] += 1
    return -4.0 * (theta - 0.5) - 4.0 * omega


opts = dict(t_end=20.0, method="dopri5", rtol=1e-8, atol=1e-10, dt_out=0.01)
built_in = median_time(lambda: slew.simulate(**opts))
calls[0] = 0
slew.simulate(torque=pd, **opts)
n = calls[0]
with_py = median_time(lambda: slew.simulate(torque=pd, **opts))
print(f"slew_pd, dopri5 rtol 1e-8, 20 s: built-in PD {built_in * 1e3:.2f} ms, Python PD "
      f"{with_py * 1e3:.2f} ms for {n} calls: {(with_py - built_in) / n * 1e6:.2f} µs per call")
