"""Models of several panels from Python (docs/physics.md §10b): the CLI's columns, a
panel's initial deformation through ``set``, the mirror symmetry of two identical wings, and
``tip_<panel>`` outputs of the linear plant equal to the tip weights."""

import numpy as np
import pytest

import kanegen

from test_against_cli import assert_columns_equal


def test_two_wings_equal_cli_with_per_panel_set(cli, csv_reader, tmp_path):
    out = tmp_path / "w.csv"
    sets = {
        "panel.left.initial.transverse": [0.01, 0, 0, 0, 0, 0],
        "panel.right.initial.transverse_rate": [0, 0, 0.02, 0, 0, 0],
    }
    args = ["simulate", "two_wings", "--t-end", "2", "--dt-out", "0.02", "--out", out]
    for k, v in sets.items():
        args += ["--set", f"{k}=[{','.join(str(x) for x in v)}]"]
    cli(*args)
    header, cols = csv_reader(out)
    run = kanegen.load("two_wings").simulate(t_end=2.0, dt_out=0.02, set=sets)
    assert {"tip_left", "tip_right"} <= set(run.columns)
    assert_columns_equal(header, cols, run)
    # `tip` stays the first panel's (the generated sum and the weights' sum round apart).
    assert np.allclose(run["tip"], run["tip_left"], rtol=1e-13, atol=1e-17)


def test_mirrored_wings_leave_the_hub_at_rest():
    m = kanegen.load("two_wings")
    shape = [0.02, 0, 0.004, 0, 0, 0]
    mirrored = {
        "panel.left.initial.transverse": shape,
        "panel.right.initial.transverse": [-x for x in shape],
        "hub.torque.magnitude": 0.0,
    }
    run = m.simulate(t_end=3.0, dt_out=0.05, set=mirrored)
    assert np.max(np.abs(run["theta"])) <= 1e-14
    assert np.max(np.abs(run["tip_left"] + run["tip_right"])) <= 1e-14
    same = dict(mirrored, **{"panel.right.initial.transverse": shape})
    assert np.max(np.abs(m.simulate(t_end=3.0, dt_out=0.05, set=same)["theta"])) > 1e-3


def test_panel_tip_outputs_of_the_plant_are_the_tip_weights():
    m = kanegen.load("wing_and_boom")
    plant = m.linearize(outputs=["tip_wing", "tip_boom", "tip"])
    c = plant["c"]
    # tip_wing is `tip` (the first panel's); the two panels' rows touch disjoint coordinates.
    assert np.allclose(c[0], c[2], rtol=1e-13, atol=1e-15)
    assert not np.any((c[0] != 0) & (c[1] != 0))
    # Each row is u3 at (a, b/2) per unit coordinate: a state with one unit coordinate
    # gives that row's entry as the simulated tip column would.
    coords = m.coordinates
    k = coords.index("q_boom_transverse_1_1")
    assert abs(c[1][k] - 2.0) <= 1e-12  # C_1(1) F_1(1/2) = 2 · 1 (docs/physics.md §3)


def test_sweep_of_two_wings_has_each_panels_tip(cli, csv_reader, tmp_path):
    out = tmp_path / "s.csv"
    cli("sweep", "two_wings", "--vary", "hub.torque.magnitude=10:20:2", "--t-end", "2",
        "--threads", "2", "--out", out)
    header, cols = csv_reader(out)
    got = kanegen.sweep("two_wings", vary={"hub.torque.magnitude": (10.0, 20.0, 2)},
                        t_end=2.0, threads=2)
    assert list(got) == header
    assert header[-4:] == ["max_tip_left", "residual_tip_left", "max_tip_right",
                           "residual_tip_right"]
    for name in header[-4:]:
        np.testing.assert_allclose(got[name], np.asarray(cols[name], dtype=float),
                                   rtol=1e-12, err_msg=name)
    # The first panel's are the compatibility columns; the mirrored wing bends alike.
    np.testing.assert_array_equal(got["max_tip"], got["max_tip_left"])
    np.testing.assert_allclose(got["max_tip_right"], got["max_tip_left"], rtol=1e-9)


def test_panel_parameters_equal_cli_set(cli, csv_reader, tmp_path):
    # `panel.<name>.<key>` run-time parameters (param_wings): the dict, the `__` keyword
    # and the CLI's --set give one run; the last part alone is ambiguous between the wings.
    m = kanegen.load("param_wings")
    assert {"panel.left.thickness", "panel.right.thickness", "panel.right.length"} <= set(
        m.parameters)
    out = tmp_path / "p.csv"
    cli("simulate", "param_wings", "--set", "panel.right.thickness=0.012",
        "--set", "panel.right.length=5.5", "--t-end", "2", "--dt-out", "0.05", "--out", out)
    header, cols = csv_reader(out)
    for model in (m.with_parameters({"panel.right.thickness": 0.012,
                                     "panel.right.length": 5.5}),
                  m.with_parameters(panel__right__thickness=0.012, length=5.5)):
        assert float(model.parameter_values["panel.right.length"]) == 5.5
        assert_columns_equal(header, cols, model.simulate(t_end=2.0, dt_out=0.05))
    # The wings differ now: their tips part (they are mirror images at the file's values).
    run = m.with_parameters(panel__right__thickness=0.012).simulate(t_end=2.0, dt_out=0.05)
    left, right = np.max(np.abs(run["tip_left"])), np.max(np.abs(run["tip_right"]))
    assert abs(left - right) > 1e-3 * left
    with pytest.raises(ValueError, match="last part of"):
        m.with_parameters(thickness=0.012)
