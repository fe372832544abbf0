#!/usr/bin/env python3
"""Kane, Ryan & Banerjee 1987 beam: SymPy/PyDy against the kanegen binary, end to end.

The same system as models/kane1987_beam.toml (read from that file), built independently in
sympy.physics.mechanics:

* assumed modes: the clamped-free beam functions C_k(xi) of docs/physics.md section 3
  (transverse u3 = sum C_k v_k) and the axial sines sin((2i-1) pi xi / 2) (stretch s);
* full-order kinematics: u1 = s - 1/2 int_0^x (du3/dxi)^2 dxi, nothing truncated;
* the continuum as particles at Gauss-Legendre points of the span (mass rho A L w_p), the
  foreshortening coefficients int_0^{x_p} C_k' C_l' evaluated numerically at each point;
* strain energy U = 1/2 q^T K q (modal stiffness integrals EA int s'^2, EI int u3''^2), its
  generalized active forces -K q added to Kane's forcing;
* the spin-up law (eq. 31) as PyDy "specifieds" omega(t), omegadot(t).

KanesMethod derives M(q) u' = f(q, u, t); pydy.codegen generates and compiles the Cython
RHS; scipy.integrate.solve_ivp(method="Radau") integrates it. Only the solve is timed as
PyDy's cost; derivation and compilation are reported separately.

Then the kanegen binary runs as a whole process (`kanegen simulate kane1987_beam ...
--out <csv>`), repeated, and every error is measured on the CSV it wrote, against one
reference (kanegen radau5 at rtol 1e-12), itself cross-checked against scipy's Radau at
rtol 1e-11 on the PyDy model. Error = max over the output grid of |tip - tip_ref| /
max |tip_ref|.
"""

import argparse
import hashlib
import json
import os
import pickle
import shlex
import shutil
import statistics
import subprocess
import sys
import time
import tomllib

import numpy as np
import scipy
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))


# ----------------------------------------------------------------------------------------
# Mode functions (independent of kanegen's Rust code; same definitions, docs/physics.md 3)
# ----------------------------------------------------------------------------------------
def clamped_root(m):
    """m-th positive root of cos b cosh b = -1, as cos b + sech b = 0."""
    c = (2 * m - 1) * np.pi / 2
    return brentq(lambda b: np.cos(b) + 1.0 / np.cosh(b), c - 0.5, c + 0.5, xtol=1e-15)


class Clamped:
    """C(xi) = cosh b xi - cos b xi - sigma (sinh b xi - sin b xi), in a form that does not
    cancel: the growing and decaying exponentials written separately."""

    def __init__(self, m):
        b = clamped_root(m)
        self.b = b
        self.sigma = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
        e = np.exp(-b)
        den = 1.0 - e * e + 2.0 * e * np.sin(b)
        # (1 - sigma) e^b, bounded.
        self.grow = 2.0 * (np.sin(b) - np.cos(b) - e) / den

    def d(self, order, xi):
        b = self.b
        xi = np.asarray(xi, dtype=float)
        up = np.exp(b * (xi - 1.0))
        down = np.exp(-b * xi)
        s, c = np.sin(b * xi), np.cos(b * xi)
        cd, sd = [(c, s), (-s, c), (-c, -s), (s, -c)][order % 4]
        parity = 1.0 if order % 2 == 0 else -1.0
        hyp = 0.5 * (self.grow * up + parity * (1.0 + self.sigma) * down)
        return b**order * (hyp - cd + self.sigma * sd)


def sine_d(i, order, xi):
    k = (2 * i - 1) * np.pi / 2
    f = [np.sin, np.cos, lambda z: -np.sin(z), lambda z: -np.cos(z)][order % 4]
    return k**order * f(k * np.asarray(xi, dtype=float))


def gauss(n, a=0.0, b=1.0):
    x, w = np.polynomial.legendre.leggauss(n)
    return a + (b - a) * (x + 1) / 2, w * (b - a) / 2


def composite_gauss(panels, per_panel):
    xs, ws = [], []
    edges = np.linspace(0.0, 1.0, panels + 1)
    for a, b in zip(edges[:-1], edges[1:]):
        x, w = gauss(per_panel, a, b)
        xs.append(x)
        ws.append(w)
    return np.concatenate(xs), np.concatenate(ws)


# ----------------------------------------------------------------------------------------
# The model file
# ----------------------------------------------------------------------------------------
def read_model(path):
    with open(path, "rb") as f:
        m = tomllib.load(f)
    p, hub, modes = m["plate"], m["hub"], m["modes"]
    assert m["order"] == "full" and hub["motion"] == "spin_up"
    assert hub.get("radius", 0.0) == 0.0 and p["poisson_ratio"] == 0.0
    nt, nty = modes["transverse"]
    ns, nsy = modes.get("stretch_x", [0, 1])
    assert nty == 1 and nsy == 1 and modes.get("stretch_y", [0, 0])[0] == 0
    E, h, b = p["youngs_modulus"], p["thickness"], p["width"]
    return dict(
        L=p["length"],
        rhoA=p["areal_density"] * b,  # kg/m
        EA=E * h * b,  # beta1 b (nu = 0)
        EI=E * h**3 / 12 * b,  # D b
        Omega=hub["steady_rate"],
        T=hub["ramp_time"],
        t_end=m["simulation"]["t_end"],
        n_transverse=nt,
        n_stretch=ns,
    )


def spin(t, Om, T):
    """Eq. 31: omega and omegadot."""
    if t <= T:
        return (
            Om / T * (t - T / (2 * np.pi) * np.sin(2 * np.pi * t / T)),
            Om / T * (1 - np.cos(2 * np.pi * t / T)),
        )
    return Om, 0.0


# ----------------------------------------------------------------------------------------
# Derivation with sympy.physics.mechanics
# ----------------------------------------------------------------------------------------
def derive(P, panels, per_panel):
    import sympy as sm
    import sympy.physics.mechanics as me

    L, ns, nt = P["L"], P["n_stretch"], P["n_transverse"]
    trans = [Clamped(k + 1) for k in range(nt)]
    s = me.dynamicsymbols(f"s1:{ns + 1}")
    v = me.dynamicsymbols(f"v1:{nt + 1}")
    us = me.dynamicsymbols(f"us1:{ns + 1}")
    uv = me.dynamicsymbols(f"uv1:{nt + 1}")
    q, u = list(s) + list(v), list(us) + list(uv)
    w, wd = me.dynamicsymbols("omega omegadot")
    t = me.dynamicsymbols._t

    N = me.ReferenceFrame("N")
    A = me.ReferenceFrame("A")
    theta = me.dynamicsymbols("theta")
    A.orient_axis(N, N.y, theta)
    A.set_ang_vel(N, w * A.y)  # the prescribed hub rate, about a2
    O = me.Point("O")
    O.set_vel(N, 0)

    xi, wq = composite_gauss(panels, per_panel)
    particles = []
    for p, (x, wt) in enumerate(zip(xi, wq)):
        # Foreshortening kernel H_kl(x) = int_0^x C_k' C_l' dxi, by Gauss on [0, x].
        gx, gw = gauss(40, 0.0, x)
        d1 = [c.d(1, gx) for c in trans]
        fore = 0
        for k in range(nt):
            for l in range(nt):
                fore += float(np.dot(gw, d1[k] * d1[l])) * v[k] * v[l]
        # d/dx = (1/L) d/dxi: u1 = s - 1/(2 L) sum H_kl v_k v_l.
        u1 = sum(float(sine_d(i + 1, 0, x)) * s[i] for i in range(ns)) - fore / (2 * L)
        u3 = sum(float(trans[k].d(0, x)) * v[k] for k in range(nt))
        pt = O.locatenew(f"P{p}", (L * x + u1) * A.x + u3 * A.z)
        pt.set_vel(N, pt.pos_from(O).dt(N))
        particles.append(me.Particle(f"m{p}", pt, P["rhoA"] * L * float(wt)))

    kd = [qi.diff(t) - ui for qi, ui in zip(q, u)]
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    kane.kanes_equations(particles, [])

    # Generalized active forces of the strain energy: -K q (K diagonal: the modes are
    # orthogonal in s' and in u3''; computed by quadrature all the same).
    gx, gw = composite_gauss(16, 16)
    K = np.zeros((ns + nt, ns + nt))
    for i in range(ns):
        for j in range(ns):
            K[i, j] = P["EA"] / L * np.dot(gw, sine_d(i + 1, 1, gx) * sine_d(j + 1, 1, gx))
    for k in range(nt):
        for l in range(nt):
            K[ns + k, ns + l] = P["EI"] / L**3 * np.dot(gw, trans[k].d(2, gx) * trans[l].d(2, gx))
    K[np.abs(K) < 1e-12 * np.abs(K).max()] = 0.0
    Fk = -sm.Matrix(K.tolist()) * sm.Matrix(q)

    M = kane.mass_matrix
    f = (kane.forcing + Fk).subs({w.diff(t): wd})
    tip = [float(c.d(0, 1.0)) for c in trans]
    return dict(M=M, f=f, q=q, u=u, kd=[u_ for u_ in u], specifieds=[w, wd], tip=tip, ns=ns, nt=nt)


def build(P, panels, per_panel, cache_dir):
    """Derive and compile (timed), or load both from the cache."""
    import sympy as sm
    from pydy.codegen.ode_function_generators import CythonODEFunctionGenerator

    import inspect

    import pydy

    # The cache key: what the equations depend on (the derivation's code, the model's
    # numbers, the quadrature, the library versions).
    src = "".join(inspect.getsource(o) for o in (derive, Clamped, clamped_root, sine_d, gauss,
                                                   composite_gauss))
    versions = [sm.__version__, pydy.__version__, np.__version__, sys.version]
    key = hashlib.sha256(
        (src + json.dumps([P, panels, per_panel, versions], sort_keys=True)).encode()
    ).hexdigest()[:16]
    cdir = os.path.join(cache_dir, key)
    os.makedirs(cdir, exist_ok=True)
    eqs_file = os.path.join(cdir, "equations.pickle")
    timing_file = os.path.join(cdir, "timing.json")
    cached = os.path.exists(eqs_file)
    if cached:
        with open(eqs_file, "rb") as fh:
            eqs = pickle.load(fh)
        with open(timing_file) as fh:
            times = json.load(fh)
    else:
        t0 = time.perf_counter()
        eqs = derive(P, panels, per_panel)
        times = {"derive_s": time.perf_counter() - t0}
        with open(eqs_file, "wb") as fh:
            pickle.dump(eqs, fh)

    class Cached(CythonODEFunctionGenerator):
        """pydy's Cython generator; the compiled module is kept in the cache directory and
        imported from there on the next run (pydy itself always recompiles)."""

        def _cythonize(self, outputs, inputs):
            import importlib

            prefix = "kane1987_" + key
            so = [n for n in os.listdir(cdir) if n.startswith(prefix + "_0") and n.endswith(".so")]
            if so:
                sys.path.insert(0, cdir)
                try:
                    return getattr(importlib.import_module(prefix + "_0"), "eval")
                finally:
                    sys.path.remove(cdir)
            from pydy.codegen.cython_code import CythonMatrixGenerator

            CythonMatrixGenerator._module_counter = 0
            g = CythonMatrixGenerator(inputs, outputs, prefix=prefix, cse=True)
            return g.compile(tmp_dir=cdir)

        def _set_eval_array(self, f):
            # pydy 0.9.4 hands the compiled function a list for an empty constants vector,
            # which its Cython signature refuses; bind an empty array instead (the same
            # one-lambda call path as pydy's own).
            # solve_ivp may pass arrays that are not C-contiguous: pydy's own
            # force_c_contiguous copies, as here.
            empty, c = np.empty(0), np.ascontiguousarray
            self.eval_arrays = lambda q, u, r, p: f(c(q), c(u), c(r), empty, *self._empties)

    t0 = time.perf_counter()
    gen = Cached(
        eqs["f"],
        eqs["q"],
        eqs["u"],
        [],
        mass_matrix=eqs["M"],
        coordinate_derivatives=sm_matrix(eqs["kd"]),
        specifieds=eqs["specifieds"],
        force_c_contiguous=True,
    )
    rhs = gen.generate()
    if not cached:
        times["compile_s"] = time.perf_counter() - t0
        with open(timing_file, "w") as fh:
            json.dump(times, fh)
    return eqs, rhs, times, cached, cdir


def sm_matrix(xs):
    import sympy as sm

    return sm.Matrix(xs)


# ----------------------------------------------------------------------------------------
# Runs
# ----------------------------------------------------------------------------------------
def pydy_solve(rhs, P, n, grid, method, rtol, atol):
    Om, T = P["Omega"], P["T"]
    r = lambda x, t: np.array(spin(t, Om, T))  # noqa: E731
    p = np.empty(0)
    # pydy's rhs returns the same output array at every call; solve_ivp keeps f values
    # (Radau's f(y_n), the base point of its finite-difference Jacobian), which the next
    # call would overwrite: the Jacobian comes out zero and the steps collapse to ~1/omega
    # of the axial modes (measured: 20 s and 260k RHS calls at rtol 1e-6 without it).
    # A copy per call (~0.3 us beside pydy's ~23 us per call) is the correct use.
    fun = lambda t, x: rhs(x, t, r, p).copy()  # noqa: E731
    c0, t0 = time.process_time(), time.perf_counter()
    sol = solve_ivp(fun, (0.0, P["t_end"]), np.zeros(2 * n), method=method,
                    rtol=rtol, atol=atol, t_eval=grid)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert sol.success, sol.message
    sol.cpu = cpu
    return sol, wall


def tip_of(sol, eqs):
    ns, nt = eqs["ns"], eqs["nt"]
    return np.asarray(eqs["tip"]) @ sol.y[ns : ns + nt]


def read_csv(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
    d = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(head.index("t"), head.index("tip")))
    return d[:, 0], d[:, 1]


def run_kanegen(exe, model, args, out, repeats):
    """The whole `kanegen simulate` process, `repeats` times: wall time (hyperfine, exec to
    exit without a shell, when it is installed; else perf_counter around the spawn, which
    adds Python's own spawn cost) and CPU time (user + system of the child, from wait4: what
    a loaded machine disturbs least)."""
    cmd = [exe, "simulate", model, *args, "--out", out]
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr.decode()}")
    if repeats <= 1:
        return {"wall": [float("nan")], "cpu": [float("nan")], "how": "-"}, cmd
    walls, cpus = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, _, ru = os.wait4(p.pid, 0)
        walls.append(time.perf_counter() - t0)
        cpus.append(ru.ru_utime + ru.ru_stime)
        p.returncode = 0
    how = "perf_counter"
    if shutil.which("hyperfine"):
        js = out + ".json"
        subprocess.run(["hyperfine", "-N", "-w", "3", "-r", str(repeats), "--export-json", js,
                        shlex.join(cmd)], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        with open(js) as f:
            walls = json.load(f)["results"][0]["times"]
        how = "hyperfine"
    return {"wall": walls, "cpu": cpus, "how": how}, cmd


def err(tip, ref, peak):
    return float(np.max(np.abs(tip - ref)) / peak)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kanegen", default=os.path.join(ROOT, "target", "release", "kanegen"))
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "kane1987_beam.toml"))
    ap.add_argument("--cache", default=os.path.join(ROOT, "target", "pydy-cache"))
    ap.add_argument("--panels", type=int, default=1, help="Gauss panels along the span")
    ap.add_argument("--per-panel", type=int, default=32, help="Gauss points per panel")
    ap.add_argument("--dt-out", type=float, default=0.01, help="common output grid, s")
    ap.add_argument("--pydy-rtol", type=float, default=1e-6)
    ap.add_argument("--pydy-atol", type=float, default=1e-9)
    ap.add_argument("--pydy-repeats", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=20, help="kanegen process repeats")
    ap.add_argument("--kanegen-tol", default="radau9:1e-7:1.2e-10,radau9:2e-8:8e-11,"
                    "radau9:1e-8:7e-11,radau9:1e-8:5e-11,1e-8:5e-11,1e-8:3e-11,1e-7:3e-11",
                    help="rtol:atol pairs tried, radau5 unless written method:rtol:atol "
                    "(the tip error is set mostly by atol)")
    ap.add_argument("--rounds", type=int, default=0,
                    help="after the comparison, this many rounds of one PyDy solve followed by "
                    "the fastest kanegen setting (--repeats processes), so that both sides are "
                    "timed on the same state of a shared machine; prints each round's ratio")
    ap.add_argument("--in-process", type=int, default=0, metavar="ROUNDS",
                    help="also time kanegen in this Python process (the `kanegen` module, "
                    "docs/python.md: Model.simulate, rows returned as arrays) against PyDy's "
                    "solve, ROUNDS rounds alternated; both sides then pay no process start")
    ap.add_argument("--no-crosscheck", action="store_true",
                    help="skip scipy Radau at rtol 1e-11 on the PyDy model")
    a = ap.parse_args()

    P = read_model(a.model)
    n = P["n_stretch"] + P["n_transverse"]
    grid = np.round(np.arange(0.0, P["t_end"] + 0.5 * a.dt_out, a.dt_out) / a.dt_out) * a.dt_out
    print(f"model {os.path.relpath(a.model, ROOT)}: L = {P['L']} m, EI = {P['EI']:.6g} N m^2, "
          f"rho A = {P['rhoA']:.6g} kg/m, EA = {P['EA']:.6g} N, Omega = {P['Omega']} rad/s, "
          f"T = {P['T']} s, t_end = {P['t_end']} s, {P['n_transverse']} transverse + "
          f"{P['n_stretch']} axial modes, full order")
    import pydy
    import sympy
    import Cython

    print(f"python {sys.version.split()[0]}, sympy {sympy.__version__}, pydy {pydy.__version__}, "
          f"scipy {scipy.__version__}, numpy {np.__version__}, cython {Cython.__version__}")
    print(f"load average before: {os.getloadavg()[0]:.2f} (nproc {os.cpu_count()})")

    eqs, rhs, times, cached, cdir = build(P, a.panels, a.per_panel, a.cache)
    print(f"PyDy: {a.panels * a.per_panel} particles ({a.panels} Gauss panels x {a.per_panel}); "
          f"derivation {times['derive_s']:.1f} s, Cython generation + compilation "
          f"{times['compile_s']:.1f} s" + (f" (from the cache {os.path.relpath(cdir, ROOT)})" if cached else ""))

    tmp = os.path.join(a.cache, "csv")
    os.makedirs(tmp, exist_ok=True)

    # The reference: kanegen radau5 at rtol 1e-12.
    ref_csv = os.path.join(tmp, "ref.csv")
    _, cmd = run_kanegen(a.kanegen, "kane1987_beam",
                         ["--integrator", "radau5", "--rtol", "1e-12", "--atol", "1e-12",
                          "--dt-out", str(a.dt_out)], ref_csv, 1)
    tg, ref = read_csv(ref_csv)
    assert np.allclose(tg, grid, atol=1e-9), "output grids differ"
    peak = float(np.max(np.abs(ref)))
    print(f"reference: {' '.join(cmd[1:])}; max |tip| = {peak:.9f} m")

    if not a.no_crosscheck:
        sol, wall = pydy_solve(rhs, P, n, grid, "Radau", 1e-11, 1e-14)
        print(f"cross-check: PyDy model, scipy Radau rtol 1e-11 ({wall:.1f} s, {sol.nfev} RHS): "
              f"|tip - tip_ref| / peak <= {err(tip_of(sol, eqs), ref, peak):.2e}  "
              f"(two independent derivations of the same model)")

    # PyDy's solve, timed alone.
    pydy_walls, pydy_cpus = [], []
    for _ in range(a.pydy_repeats):
        sol, wall = pydy_solve(rhs, P, n, grid, "Radau", a.pydy_rtol, a.pydy_atol)
        pydy_walls.append(wall)
        pydy_cpus.append(sol.cpu)
    e_pydy = err(tip_of(sol, eqs), ref, peak)
    t_pydy, c_pydy = min(pydy_walls), min(pydy_cpus)
    print(f"PyDy Cython RHS + scipy Radau rtol {a.pydy_rtol:g} atol {a.pydy_atol:g}, solve alone "
          f"({a.pydy_repeats} runs): wall best {t_pydy * 1e3:.0f} ms, median "
          f"{statistics.median(pydy_walls) * 1e3:.0f} ms; CPU best {c_pydy * 1e3:.0f} ms "
          f"({sol.nfev} RHS, {sol.njev} Jacobians, {sol.nlu} LU); error {e_pydy:.2e} of the peak")

    # kanegen, whole process, CSV written; error measured on that CSV.
    print(f"kanegen: the whole process `kanegen simulate kane1987_beam --integrator M --rtol R "
          f"--atol A --dt-out {a.dt_out} --out <csv>`, {a.repeats} runs each:")
    best = None
    for pair in a.kanegen_tol.split(","):
        method, rt, at = parse_pair(pair)
        out = os.path.join(tmp, f"k_{method}_{rt}_{at}.csv")
        args = ["--integrator", method, "--rtol", rt, "--atol", at, "--dt-out", str(a.dt_out)]
        t, _ = run_kanegen(a.kanegen, "kane1987_beam", args, out, a.repeats)
        _, tip = read_csv(out)
        e = err(tip, ref, peak)
        tb, tm, cb = min(t["wall"]), statistics.median(t["wall"]), min(t["cpu"])
        ok = e <= e_pydy
        print(f"  {method} rtol {rt} atol {at}: wall best {tb * 1e3:.2f} ms, median {tm * 1e3:.2f} ms "
              f"({t['how']}); CPU best {cb * 1e3:.2f} ms; error {e:.2e}"
              f"{'  <= PyDy error' if ok else ''}")
        if ok and (best is None or tb < best[1]):
            best = (pair, tb, tm, cb, e)
    if best is None:
        print("no kanegen setting tried reached PyDy's error")
        return 1
    pair, tb, tm, cb, e = best
    print(f"fastest kanegen at equal or smaller error: {pair} ({e:.2e} <= {e_pydy:.2e}); "
          f"PyDy solve / kanegen whole process = {t_pydy / tb:.0f}x wall (best/best), "
          f"{statistics.median(pydy_walls) / tm:.0f}x wall (median/median), "
          f"{c_pydy / cb:.0f}x CPU (best/best)")
    if a.rounds > 0:
        rounds_ratio(a, P, n, grid, rhs, pair, tmp)
    if a.in_process > 0:
        in_process_ratio(a, P, n, grid, rhs, pair, ref, peak, e_pydy)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


def parse_pair(pair):
    """`method:rtol:atol` or `rtol:atol` (radau5) as (method, rtol, atol) strings."""
    parts = pair.split(":")
    return (parts[0], *parts[1:]) if len(parts) == 3 else ("radau5", *parts)


def alternate(a, P, n, grid, rhs, rounds, kanegen_times, what):
    """`rounds` rounds of one PyDy solve followed by kanegen_times() (a list of seconds):
    the host's speed drifts on a shared machine (PyDy's solve has moved by 1.7x between
    runs 20 s apart), and a ratio taken within one round sees both sides on the same state
    of it. Prints each round's ratio and their median."""
    ratios, medians = [], []
    for i in range(rounds):
        _, wall = pydy_solve(rhs, P, n, grid, "Radau", a.pydy_rtol, a.pydy_atol)
        ts = kanegen_times()
        tb, tm = min(ts), statistics.median(ts)
        ratios.append(wall / tb)
        medians.append(wall / tm)
        print(f"  round {i + 1}: PyDy solve {wall * 1e3:.0f} ms, kanegen best {tb * 1e3:.2f} ms, "
              f"median {tm * 1e3:.2f} ms: {wall / tb:.0f}x (to best), {wall / tm:.0f}x (to median); "
              f"load {os.getloadavg()[0]:.2f}")
    print(f"{what}, median over {rounds} rounds: {statistics.median(ratios):.0f}x to kanegen's "
          f"best, {statistics.median(medians):.0f}x to its median "
          f"(range {min(ratios):.0f}-{max(ratios):.0f}x to best)")


def in_process_ratio(a, P, n, grid, rhs, pair, ref, peak, e_pydy):
    """PyDy's solve against `kanegen.Model.simulate` in the same Python process, alternated
    `in_process` rounds (one PyDy solve, then `repeats` kanegen runs)."""
    try:
        import kanegen
    except ImportError:
        print("in-process: skipped (no `kanegen` module in this Python: pip install ./python)")
        return
    method, rt, at = parse_pair(pair)
    model = kanegen.load("kane1987_beam")  # the compiled model, not the file by path
    assert not model.interpreted
    run = lambda: model.simulate(method=method, rtol=float(rt), atol=float(at),  # noqa: E731
                                 dt_out=a.dt_out)
    e = err(np.asarray(run()["tip"]), ref, peak)
    print(f"in-process: the kanegen module, Model.simulate({method}, rtol {rt}, "
          f"atol {at}, dt_out {a.dt_out}): error {e:.2e}"
          f"{'  <= PyDy error' if e <= e_pydy else '  > PyDy error'}; {a.in_process} rounds:")

    def times():
        ts = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            run()
            ts.append(time.perf_counter() - t0)
        return ts

    alternate(a, P, n, grid, rhs, a.in_process, times,
              "in-process: PyDy solve / kanegen Model.simulate")


def rounds_ratio(a, P, n, grid, rhs, pair, tmp):
    """PyDy's solve against `repeats` kanegen processes of one setting, alternated
    `rounds` times."""
    method, rt, at = parse_pair(pair)
    out = os.path.join(tmp, f"r_{method}_{rt}_{at}.csv")
    args = ["--integrator", method, "--rtol", rt, "--atol", at, "--dt-out", str(a.dt_out)]
    print(f"{a.rounds} rounds of one PyDy solve, then {a.repeats} kanegen processes ({pair}):")
    alternate(a, P, n, grid, rhs, a.rounds,
              lambda: run_kanegen(a.kanegen, "kane1987_beam", args, out, a.repeats)[0]["wall"],
              "rounds: PyDy solve / kanegen whole process")


if __name__ == "__main__":
    sys.exit(main())
