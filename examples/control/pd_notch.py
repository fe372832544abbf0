"""PD + notch attitude controller for a flexible spacecraft, designed on kanegen's plant.

    cargo run --release -- linearize slew_pd --omega 0 --out plant.npz
    python3 examples/control/pd_notch.py plant.npz

Needs numpy, scipy and python-control (`pip install control scipy numpy`). The plant is
torque -> (theta, omega, tip) of a free hub with a flexible panel at rest; the controller
is a PD law on theta with a notch at the first unconstrained (free-free) mode, and the
script prints the open- and closed-loop poles and the damping of every closed-loop mode.
"""

import sys

import control as ct
import numpy as np

path = sys.argv[1] if len(sys.argv) > 1 else "plant.npz"
z = np.load(path)
A, B, C, D = z["A"], z["B"], z["C"], z["D"]
outputs = [str(s) for s in z["outputs"]]
plant = ct.ss(A, B, C, D)
theta = plant[outputs.index("theta"), 0]  # torque -> theta

# The rigid body: theta/tau -> 1/(J_total s^2) at low frequency.
w_low = 1e-3
j_total = 1.0 / (abs(ct.evalfr(theta, 1j * w_low)) * w_low**2)
poles = np.linalg.eigvals(A)
flexible = sorted(p.imag for p in poles if p.imag > 1e-6)
w1 = flexible[0]  # first unconstrained mode, rad/s
print(f"plant: {A.shape[0]} states, J_total = {j_total:.4f} kg m^2, "
      f"first unconstrained mode {w1 / (2 * np.pi):.4f} Hz")

# PD for a rigid-body bandwidth a fifth of the first mode, critically damped.
wb = w1 / 5.0
kp, kd = j_total * wb**2, 2.0 * j_total * wb
s = ct.tf("s")
pd = kp + kd * s / (1 + s / (20 * wb))           # rolled-off derivative
notch = (s**2 + 2 * 0.02 * w1 * s + w1**2) / (s**2 + 2 * 0.7 * w1 * s + w1**2)
controller = pd * notch

loop = controller * theta
closed = ct.feedback(loop, 1)
cl_poles = np.sort_complex(ct.poles(closed))
gm, pm, _, _ = ct.margin(loop)
print(f"PD gains kp = {kp:.4f} N m/rad, kd = {kd:.4f} N m s/rad; "
      f"notch at {w1 / (2 * np.pi):.4f} Hz")
print(f"margins: gain {20 * np.log10(gm):.1f} dB, phase {pm:.1f} deg")
print("closed-loop poles (1/s), damping ratio:")
for p in cl_poles:
    if p.imag >= 0:
        zeta = -p.real / abs(p) if abs(p) > 0 else 1.0
        print(f"  {p.real:+.6e} {p.imag:+.6e}i   zeta = {zeta:.4f}")
# A mode that does not couple to theta (zero participation: the stretch mode of this
# panel) is both a pole and a zero of theta/tau: the controller cannot see it and it stays
# undamped (zeta = 0), which is marginal, not unstable.
stable = all(p.real < 1e-9 * max(abs(p), 1.0) for p in cl_poles)
print("closed loop stable (no pole in the right half-plane):", stable)
sys.exit(0 if stable else 1)
