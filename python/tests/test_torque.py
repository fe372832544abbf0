"""A Python torque callable on a free hub against the model file's built-in PD law."""

import math
import sys

import numpy as np
import pytest

import kanegen

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = None


def pd_gains(repo):
    with open(repo / "models" / "slew_pd.toml", "rb") as f:
        law = tomllib.load(f)["hub"]["torque"]
    assert law["law"] == "pd"
    return law["stiffness"], law["damping"], law["target_angle"]


@pytest.mark.skipif(tomllib is None, reason="tomllib needs Python 3.11")
@pytest.mark.parametrize("with_jacobian", [False, True])
def test_python_pd_equals_built_in_pd(repo, with_jacobian):
    k, c, target = pd_gains(repo)
    m = kanegen.load("slew_pd")
    calls = []

    def torque(t, theta, omega, q, u):
        calls.append(1)
        assert q.shape == u.shape == (m.dof - 1,)
        return -k * (theta - target) - c * omega

    def jacobian(t, theta, omega, q, u):
        return (-k, -c, [0.0] * len(q), [0.0] * len(u))

    opts = dict(t_end=5.0, method="dopri5", rtol=1e-10, atol=1e-12, dt_out=0.01)
    built_in = m.simulate(**opts)
    mine = m.simulate(torque=torque, torque_jacobian=jacobian if with_jacobian else None, **opts)
    assert calls, "the callable was used"
    assert built_in.stats["steps"] > 10
    for col in ("theta", "omega", "tip", "torque"):
        peak = np.max(np.abs(built_in[col]))
        assert peak > 0, col
        assert np.max(np.abs(mine[col] - built_in[col])) <= 1e-8 * peak, col
    # The slew happened: θ went most of the way to the target.
    assert abs(built_in["theta"][-1] - target) < 0.5 * target


def test_torque_replaces_the_file_law():
    # A zero torque instead of slew_pd's PD law: the hub, starting at rest, stays put
    # (up to the panel's reaction, which is zero with the panel undeformed at rest).
    run = kanegen.load("slew_pd").simulate(t_end=1.0, dt_out=0.1, torque=lambda *a: 0.0)
    assert np.all(run["torque"] == 0.0)
    assert np.max(np.abs(run["theta"])) < 1e-12


def test_torque_exception_propagates():
    class Boom(Exception):
        pass

    def torque(t, theta, omega, q, u):
        if t > 0.2:
            raise Boom("controller failed")
        return 0.0

    with pytest.raises(Boom, match="controller failed"):
        kanegen.load("slew_pd").simulate(t_end=2.0, torque=torque)


def test_torque_bad_return_and_bad_callable():
    m = kanegen.load("slew_pd")
    with pytest.raises(TypeError, match="expected a float"):
        m.simulate(t_end=0.1, torque=lambda *a: "strong")
    with pytest.raises(TypeError, match="must be a callable"):
        m.simulate(t_end=0.1, torque=3.0)
    with pytest.raises(ValueError, match="prescribed hub"):
        kanegen.load("seed_spinup_omega10").simulate(t_end=0.1, torque=lambda *a: 0.0)
    with pytest.raises(ValueError, match="d_q"):
        m.simulate(t_end=0.1, torque=lambda *a: 0.0,
                   torque_jacobian=lambda t, th, w, q, u: (0.0, 0.0, [0.0], [0.0]))
