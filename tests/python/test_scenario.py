"""Scenarios: the program's error messages for bad files, and a short run whose summary equals
its summary.json and the summary of `foresight run` with the same seed (apart from wall-clock
fields), with the same log."""
import importlib.util
import json

import pytest

import foresight
from conftest import DATA_ROOT, SOURCE_DIR, TESTDATA, program_error, run_program

SMOKE = SOURCE_DIR / "scenarios" / "smoke.yaml"
SEED = 2  # not the scenario's own (1): the override is used
WALL_CLOCK = {"run_wall_time", "rtf"}  # and prediction.latency_ms, predictions.csv's


def without_wall_clock(summary):
    s = {k: v for k, v in summary.items() if k not in WALL_CLOCK}
    s["prediction"] = {k: v for k, v in s["prediction"].items() if k != "latency_ms"}
    return s


def without_wall_clock_columns(path):
    """A file's lines; a CSV's without its latency_ms column (predictions.csv)."""
    lines = path.read_text().splitlines()
    if path.suffix != ".csv" or "latency_ms" not in lines[0].split(","):
        return lines
    drop = lines[0].split(",").index("latency_ms")
    return [",".join(f for i, f in enumerate(l.split(",")) if i != drop) for l in lines]


def test_an_unknown_key_is_the_programs_error():
    path = TESTDATA / "scenarios" / "unknown_key.yaml"
    expected = program_error("validate", path, "--data", DATA_ROOT)
    with pytest.raises(foresight.InputError) as e:
        foresight.load_scenario(path, data=str(DATA_ROOT))
    assert isinstance(e.value, ValueError)
    assert str(e.value) == expected
    assert str(e.value).startswith(f"{path}:11:3: unknown key 'reaction_tme' in controller")


def test_a_missing_model_fails_validation_not_loading():
    path = TESTDATA / "scenarios" / "missing_model.yaml"
    expected = program_error("validate", path, "--data", DATA_ROOT)
    scenario = foresight.load_scenario(path, data=str(DATA_ROOT))
    with pytest.raises(foresight.InputError) as e:
        scenario.validate()
    assert str(e.value) == expected
    with pytest.raises(foresight.InputError) as e:
        foresight.validate_scenario(path, data=str(DATA_ROOT))
    assert str(e.value) == expected


def test_scenario_fields():
    s = foresight.validate_scenario(SMOKE, data=str(DATA_ROOT))
    assert (s.name, s.seed, s.controller, s.forecaster, s.model, s.video, s.duration) == (
        "smoke", 1, "gp", "gp", "", True, 3.0)
    s.seed, s.controller, s.video = 5, "reactive", False
    assert "seed: 5" in s.to_yaml() and (s.controller, s.video) == ("reactive", False)
    with pytest.raises(foresight.InputError, match="unknown controller 'bogus'"):
        s.controller = "bogus"


def test_a_run_is_foresight_runs(tmp_path):
    plots = importlib.util.find_spec("matplotlib") is not None
    out = tmp_path / "module"
    scenario = foresight.load_scenario(SMOKE, data=str(DATA_ROOT))
    scenario.seed = SEED
    summary = scenario.run(out, no_video=True)
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["video"]["requested"] is False
    assert summary["controller_mode"] == "gp" and summary["prediction"]["num_updates"] > 0
    assert f"seed: {SEED}" in (out / "scenario.yaml").read_text()
    assert (out / "report.html").is_file() and (out / "timeline.png").is_file() == plots
    assert not (out / "video.mp4").exists()

    program = tmp_path / "program"
    run_program("run", SMOKE, "--out", program, "--data", DATA_ROOT, "--seed", SEED,
                "--no-video", "--no-plots", "--quiet")
    expected = json.loads((program / "summary.json").read_text())
    assert without_wall_clock(summary) == without_wall_clock(expected)
    # The same files (timeline.png aside: the program's run had --no-plots), the logs byte for
    # byte but for wall-clock columns; report.html shows the wall-clock fields.
    names = {p.name for p in program.iterdir() if not p.name.startswith(".")}
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} - {"timeline.png"} == names
    for name in sorted(names - {"summary.json", "report.html"}):
        assert without_wall_clock_columns(out / name) == without_wall_clock_columns(
            program / name), name

    # The one-call form, with the overrides of --seed and --controller.
    again = foresight.run_scenario(SMOKE, tmp_path / "again", no_video=True, no_plots=True,
                                   seed=SEED + 1, controller="reactive", data=str(DATA_ROOT))
    assert again["complete"] and again["controller_mode"] == "reactive"
    assert f"seed: {SEED + 1}" in (tmp_path / "again" / "scenario.yaml").read_text()
    assert not (tmp_path / "again" / "timeline.png").exists()
