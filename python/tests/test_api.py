"""The Python face itself: models and their properties against the model files, files by
path, errors (types, lengths, unknown keys, NaN) with the CLI's messages, the GIL and
Ctrl-C, pandas."""

import os
import signal
import sys
import threading
import time
import warnings

import numpy as np
import pytest

import kanegen

tomllib = pytest.importorskip("tomllib") if sys.version_info >= (3, 11) else None


def test_models_are_the_model_files(repo):
    names = kanegen.models()
    assert names == sorted(names)
    stems = sorted(p.stem for p in (repo / "models").glob("*.toml"))
    assert names == stems


@pytest.mark.parametrize("name", ["seed_free_fast", "seed_spinup_omega10", "kane1987_beam",
                                  "kane1987_beam_nonlinear", "slew_pd", "param_spinup"])
def test_properties_match_the_model_file(repo, name):
    with open(repo / "models" / f"{name}.toml", "rb") as f:
        spec = tomllib.load(f)
    m = kanegen.load(name)
    assert m.name == spec.get("name", name)
    assert m.order == spec["order"]
    assert m.motion == spec["hub"]["motion"]
    modes = spec.get("modes", {})
    count = sum(a * b for a, b in (modes.get(k, [0, 0]) for k in
                                   ("transverse", "stretch_x", "stretch_y")))
    free = spec["hub"]["motion"] == "free"
    assert m.dof == count + free
    assert len(m.coordinates) == m.dof
    assert (m.coordinates[0] == "theta") == free
    assert m.parameters == spec.get("parameters", {}).get("runtime", [])
    assert not m.interpreted


def test_file_by_path_compiled_and_interpreted(repo, tmp_path):
    src = (repo / "models" / "seed_free_fast.toml").read_text()
    same = tmp_path / "same.toml"
    same.write_text(src)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the compiled model: no warning
        compiled = kanegen.load(str(same))
    assert not compiled.interpreted
    edited = tmp_path / "edited.toml"
    edited.write_text(src + "\n# an edit: no longer the compiled model's text\n")
    with pytest.warns(UserWarning, match="not compiled in.*KANEGEN_MODELS_DIR"):
        interp = kanegen.load(str(edited))
    assert interp.interpreted and interp.name == compiled.name
    a = compiled.simulate(t_end=1.0, dt_out=0.1)
    b = interp.simulate(t_end=1.0, dt_out=0.1)
    for col in a.csv_columns:
        scale = max(np.max(np.abs(a[col])), 1e-300)
        assert np.max(np.abs(a[col] - b[col])) <= 1e-9 * scale, col


def test_model_error_is_located(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('order = "first"\n[hub]\nmotion = "free"\ninertia = 10.0\n'
                   "[plate]\nlength = 1.0\nwidth = 0.5\nthickness = -0.002\n"
                   "youngs_modulus = 7e10\npoisson_ratio = 0.3\nareal_density = 7.5\n"
                   "[modes]\ntransverse = [2, 1]\n")
    with pytest.raises(kanegen.ModelError) as e:
        kanegen.load(str(bad))
    err = e.value
    assert isinstance(err, ValueError)
    assert err.file.endswith("bad.toml")
    assert err.key == "plate.thickness"
    assert err.line == 8 and err.column >= 1
    assert "thickness" in str(err)
    with pytest.raises(OSError, match="cannot read model file"):
        kanegen.load(str(tmp_path / "missing.toml"))


def test_unknown_model_did_you_mean():
    with pytest.raises(ValueError, match="did you mean `seed_free_slow`"):
        kanegen.load("seed_fre_slow")


@pytest.mark.parametrize("kwargs,message", [
    (dict(t_end=-1.0), "--t-end"),
    (dict(t_end=float("nan")), "--t-end"),
    (dict(method="bogus"), "bogus"),
    (dict(step=1e-3, method="radau5"), "--step is for fixed-step methods"),
    (dict(rtol=1e-6), "--rtol/--atol are for adaptive methods"),
    (dict(dt_out=0.0), "--dt-out"),
    (dict(theta=1.4, method="dopri5"), "--theta"),
    (dict(set={"plate.thickness": 0.003}), "folded into the generated code"),
    (dict(set={"hub.steady_rate": 1.0}), "hub.steady_rate"),
    (dict(set={"initial.omega": float("nan")}), "initial.omega"),
    (dict(set={"no.such_key": 1.0}), "not a key that can be set per run"),
])
def test_bad_simulate_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        kanegen.load("seed_free_fast").simulate(**kwargs)


def test_bad_types():
    m = kanegen.load("seed_free_fast")
    with pytest.raises(TypeError):
        m.simulate(t_end="long")
    with pytest.raises(TypeError, match="keys are dotted"):
        m.simulate(set={1: 2.0})
    with pytest.raises(TypeError, match="expected a number"):
        m.simulate(set={"initial.omega": object()})
    with pytest.raises(TypeError):
        kanegen.load(42)


def test_bad_rhs():
    m = kanegen.load("seed_free_fast")
    with pytest.raises(ValueError, match="--q has 2 value"):
        m.rhs(0.0, [0.0, 0.0], [0.0] * m.dof)
    with pytest.raises(ValueError, match="non-finite"):
        m.rhs(0.0, [float("nan")] + [0.0] * (m.dof - 1), [0.0] * m.dof)
    with pytest.raises(ValueError, match="must be finite"):
        m.rhs(float("inf"), [0.0] * m.dof, [0.0] * m.dof)
    with pytest.raises(ValueError, match="non-finite|not finite|too large"):
        m.rhs(0.0, [1e308] * m.dof, [1e308] * m.dof)


def test_bad_parameters():
    m = kanegen.load("param_spinup")
    with pytest.raises(ValueError, match="run-time input"):
        m.with_parameters({"hub.steady_rate": 3.0})
    with pytest.raises(ValueError, match="not a run-time parameter"):
        m.with_parameters(nonsense=1.0)
    with pytest.raises(ValueError, match="plate.thickness"):
        m.with_parameters(thickness=-1.0)
    with pytest.raises(ValueError, match="no run-time parameters"):
        kanegen.load("seed_free_fast").with_parameters(thickness=0.003)
    p = m.with_parameters(thickness=0.003)
    assert p.parameter_values == {"plate.thickness": "0.003"}
    assert "plate.thickness=0.003" in repr(p)


def test_bad_sweep():
    with pytest.raises(ValueError, match="N ≥ 2"):
        kanegen.sweep("seed_spinup_omega10", vary={"hub.steady_rate": (5.0, 6.0, 1)})
    with pytest.raises(ValueError, match="10 000|10000|--force"):
        kanegen.sweep("seed_spinup_omega10", vary={"hub.steady_rate": (5.0, 6.0, 20000)})
    with pytest.raises(TypeError, match="FROM:TO:N"):
        kanegen.sweep("seed_spinup_omega10", vary={"hub.steady_rate": 5.0})
    with pytest.raises(ValueError, match="both give"):
        kanegen.sweep("seed_spinup_omega10", vary={"hub.steady_rate": "5:6:2"},
                      set={"hub.steady_rate": 3.0})


def test_run_mapping():
    run = kanegen.load("seed_free_fast").simulate(t_end=0.2, dt_out=0.1)
    assert len(run) == 3
    assert "tip" in run and "q" in run and "u" in run and "nope" not in run
    assert list(run["t"]) == [0.0, 0.1, 0.2]
    with pytest.raises(KeyError, match="no column `nope`"):
        run["nope"]
    with pytest.raises(ValueError):
        run["tip"][0] = 1.0  # read-only
    assert run.columns[: len(run.csv_columns)] == run.csv_columns
    assert all(c.startswith("u_") for c in run.columns[len(run.csv_columns):])
    assert "outcome: completed" in run.outcome and not run.diverged
    assert run.stats["rows"] == 3 and run.stats["steps"] == 200


def test_divergence_is_a_result():
    run = kanegen.load("seed_spinup_omega15_zero").simulate(t_end=20.0, dt_out=0.01)
    assert run.diverged and run.t_diverged is not None and 0 < run.t_diverged < 20
    assert "DIVERGED" in run.outcome
    assert run["t"][-1] <= run.t_diverged + 1e-9


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    run = kanegen.load("seed_free_fast").simulate(t_end=0.2, dt_out=0.1)
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == run.columns
    assert np.array_equal(df["tip"].to_numpy(), run["tip"])


def test_gil_is_released_while_integrating():
    # While another thread integrates, this one keeps running Python code.
    m = kanegen.load("seed_spinup_omega10")
    done = threading.Event()
    result = {}

    def work():
        result["run"] = m.simulate(t_end=20.0)  # every step, 200 001 rows: ~1 s
        done.set()

    th = threading.Thread(target=work)
    th.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
    th.join()
    assert result["run"].stats["steps"] == 200000
    assert ticks > 10000, f"only {ticks} iterations ran beside the integration"


def test_ctrl_c_raises_keyboard_interrupt_promptly():
    m = kanegen.load("stab_long_horizon")
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        m.simulate(t_end=1e6)  # hours of work
    elapsed = time.monotonic() - start
    assert elapsed < 5.0, f"KeyboardInterrupt after {elapsed:.1f} s"


def test_ctrl_c_stops_a_sweep_promptly():
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        kanegen.sweep("stab_long_horizon", vary={"initial.omega": (0.01, 0.03, 50)},
                      t_end=1e5, threads=2)
    elapsed = time.monotonic() - start
    assert elapsed < 5.0, f"KeyboardInterrupt after {elapsed:.1f} s"


def test_docstrings_and_help():
    for obj in (kanegen, kanegen.load, kanegen.models, kanegen.sweep, kanegen.Model,
                kanegen.Model.simulate, kanegen.Model.linearize, kanegen.Run):
        assert obj.__doc__ and len(obj.__doc__) > 40, obj
    assert "t_end=None" in kanegen.Model.simulate.__text_signature__
