"""The module's forecasts against the C++ API, bit for bit: forecast_dump.cc (the predictor API
called directly) and `foresight predict --json` (the program), on the same window and seed; the
model's info against `foresight info --model --json`; shapes, views and the GIL."""
import json
import threading
import time

import numpy as np
import pytest

import foresight
from conftest import (DATA_ROOT, FORECAST_DUMP, MODEL, assert_same_bits, load_dump,
                      run_program)

FRAME = 100  # the window's last observed 25 Hz frame


def window(predictor, values_50hz, frame=FRAME):
    a = foresight.downsample_to_25hz(values_50hz)
    H = predictor.num_input_frames
    return a[frame - H + 1:frame + 1]


@pytest.mark.parametrize("sampling, seed", [("coherent", 7), ("independent", 123456789)])
def test_forecast_occupancy_and_samples_are_the_cpp_apis(predictor, walking_file, tmp_path,
                                                         sampling, seed):
    import subprocess
    subprocess.run([FORECAST_DUMP, str(MODEL), str(walking_file), str(FRAME), "64", "6", str(seed),
                    sampling, str(tmp_path)], check=True)
    cpp = load_dump(tmp_path)

    values = foresight.read_archive(walking_file)
    assert_same_bits(values, cpp["archive"], "read_archive")
    past = window(predictor, values)
    f = predictor.forecast(past)
    for name in ("mean", "psi", "noise_var"):
        assert_same_bits(getattr(f, name), cpp[name], name)
    assert_same_bits(f.marginal_variance(), cpp["marginal_variance"], "marginal_variance")
    assert_same_bits(f.covariances(), cpp["covariances"], "covariances")
    assert_same_bits(f.covariance(5), cpp["covariances"][5], "covariance(5)")

    for prefix, occ in [
            ("occupancy_", predictor.occupancy(f, past[-1], samples=64, sampling=sampling,
                                               seed=seed)),
            ("linearized_", predictor.occupancy_linearized(f, past[-1]))]:
        for name in ("mean_p_HJ", "sigma_p_HJ", "cov_p_HJ", "radius95"):
            assert_same_bits(getattr(occ, name), cpp[prefix + name], prefix + name)
        assert occ.num_steps == predictor.num_output_frames and occ.dt == pytest.approx(0.04)

    assert_same_bits(predictor.sample_positions(f, 6, sampling=sampling, seed=seed),
                     cpp["sample_positions"], "sample_positions")
    assert_same_bits(predictor.sample_features(f, 6, sampling=sampling, seed=seed),
                     cpp["sample_features"], "sample_features")
    # Another seed draws other samples: the comparison above can fail.
    other = predictor.sample_positions(f, 6, sampling=sampling, seed=seed + 1)
    assert not np.array_equal(other, cpp["sample_positions"])


def test_occupancy_and_samples_are_foresight_predicts(predictor, walking_file):
    out, _ = run_program("predict", "--model", MODEL, "--data", DATA_ROOT, "--subject", "S9",
                         "--action", "walking", "--sub", "1", "--frame", FRAME, "--samples", 4,
                         "--stat-samples", 50, "--sampling", "independent", "--seed", 5, "--json")
    j = json.loads(out)
    kept = list(foresight.KEPT_JOINTS)
    assert j["joints"] == kept
    assert j["joint_names"] == [foresight.JOINT_NAMES[i] for i in kept]

    values = foresight.read_motion("S9", "walking", 1, data=str(DATA_ROOT))
    past = window(predictor, values)
    f = predictor.forecast(past)
    occ = predictor.occupancy(f, past[-1], samples=50, sampling="independent", seed=5)
    steps = j["steps"]
    assert len(steps) == predictor.num_output_frames == j["num_steps"]
    assert_same_bits(occ.mean_p_HJ[1:, kept], [s["mean"] for s in steps], "mean")
    assert_same_bits(occ.cov_p_HJ[1:, kept], [s["cov"] for s in steps], "cov")
    assert_same_bits(occ.radius95[1:, kept], [s["radius95"] for s in steps], "radius95")
    future = foresight.downsample_to_25hz(values)[FRAME + 1:FRAME + 1 + len(steps)]
    assert_same_bits(foresight.joint_positions(future)[:, kept], [s["truth"] for s in steps],
                     "truth")
    samples = predictor.sample_positions(f, 4, sampling="independent", seed=5)
    assert_same_bits(samples[:, :, kept], j["samples"], "samples")


def test_info_is_foresight_info_model(predictor):
    out, _ = run_program("info", "--model", MODEL, "--json")
    info = predictor.info()
    assert info == json.loads(out)
    assert info["num_groups"] == predictor.num_groups
    assert info["num_input_frames"] == predictor.num_input_frames
    assert info["representation"] == predictor.representation


def test_default_model_is_the_shipped_one():
    assert foresight.default_model_path() == MODEL
    assert foresight.Predictor().path == MODEL


def test_arrays_are_views_or_owned_buffers(predictor, walking_file):
    values = foresight.read_archive(walking_file)
    # The C++ matrix itself, handed over: C-ordered (T, 99), owned through a capsule.
    assert values.flags.c_contiguous and not values.flags.owndata and values.base is not None
    past = window(predictor, values)
    f = predictor.forecast(past)
    assert f.mean.shape == (predictor.num_output_frames, predictor.num_groups)
    assert not f.mean.flags.writeable and not f.mean.flags.owndata
    assert np.shares_memory(f.mean, f.mean[:1])
    occ = predictor.occupancy_linearized(f, past[-1])
    assert occ.mean_p_HJ.shape == (predictor.num_output_frames + 1, foresight.NUM_JOINTS, 3)
    assert occ.cov_p_HJ.shape[-2:] == (3, 3) and occ.radius95.shape == occ.mean_p_HJ.shape[:2]
    # A non-contiguous window (every second 50 Hz row) is converted, with the same result.
    H = predictor.num_input_frames
    strided = values[2 * (FRAME - H + 1):2 * FRAME + 1:2]
    assert not strided.flags.c_contiguous
    assert_same_bits(predictor.forecast(strided).mean, f.mean, "strided window")


def test_bad_arguments_raise_value_errors(predictor, walking_file):
    values = foresight.read_archive(walking_file)
    H = predictor.num_input_frames
    with pytest.raises(ValueError, match=rf"expected an array of shape \({H}, 99\).*got shape "
                                         rf"\({H + 1}, 99\)"):
        predictor.forecast(values[:H + 1])
    f = predictor.forecast(values[:H])
    with pytest.raises(ValueError, match=r"shape \(99,\)"):
        predictor.occupancy(f, values[:2])
    with pytest.raises(foresight.InputError, match="bogus"):
        predictor.occupancy(f, values[H - 1], sampling="bogus")
    with pytest.raises(ValueError):
        predictor.sample_positions(f, 0)
    with pytest.raises(foresight.InputError) as e:
        foresight.Predictor(MODEL.with_name("missing.fsgp"))
    assert "missing.fsgp" in str(e.value)


def test_long_calls_release_the_gil(predictor, walking_file):
    values = foresight.read_archive(walking_file)
    f = predictor.forecast(window(predictor, values))
    worker = threading.Thread(target=lambda: predictor.sample_positions(f, 1000, seed=1))
    ticks = 0
    worker.start()
    while worker.is_alive():
        # Each tick needs the GIL back: a call holding it would allow one or two.
        time.sleep(0.001)
        ticks += 1
    worker.join()
    assert ticks >= 5
