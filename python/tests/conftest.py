"""Shared fixtures: the repository, the `kanegen` CLI binary the Python results are
compared with, and a runner for it.

The CLI is found at $KANEGEN_CLI, else at <repository>/target/release/kanegen (what
`cargo test --workspace --release` or `cargo build --release` leaves). Tests that compare
with it fail (they do not skip) when it is missing: build it first.
"""

import csv
import io
import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def cli():
    path = pathlib.Path(os.environ.get("KANEGEN_CLI", REPO / "target" / "release" / "kanegen"))
    if not path.is_file():
        pytest.fail(
            f"the kanegen CLI is not at {path}: run `cargo build --release` in {REPO} "
            "(or set KANEGEN_CLI) — the Python results are checked against it"
        )

    def run(*args, check=True):
        p = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"kanegen {' '.join(map(str, args))} failed:\n{p.stderr}")
        return p

    return run


def read_csv(path):
    """A CSV file as (header, {column: [float]}); empty cells are NaN, text stays text."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {}
    for i, h in enumerate(header):
        values = []
        for r in body:
            cell = r[i]
            try:
                values.append(float(cell) if cell != "" else float("nan"))
            except ValueError:
                values.append(cell)
        cols[h] = values
    return header, cols


@pytest.fixture(scope="session")
def csv_reader():
    return read_csv


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args).stdout)

    return run
