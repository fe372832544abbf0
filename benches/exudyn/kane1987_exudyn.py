#!/usr/bin/env python3
"""Kane, Ryan & Banerjee 1987 spin-up against a geometrically exact finite-element solution
that no one here wrote: Exudyn's ANCF cable elements (ObjectANCFCable2D: exact axial strain
|r'| - 1 and exact curvature), generalized-alpha, converged in elements and step.

The beam is models/kane1987_beam.toml's (read from it): L, E, A = b h, I = b h^3/12,
rho A = areal density times width. Its root node is held by a GenericJoint to ground that
fixes the root's position and the direction of its slope and turns that direction by the
hub angle theta(t) of the spin-up law (paper eq. 31, integrated here in closed form); the
slope's length stays free, so the root may stretch axially as the beam does everywhere
else ("clamp with free axial stretch"). Newton stops on its increment (residualMode 1):
the default residual test stalls at about 1e-8 on this axially stiff problem.

Output: the tip deflection in the hub frame, u3 = -(-sin theta x_tip + cos theta y_tip)
(kanegen's a3 is the lagging side of a spin about a2), on the grid t = 0, 0.01, ..., 30 s,
for each (elements, step) pair, and the reference: the finest mesh with Richardson
extrapolation in the step (generalized-alpha is second order). The reference series is
written to benches/exudyn/kane1987_reference.csv (committed: tests read it without Python)
and compared with `kanegen simulate kane1987_beam` (full order); both are timed.

Skips with a message when exudyn is missing.
"""

import argparse
import math
import os
import subprocess
import sys
import time
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

try:
    import numpy as np
    import exudyn as exu
    from exudyn.beams import GenerateBeamElementsAlongLine
    from exudyn.utilities import (
        Cable2D,
        GenericJoint,
        MarkerBodyRigid,
        MarkerNodeRigid,
        SensorNode,
    )
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"skipped: {e} (pip install exudyn==1.13.6 numpy)")
    sys.exit(0)


def beam_data(path):
    with open(path, "rb") as f:
        m = tomllib.load(f)
    p, hub = m["plate"], m["hub"]
    b, h = p["width"], p["thickness"]
    return {
        "L": p["length"],
        "EA": p["youngs_modulus"] * b * h,
        "EI": p["youngs_modulus"] * b * h ** 3 / 12.0,
        "rhoA": p["areal_density"] * b,
        "Omega": hub["steady_rate"],
        "T": hub["ramp_time"],
        "t_end": m["simulation"]["t_end"],
    }


def theta(t, omega, ramp):
    """Hub angle of eq. 31: omega(t) = Omega/T (t - sin(k t)/k), k = 2 pi/T, integrated."""
    if t <= 0.0:
        return 0.0
    k = 2.0 * math.pi / ramp
    if t < ramp:
        return omega / ramp * (0.5 * t * t + (math.cos(k * t) - 1.0) / (k * k))
    return 0.5 * omega * ramp + omega * (t - ramp)


def run(d, elements, step, dt_out, tol):
    """Tip deflection u3 on the output grid, and the wall time of the solve."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    template = Cable2D(
        nodeNumbers=[-1, -1],
        physicsMassPerLength=d["rhoA"],
        physicsBendingStiffness=d["EI"],
        physicsAxialStiffness=d["EA"],
    )
    cable = GenerateBeamElementsAlongLine(
        mbs, [0, 0, 0], [d["L"], 0, 0], elements, template,
        groundConstraintsStart=None, groundConstraintsEnd=None,
    )
    nodes = cable["nodes"]
    ground = mbs.CreateGround(referencePosition=[0, 0, 0])
    m_ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))
    m_root = mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0]))
    omega, ramp = d["Omega"], d["T"]

    def offset(mbs, t, item, params):
        return [0, 0, 0, 0, 0, theta(t, omega, ramp)]

    mbs.AddObject(GenericJoint(markerNumbers=[m_ground, m_root], constrainedAxes=[1, 1, 0, 0, 0, 1],
                               offsetUserFunction=offset))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                      outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.endTime = d["t_end"]
    s.timeIntegration.numberOfSteps = int(round(d["t_end"] / step))
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.newton.residualMode = 1
    s.timeIntegration.newton.relativeTolerance = tol
    s.timeIntegration.newton.absoluteTolerance = tol
    s.timeIntegration.newton.useModifiedNewton = True
    s.solution.file.write = False
    s.solution.sensors.writePeriod = dt_out
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    t0 = time.perf_counter()
    mbs.SolveDynamic(s)
    wall = time.perf_counter() - t0
    data = mbs.GetSensorStoredData(sensor)
    t = data[:, 0]
    x, y = data[:, 1], data[:, 2]
    th = np.array([theta(ti, omega, ramp) for ti in t])
    u3 = -(-np.sin(th) * x + np.cos(th) * y)
    grid = np.round(np.arange(0.0, d["t_end"] + 0.5 * dt_out, dt_out), 10)
    return np.interp(grid, t, u3), grid, wall


def kanegen_run(exe, model, grid_dt, args):
    out = os.path.join(ROOT, "target", "exudyn-kanegen.csv")
    cmd = [exe, "simulate", model, "--dt-out", str(grid_dt), "--out", out] + args
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    data = np.genfromtxt(out, delimiter=",", names=True)
    return data["t"], data["tip"], wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kanegen", default=os.path.join(ROOT, "target", "release", "kanegen"))
    ap.add_argument("--elements", default="16,32", help="meshes (the last is the reference's)")
    ap.add_argument("--steps", default="2e-3,1e-3", help="steps (the last two extrapolated)")
    ap.add_argument("--tol", type=float, default=1e-10, help="Newton increment tolerance")
    ap.add_argument("--dt-out", type=float, default=0.01)
    ap.add_argument("--write", action="store_true", help="write the reference CSV")
    ap.add_argument("--ramp-scale", type=float, default=1.0,
                    help="ramp time and end time times this (10: the slow ramp, its own CSV)")
    ap.add_argument("--model", default=None,
                    help="another beam model file (default models/kane1987_beam.toml; the "
                         "reference CSV is only written for the default)")
    ap.add_argument("--compare", default="kane1987_beam,kane1987_beam_nonlinear",
                    help="kanegen models (names or files) compared with the reference")
    ap.add_argument("--ramp-time", type=float, default=None,
                    help="ramp time T in s (end time 2 T; its CSV ends in _T<T>), instead of "
                         "--ramp-scale")
    a = ap.parse_args()
    model_path = a.model or os.path.join(ROOT, "models", "kane1987_beam.toml")
    d = beam_data(model_path)
    if a.ramp_time is not None:
        d["T"], d["t_end"] = a.ramp_time, 2.0 * a.ramp_time
        suffix = f"_T{a.ramp_time:g}"
    else:
        d["T"] *= a.ramp_scale
        d["t_end"] *= a.ramp_scale
        suffix = "" if a.ramp_scale == 1.0 else f"_ramp{a.ramp_scale:g}"
    sets = [] if suffix == "" else [
        "--set", f"hub.ramp_time={d['T']}", "--t-end", str(d["t_end"])]
    # The reference CSV: kane1987[_rampS]_reference.csv for the default model, else
    # <model file stem><suffix>_reference.csv.
    stem = "kane1987" if a.model is None else os.path.splitext(os.path.basename(a.model))[0]
    elements = [int(x) for x in a.elements.split(",")]
    steps = [float(x) for x in a.steps.split(",")]
    print(f"Exudyn {exu.__version__}: ANCF cable, L = {d['L']} m, EA = {d['EA']:.6g} N, "
          f"EI = {d['EI']:.6g} N m^2, rho A = {d['rhoA']:.6g} kg/m, Omega = {d['Omega']}, T = {d['T']}")
    results = {}
    for ne in elements:
        for h in steps:
            u, grid, wall = run(d, ne, h, a.dt_out, a.tol)
            results[(ne, h)] = (u, wall)
            print(f"  {ne:3d} elements, step {h:g} s: peak {np.max(np.abs(u)):.7f} m, "
                  f"wall {wall:.2f} s", flush=True)
    ne = elements[-1]
    if len(steps) < 2:
        sys.exit("give at least two --steps (the last two are extrapolated)")
    (u1, _), (u2, _) = results[(ne, steps[-2])], results[(ne, steps[-1])]
    ratio = steps[-2] / steps[-1]
    ref = u2 + (u2 - u1) / (ratio ** 2 - 1.0)
    if len(steps) >= 3:
        # The Richardson estimate of the coarser pair, against the finest: how far the
        # extrapolation itself has converged.
        (u0, _) = results[(ne, steps[-3])]
        r0 = steps[-3] / steps[-2]
        coarse_ref = u1 + (u1 - u0) / (r0 ** 2 - 1.0)
        print(f"  Richardson of ({steps[-3]:g}, {steps[-2]:g}) against ({steps[-2]:g}, {steps[-1]:g}): "
              f"{np.max(np.abs(coarse_ref - ref)) / np.max(np.abs(ref)):.2e} of the peak")
    peak = np.max(np.abs(ref))
    print(f"reference: {ne} elements, Richardson of steps {steps[-2]:g}, {steps[-1]:g}: "
          f"peak {peak:.7f} m; step error of the finer step {np.max(np.abs(u2 - ref)) / peak:.2e}")
    if len(elements) > 1:
        coarse = results[(elements[-2], steps[-1])][0]
        print(f"  mesh: {elements[-2]} against {ne} elements at step {steps[-1]:g}: "
              f"{np.max(np.abs(coarse - u2)) / peak:.2e} of the peak")
    if a.write:
        path = os.path.join(HERE, f"{stem}{suffix}_reference.csv")
        shown = os.path.relpath(model_path, ROOT)
        how = " ".join(sys.argv[1:])
        with open(path, "w") as f:
            f.write(f"# Exudyn {exu.__version__} ANCF cable reference of {shown}: "
                    f"{ne} elements, generalized-alpha, Richardson of steps {steps[-2]:g}, {steps[-1]:g} s "
                    f"(benches/exudyn/kane1987_exudyn.py {how}); "
                    f"T = {d['T']:g} s\n")
            f.write("t,tip\n")
            for t, v in zip(grid, ref):
                f.write(f"{t:.2f},{v:.9e}\n")
        print(f"wrote {path}")
    if os.path.exists(a.kanegen):
        best = min(w for (_, w) in results.values())
        after = grid > d["T"]
        for model in a.compare.split(","):
            t, tip, wall = kanegen_run(a.kanegen, model, a.dt_out, sets)
            n = min(len(tip), len(ref))
            gap = np.abs(tip[:n] - ref[:n])
            k = int(np.argmax(gap))
            print(f"kanegen {model} (the model file's settings): peak {np.max(np.abs(tip)):.7f} m, "
                  f"wall {wall * 1e3:.1f} ms (whole process)")
            print(f"  gap to the reference: {gap[k] / peak:.2e} of the peak (at t = {grid[k]:.2f} s); "
                  f"residual vibration after the ramp: kanegen {np.max(np.abs(tip[:n][after[:n]])):.5f} m, "
                  f"Exudyn {np.max(np.abs(ref[:n][after[:n]])):.5f} m")
            print(f"  time: Exudyn's fastest run here {best:.2f} s = {best / wall:.0f}x kanegen's process")
    else:
        print(f"(no kanegen binary at {a.kanegen}: build it with cargo build --release)")


if __name__ == "__main__":
    main()
