"""The notebook-style example runs from start to end (plot written when matplotlib is
installed)."""

import subprocess
import sys


def test_example_runs(repo, tmp_path):
    png = tmp_path / "spin_up.png"
    p = subprocess.run([sys.executable, str(repo / "python" / "examples" / "spin_up_and_plant.py"),
                        "--plot", str(png)], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "diverged = True" in p.stdout  # the zero-order model at 15 rad/s
    assert "unconstrained modes (Hz)" in p.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib is not installed" in p.stdout
    else:
        assert png.stat().st_size > 10_000
