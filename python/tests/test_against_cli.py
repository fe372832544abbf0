"""Python results equal the CLI's (same code, same settings): the trajectory CSV of the
paper's seed scenes and the Kane 1987 beam, rhs, frequencies, linearize and sweep."""

import math

import numpy as np
import pytest

import kanegen

# (model, t_end, dt_out): short horizons of every seed scene and the beam, each method
# its model file's default (Wilson-θ, radau, ...).
SCENES = [
    ("seed_spinup_omega10", 2.0, 0.01),
    ("seed_spinup_omega15", 2.0, 0.01),
    ("seed_spinup_omega15_zero", 2.0, 0.01),
    ("seed_free_fast", 2.0, 0.01),
    ("seed_free_fast_zero", 2.0, 0.01),
    ("seed_free_slow", 2.0, 0.01),
    ("seed_free_slow_zero", 2.0, 0.01),
    ("kane1987_beam", 3.0, 0.01),
]


def assert_columns_equal(header, cols, run, rtol=1e-12):
    assert run.csv_columns == header
    for name in header:
        a = np.asarray(cols[name], dtype=float)
        b = run[name]
        assert a.shape == b.shape, name
        scale = max(np.max(np.abs(a)), 1e-300)
        # Per entry: relative to the entry, with the column's scale as the floor for
        # entries near zero.
        err = np.abs(a - b) / np.maximum(np.abs(a), 1e-9 * scale)
        assert np.max(err, initial=0.0) <= rtol, f"{name}: {np.max(err):.3e}"


@pytest.mark.parametrize("name,t_end,dt_out", SCENES)
def test_simulate_equals_cli_csv(name, t_end, dt_out, cli, csv_reader, tmp_path):
    out = tmp_path / f"{name}.csv"
    cli("simulate", name, "--t-end", t_end, "--dt-out", dt_out, "--out", out)
    header, cols = csv_reader(out)
    run = kanegen.load(name).simulate(t_end=t_end, dt_out=dt_out)
    assert len(run) == len(cols["t"]) == round(t_end / dt_out) + 1
    assert_columns_equal(header, cols, run)


def test_simulate_every_step_and_other_method_equal_cli(cli, csv_reader, tmp_path):
    out = tmp_path / "x.csv"
    cli("simulate", "seed_free_slow", "--integrator", "radau5", "--rtol", "1e-8",
        "--atol", "1e-10", "--t-end", "1", "--out", out)
    header, cols = csv_reader(out)
    run = kanegen.load("seed_free_slow").simulate(method="radau5", rtol=1e-8, atol=1e-10,
                                                   t_end=1.0)
    assert_columns_equal(header, cols, run)


def test_set_equals_cli_set(cli, csv_reader, tmp_path):
    out = tmp_path / "x.csv"
    cli("simulate", "seed_spinup_omega10", "--set", "hub.steady_rate=12",
        "--set", "initial.transverse=[0.01,0,0,0,0,0]", "--t-end", "1", "--dt-out", "0.05", "--out", out)
    header, cols = csv_reader(out)
    run = kanegen.load("seed_spinup_omega10").simulate(
        t_end=1.0, dt_out=0.05, set={"hub.steady_rate": 12, "initial.transverse": [0.01, 0, 0, 0, 0, 0]})
    assert_columns_equal(header, cols, run)


def test_with_parameters_equals_cli_set(cli, csv_reader, tmp_path):
    m = kanegen.load("param_spinup")
    assert "plate.thickness" in m.parameters
    out = tmp_path / "x.csv"
    cli("simulate", "param_spinup", "--set", "plate.thickness=0.003", "--t-end", "1",
        "--dt-out", "0.05", "--out", out)
    header, cols = csv_reader(out)
    for model in (m.with_parameters({"plate.thickness": 0.003}),
                  m.with_parameters(plate__thickness=0.003),
                  m.with_parameters(thickness=0.003)):
        assert_columns_equal(header, cols, model.simulate(t_end=1.0, dt_out=0.05))
    # ... and differs from the file's own thickness (the parameter reached the equations).
    base = m.simulate(t_end=1.0, dt_out=0.05)
    assert np.max(np.abs(base["tip"] - np.asarray(cols["tip"]))) > 1e-6


def test_speeds_are_the_derivative_of_the_coordinates():
    # u = q̇ (Kane's speeds of these models): the u_ columns against a central difference
    # of the q_ columns of a finely sampled accurate run. The transverse coordinates only:
    # the stretch modes oscillate at kHz, beyond what a difference of the rows resolves.
    m = kanegen.load("seed_free_fast")
    run = m.simulate(t_end=0.2, dt_out=1e-4, method="dop853", rtol=1e-11, atol=1e-12)
    q, u, t = run["q"], run["u"], run["t"]
    names = [c for c in m.coordinates if c != "theta"]
    assert q.shape == u.shape == (len(t), len(names))
    speeds = [c for c in run.columns if c.startswith("u_")]
    assert speeds == ["u_" + c[2:] for c in names]
    dq = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    checked = 0
    for k, name in enumerate(names):
        assert np.array_equal(q[:, k], run[name]) and np.array_equal(u[:, k], run[speeds[k]])
        scale = np.max(np.abs(u[:, k]))
        if "transverse" in name and scale > 0:  # (the modes odd across the width stay 0)
            assert np.max(np.abs(dq[:, k] - u[1:-1, k])) < 1e-4 * scale, name
            checked += 1
    assert checked >= 3


def test_rhs_equals_cli(cli_json):
    m = kanegen.load("seed_free_fast")
    q = [0.1 * (k + 1) * 0.01 for k in range(m.dof)]
    u = [0.02 * (-1) ** k for k in range(m.dof)]
    expected = cli_json("rhs", "seed_free_fast", "--t", "0.3", "--q", ",".join(map(repr, q)),
                        "--u", ",".join(map(repr, u)))["udot"]
    got = m.rhs(0.3, q, u)
    assert got.shape == (m.dof,)
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=0)


@pytest.mark.parametrize("name,omega", [("seed_free_fast", None), ("seed_spinup_omega10", 5.0)])
def test_frequencies_equal_cli(name, omega, cli_json):
    args = ["frequencies", name, "--json"] + (["--omega", omega] if omega is not None else [])
    assert kanegen.load(name).frequencies(omega) == cli_json(*args)


def test_linearize_equals_cli_and_numpy_eigenvalues(cli_json):
    m = kanegen.load("seed_free_slow")
    p = m.linearize(outputs=["theta", "tip"])
    expected = cli_json("linearize", "seed_free_slow", "--outputs", "theta,tip", "--json")
    for k in ("a", "b", "c", "d"):
        assert isinstance(p[k], np.ndarray)
        np.testing.assert_array_equal(p[k], np.array(expected[k], dtype=float))
    assert p["inputs"] == ["torque"] and p["outputs"] == ["theta", "tip"]
    assert p["a"].shape == (len(p["states"]),) * 2
    assert p["b"].shape == (len(p["states"]), 1)
    # The poles the plant reports are the eigenvalues of A by NumPy's own solver.
    ev = np.linalg.eigvals(p["a"])
    poles = np.array([complex(re, im) for re, im in p["poles"]])
    scale = np.max(np.abs(ev))
    for z in poles:
        assert np.min(np.abs(ev - z)) < 1e-8 * scale


def test_sweep_equals_cli(cli, csv_reader, tmp_path):
    out = tmp_path / "s.csv"
    cli("sweep", "seed_spinup_omega10", "seed_spinup_omega15_zero", "--vary",
        "hub.steady_rate=5:15:3", "--t-end", "2", "--threads", "2", "--out", out)
    header, cols = csv_reader(out)
    got = kanegen.sweep(["seed_spinup_omega10", "seed_spinup_omega15_zero"],
                        vary={"hub.steady_rate": (5.0, 15.0, 3)}, t_end=2.0, threads=2)
    assert list(got) == header
    assert list(got["model"]) == cols["model"]
    for name in header[1:]:
        if name == "wall_s":
            assert np.all(got[name] > 0)
            continue
        a = np.asarray(cols[name], dtype=float)
        b = np.asarray(got[name], dtype=float)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        np.testing.assert_allclose(b[~np.isnan(b)], a[~np.isnan(a)], rtol=1e-12, err_msg=name)
    assert got["diverged"].dtype == bool and got["steps"].dtype == np.int64
