"""Fixtures of the Python module's tests (tests/python/python_tests.cmake runs them).

The ctest sets PYTHONPATH to <build>/python and names the build's programs in the environment:
FORESIGHT_PROGRAM (the foresight executable), FORESIGHT_FORECAST_DUMP (forecast_dump.cc),
FORESIGHT_SOURCE_DIR, and FORESIGHT_DEFAULT_DATA_ROOT (../shared/data/h3.6m beside the
checkout); $H36M_DIR, if set, is the archive instead, as for the C++ tests.
"""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import foresight

SOURCE_DIR = pathlib.Path(os.environ.get("FORESIGHT_SOURCE_DIR",
                                         pathlib.Path(__file__).resolve().parents[2]))
PROGRAM = os.environ.get("FORESIGHT_PROGRAM", "foresight")
FORECAST_DUMP = os.environ.get("FORESIGHT_FORECAST_DUMP", "python_forecast_dump")
DATA_ROOT = pathlib.Path(os.environ.get("H36M_DIR") or
                         os.environ.get("FORESIGHT_DEFAULT_DATA_ROOT",
                                        SOURCE_DIR.parent / "shared" / "data" / "h3.6m"))
MODEL = SOURCE_DIR / "models" / "p1_6d.fsgp"
TESTDATA = SOURCE_DIR / "tests" / "testdata"


def pytest_configure(config):
    # The ctest's --basetemp is <build>/test_scratch/python; pytest creates only its last part.
    if config.option.basetemp:
        pathlib.Path(config.option.basetemp).parent.mkdir(parents=True, exist_ok=True)


def run_program(*args, expect_rc=0):
    """Runs the foresight program; returns (stdout, stderr), failing on another exit code."""
    p = subprocess.run([PROGRAM, *map(str, args)], capture_output=True, text=True)
    assert p.returncode == expect_rc, (
        f"foresight {' '.join(map(str, args))}: exit code {p.returncode}, expected "
        f"{expect_rc}\n{p.stdout}\n{p.stderr}")
    return p.stdout, p.stderr


def program_error(*args):
    """The message of the program's input error (exit code 2, 'error: MESSAGE' on stderr)."""
    _, err = run_program(*args, expect_rc=2)
    lines = [l for l in err.splitlines() if l.startswith("error: ")]
    assert len(lines) == 1, err
    return lines[0][len("error: "):]


def sequence_file(subject, action, subaction):
    base = DATA_ROOT / "dataset" / subject / f"{action}_{subaction}"
    for suffix in (".txt", ".txt.gz"):
        if base.with_name(base.name + suffix).exists():
            return base.with_name(base.name + suffix)
    pytest.fail(f"{base}.txt[.gz] not found (the archive, $H36M_DIR)")


def assert_same_bits(actual, expected, name=""):
    """Equal shape and the same doubles, bit for bit (not within a tolerance)."""
    actual = np.ascontiguousarray(actual, dtype=np.float64)
    expected = np.ascontiguousarray(expected, dtype=np.float64)
    assert actual.shape == expected.shape, f"{name}: shape {actual.shape} != {expected.shape}"
    if actual.tobytes() != expected.tobytes():
        diff = np.abs(actual - expected)
        worst = np.unravel_index(np.nanargmax(diff), diff.shape)
        pytest.fail(f"{name}: {np.count_nonzero(actual != expected)} of {actual.size} values "
                    f"differ, the worst at {worst}: {actual[worst]!r} != {expected[worst]!r}")


@pytest.fixture(scope="session")
def predictor():
    return foresight.Predictor(MODEL)


@pytest.fixture(scope="session")
def walking_file():
    return sequence_file("S9", "walking", 1)


def load_dump(folder):
    """The arrays forecast_dump.cc wrote, by name."""
    index = json.loads((folder / "index.json").read_text())
    return {name: np.fromfile(folder / f"{name}.f64", dtype="<f8").reshape(shape)
            for name, shape in index.items()}
