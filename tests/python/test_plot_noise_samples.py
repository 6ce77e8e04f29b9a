"""scripts/plot_noise_samples.py (README, "The noise model"): draws its figure from the module and
fails clearly on a joint that does not exist."""
import subprocess
import sys

from conftest import SOURCE_DIR

SCRIPT = SOURCE_DIR / "scripts" / "plot_noise_samples.py"


def test_draws_the_figure(tmp_path):
    out = tmp_path / "noise.png"
    r = subprocess.run([sys.executable, str(SCRIPT), str(out), "--samples", "3", "--frame", "200"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"wrote {out}" in r.stdout
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["noise.png"]


def test_an_unknown_joint_is_an_error(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "x.png"), "--joint", "Tail"],
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "error: --joint Tail is not one of Hips," in r.stderr
    assert not (tmp_path / "x.png").exists()
