"""The nonlinear order (docs/physics.md §10c) from Python: the Kane 1987 beam at the full and
the nonlinear order against the Exudyn reference committed in benches/exudyn/."""

import numpy as np

import kanegen


def _reference(repo):
    rows = [l for l in (repo / "benches" / "exudyn" / "kane1987_reference.csv").read_text().splitlines()
            if l and not l.startswith("#")]
    assert rows[0] == "t,tip"
    data = np.array([[float(x) for x in r.split(",")] for r in rows[1:]])
    return data[:, 0], data[:, 1]


def test_the_nonlinear_beam_is_closer_to_exudyn_than_the_full_one(repo):
    t_ref, tip_ref = _reference(repo)
    peak = np.max(np.abs(tip_ref))
    gaps = {}
    for name in ["kane1987_beam", "kane1987_beam_nonlinear"]:
        run = kanegen.load(name).simulate(dt_out=0.01)
        t, tip = np.asarray(run["t"]), np.asarray(run["tip"])
        assert np.allclose(t, t_ref, atol=1e-9)
        gaps[name] = np.max(np.abs(tip - tip_ref)) / peak
    # The same numbers as tests/exudyn_reference.rs: 1.19e-2 and 2.9e-4 of the peak.
    assert 0.010 <= gaps["kane1987_beam"] <= 0.014
    assert gaps["kane1987_beam_nonlinear"] <= 2e-3
    assert kanegen.load("kane1987_beam_nonlinear").order == "nonlinear"
