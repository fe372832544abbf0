# %% [markdown]
# # kanegen from Python: a spin-up, a controlled slew and a linear plant
#
#     pip install ./python            # from the repository root, in a virtual environment
#     python python/examples/spin_up_and_plant.py [--plot spin_up.png]
#
# Cells (`# %%`) run one by one in Jupyter or VS Code. Plots need matplotlib (skipped with
# a note when it is not installed); the rest only numpy.

# %%
import sys
import time

import numpy as np

import kanegen

print("compiled models:", ", ".join(kanegen.models()))

# %% [markdown]
# ## Dynamic stiffening: first order against zero order through a spin-up to 15 rad/s

# %%
first = kanegen.load("seed_spinup_omega15")
zero = kanegen.load("seed_spinup_omega15_zero")
print(first, zero, sep="\n")
runs = {}
for m in (first, zero):
    t0 = time.perf_counter()
    runs[m.order] = m.simulate(dt_out=0.01)
    r = runs[m.order]
    print(f"{m.name}: {len(r)} rows in {time.perf_counter() - t0:.3f} s, "
          f"max |tip| = {r.stats['max_tip']:.4e} m, diverged = {r.diverged}"
          + (f" at t = {r.t_diverged:.2f} s" if r.diverged else ""))

# %% [markdown]
# ## A slew under a PD controller written in Python (the hub of slew_pd is free)

# %%
slew = kanegen.load("slew_pd")
target, kp, kd = 0.5, 4.0, 4.0


def pd(t, theta, omega, q, u):
    return -kp * (theta - target) - kd * omega


def pd_jacobian(t, theta, omega, q, u):  # lets an implicit method take long steps
    return (-kp, -kd, [0.0] * len(q), [0.0] * len(u))


t0 = time.perf_counter()
run = slew.simulate(t_end=10.0, method="radau5", rtol=1e-8, atol=1e-10, dt_out=0.01,
                    torque=pd, torque_jacobian=pd_jacobian)
print(f"slew: {time.perf_counter() - t0:.3f} s")
print(f"slew: theta(10 s) = {run['theta'][-1]:.4f} rad, "
      f"max |tip| = {np.max(np.abs(run['tip'])):.3e} m")
print(run.outcome)

# %% [markdown]
# ## The linear plant of the free spacecraft at rest: torque in; angle, rate, tip out

# %%
plant = kanegen.load("seed_free_slow").linearize(omega=0.0)
A, B, C, D = plant["a"], plant["b"], plant["c"], plant["d"]
print(f"{A.shape[0]} states, inputs {plant['inputs']}, outputs {plant['outputs']}")
freq = sorted(p for p in plant["poles_hz"] if p > 0)
print("unconstrained modes (Hz):", ", ".join(f"{f:.4f}" for f in freq[:4]))
modes = kanegen.load("seed_free_slow").frequencies(omega=0.0)
print("hub-held modes (Hz):    ", ", ".join(f"{f:.4f}" for f in modes["frequencies_hz"][:4]))

# %% [markdown]
# ## Plot (matplotlib, if installed)

# %%
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
    print("matplotlib is not installed: no plot (pip install matplotlib)")

if plt is not None:
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), constrained_layout=True)
    for order, r in runs.items():
        ax1.plot(r["t"], r["tip"], label=f"{order} order")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("tip deflection [m]")
    ax1.set_ylim(-0.05, 0.05)
    ax1.set_title("spin-up to 15 rad/s: the zero-order model diverges")
    ax1.legend()
    ax2.plot(run["t"], run["theta"])
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("θ [rad]")
    ax2.set_title("slew_pd under a Python PD law")
    out = sys.argv[sys.argv.index("--plot") + 1] if "--plot" in sys.argv else "spin_up.png"
    fig.savefig(out, dpi=100)
    print("wrote", out)
