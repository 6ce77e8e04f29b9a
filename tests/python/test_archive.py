"""Reading the archive: the same values as the C++ reader (test_forecast.py compares them bit for
bit) and the same error messages as the program, naming the file and the line."""
import shutil

import numpy as np
import pytest

import foresight
from conftest import DATA_ROOT, MODEL, TESTDATA, program_error, sequence_file

# tests/testdata/README.md: one broken file per case, and how its message must start (as
# tests/predictor/motion/motion_io_test.cc pins them).
BAD_FILES = [
    ("wrong_count.txt", 2, "expected 99 values, found 98"),
    ("wrong_count.txt.gz", 2, "expected 99 values, found 98"),
    ("too_many_values.txt", 3, "expected 99 values, found 100"),
    ("not_a_number.txt", 2, "value 7: expected a number, found '0.12x4'"),
    ("nan.txt", 3, "value 11: expected a finite number, found 'nan'"),
    ("inf.txt", 1, "value 99: expected a finite number, found '-inf'"),
    ("empty.txt", 0, "empty file"),
    ("empty_line.txt", 2, "expected 99 comma-separated values, found an empty line"),
    ("truncated.txt", 3, "expected 99 values, found "),  # "... (the file ends inside ...)"
    ("truncated_last_number.txt", 2, "the last line has no line end (truncated file?)"),
    ("truncated.txt.gz", 0, "truncated gzip file"),
    ("corrupt.txt.gz", 0, "corrupt gzip data"),
]


@pytest.mark.parametrize("name, line, problem", BAD_FILES)
def test_a_bad_file_names_the_file_and_line(name, line, problem):
    path = TESTDATA / name
    with pytest.raises(foresight.InputError) as e:
        foresight.read_archive(path)
    assert isinstance(e.value, ValueError)
    where = f"{path}:{line}: " if line else f"{path}: "
    assert str(e.value).startswith(where + problem), str(e.value)
    assert (e.value.path, e.value.line) == (str(path), line)
    assert e.value.problem.startswith(problem)


def test_the_message_is_the_programs(tmp_path):
    # The program reads recordings from a dataset root: the broken file as S1/walking_1.
    root = tmp_path / "root"
    (root / "dataset" / "S1").mkdir(parents=True)
    bad = root / "dataset" / "S1" / "walking_1.txt"
    shutil.copy(TESTDATA / "wrong_count.txt", bad)
    expected = program_error("predict", "--model", MODEL, "--data", root, "--subject", "S1",
                             "--action", "walking")
    assert expected == f"{bad}:2: expected 99 values, found 98"
    with pytest.raises(foresight.InputError) as e:
        foresight.read_motion("S1", "walking", 1, data=str(root))
    assert str(e.value) == expected
    with pytest.raises(foresight.InputError) as e:
        foresight.read_archive(bad)
    assert str(e.value) == expected
    with pytest.raises(foresight.InputError) as e:
        foresight.parse_archive_text(bad.read_text(), str(bad))
    assert str(e.value) == expected


def test_good_files():
    values = foresight.read_archive(TESTDATA / "good.txt")
    assert values.shape == (4, foresight.VALUES_PER_FRAME) and values.dtype == np.float64
    assert np.array_equal(foresight.read_archive(TESTDATA / "good.txt.gz"), values)
    text = (TESTDATA / "good.txt").read_text()
    assert np.array_equal(foresight.parse_archive_text(text), values)
    # strtod's doubles: the first value as Python reads it.
    assert values[0, 0] == float(text.split(",")[0])


def test_a_recording_is_its_file_and_downsamples_to_the_even_frames():
    values = foresight.read_motion("S9", "walking", 1, data=str(DATA_ROOT))
    assert np.array_equal(values, foresight.read_archive(sequence_file("S9", "walking", 1)))
    a = foresight.downsample_to_25hz(values)
    assert np.array_equal(a, values[::2]) and a.flags.c_contiguous
    assert foresight.resolve_data_root(str(DATA_ROOT)) == DATA_ROOT
    with pytest.raises(foresight.InputError, match="no_such_subject"):
        foresight.read_motion("no_such_subject", "walking", 1, data=str(DATA_ROOT))
