"""scripts/replay.py renders short clips of an entry and of a simulate run: the frame count of the
MP4 (ffprobe) and of the GIF, the key-frame strip, and E's magenta dot in chosen frames within a
few pixels of E's position from the CLI's `db export` (or the run's record.csv) projected with the
frame's camera."""
import json
import shutil
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest
from PIL import Image

from conftest import SOURCE_DIR, run_cli

REPLAY = SOURCE_DIR / "scripts" / "replay.py"
SIZE = (480, 360)
TOLERANCE_PX = 3.0


def replay(*args):
    r = subprocess.run([sys.executable, str(REPLAY), *map(str, args), "--size", f"{SIZE[0]}x{SIZE[1]}"],
                       capture_output=True, text=True)
    return r


def project(frame, p):
    """Pixel (column, row from the top) of point p (m, in I) with the frame's recorded camera."""
    v = np.array(frame["proj"]) @ np.append(p, 1.0)
    d = np.array(frame["display"]) @ np.array([v[0] / v[3], v[1] / v[3], 1.0])
    return np.array([d[0], frame["height"] - d[1]])


def magenta_centre(png):
    img = matplotlib.image.imread(png)[:, :, :3]
    mask = (img[:, :, 0] > 0.85) & (img[:, :, 1] < 0.3) & (img[:, :, 2] > 0.85)
    assert mask.sum() >= 4, f"{png}: E's dot is not visible"
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean() + 0.5, rows.mean() + 0.5])


def check_dots(frames_dir, truth, chosen):
    """truth(frame) -> E's position from the C++ side; checks the dot of each chosen frame."""
    frames = json.loads((frames_dir / "frames.json").read_text())["frames"]
    for k in chosen:
        f = frames[k]
        expected = project(f, truth(f))
        got = magenta_centre(frames_dir / f"frame_{k:04d}.png")
        assert np.linalg.norm(got - expected) <= TOLERANCE_PX, (k, f["t"], got, expected)
    return frames


@pytest.fixture(scope="module")
def export_10hz(rest_db, tmp_path_factory):
    out = tmp_path_factory.mktemp("export10") / "e.json"
    run_cli("db", "export", rest_db, "-o", out, "--format", "json", "--rate", "10")
    return json.loads(out.read_text())["entries"][0]["samples"]


def exported_ee(samples, t):
    s = min(samples, key=lambda s: abs(s["t"] - t))
    assert abs(s["t"] - t) < 1e-9, f"no exported sample at t = {t}"
    return np.array(s["ee_pose"]["position"])


@pytest.mark.skipif(shutil.which("ffprobe") is None, reason="ffmpeg is not installed (the GIF case still runs)")
def test_mp4_of_an_entry(rest_db, export_10hz, tmp_path):
    out, frames_dir, strip = tmp_path / "clip.mp4", tmp_path / "frames", tmp_path / "strip.png"
    r = replay("--db", rest_db, "--key", "0,0,0", "--out", out, "--frames", 6, "--fps", 4,
               "--frames-dir", frames_dir, "--strip", strip)
    assert r.returncode == 0, r.stderr
    count = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                            "stream=nb_read_frames", "-of", "csv=p=0", str(out)], capture_output=True, text=True)
    assert int(count.stdout.strip()) == 6
    frames = check_dots(frames_dir, lambda f: exported_ee(export_10hz, f["t"]), chosen=(0, 2, 5))
    assert [f["phase"] for f in frames] == ["approach"] * 4 + ["rigidization"] * 2
    # Four key frames (start, t_f1, t_f2, end) side by side.
    assert matplotlib.image.imread(strip).shape[:2] == (SIZE[1], 4 * SIZE[0])


def test_gif_of_an_entry(rest_db, tmp_path):
    out = tmp_path / "clip.gif"
    r = replay("--db", rest_db, "--index", 0, "--out", out, "--frames", 5, "--fps", 5)
    assert r.returncode == 0, r.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 5 and gif.size == SIZE


def test_replay_of_a_simulate_run(rest_db, tmp_path):
    run_dir = tmp_path / "run"
    run_cli("simulate", "--db", rest_db, "--key", "0,0,0", "--out", run_dir, "--no-noise")
    frames_dir = tmp_path / "frames"
    r = replay("--db", rest_db, "--run", run_dir, "--out", tmp_path / "run.gif", "--frames", 4,
               "--frames-dir", frames_dir)
    assert r.returncode == 0, r.stderr
    rec = np.genfromtxt(run_dir / "record.csv", delimiter=",", names=True)

    def recorded_ee(f):
        k = int(np.argmin(np.abs(rec["t"] - f["t"])))
        assert abs(rec["t"][k] - f["t"]) < 1e-6
        return np.array([rec["ee_x"][k], rec["ee_y"][k], rec["ee_z"][k]])

    frames = check_dots(frames_dir, recorded_ee, chosen=(0, 1, 3))
    assert frames[0]["phase"] == "observation" and frames[-1]["phase"] == "rigidization"


def test_bad_input_exits_2(rest_db, tmp_path):
    r = replay("--db", tmp_path / "none.db", "--key", "0,0,0", "--out", tmp_path / "x.gif")
    assert r.returncode == 2 and "none.db" in r.stderr
    r = replay("--db", rest_db, "--key", "a,b", "--out", tmp_path / "x.gif")
    assert r.returncode == 2 and "--key" in r.stderr
    r = replay("--db", rest_db, "--run", tmp_path, "--out", tmp_path / "x.gif")
    assert r.returncode == 2 and "no record.csv" in r.stderr
