#!/usr/bin/env python3
"""3D replay of a maneuver: an entry of a database (--db DB --key K or --index I) or a
`tumblegrasp simulate` run directory (--run DIR --db DB, the run's database for the models).

Draws the chaser's bus, the arm's links and the gripper from the URDF's collision shapes, the
camera's field of view on E (a pyramid of --fov-deg, a display assumption: the project models no
camera aperture), the tumbling Target with its grasp frame G (axes x red, y green, z blue), the
planned path of E (dashed) and of G (dotted), E's origin as a magenta dot, and the time and phase;
writes an MP4 through ffmpeg, or a GIF when ffmpeg is absent (or for an --out ending in .gif),
plus with --strip a PNG of key frames (the phase boundaries). matplotlib's 3D axes, fixed view.

--frames-dir DIR also writes every frame as DIR/frame_NNNN.png and DIR/frames.json: per frame the
time, the phase, E's position (m, in I) and the view's projection (4x4 `proj`, data -> axes
coordinates, and the 3x3 `display` affine, axes -> pixels from the bottom left) for checks.
Needs the tumblegrasp Python module (PYTHONPATH=<build>/python). Exit 2 with a message on bad input.
"""
import argparse
import json
import os
import shutil
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import replay_scene as rs  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--db", required=True, help="database file (for --run: the run's database)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--key", help="tumble state wx,wy,wz (rad/s): the entry the lookup selects")
    src.add_argument("--index", type=int, help="grid index of the entry")
    src.add_argument("--run", help="a `tumblegrasp simulate --out` directory (record.csv)")
    p.add_argument("--out", required=True, help="output video (.mp4, or .gif)")
    p.add_argument("--strip", help="PNG of key frames (phase boundaries)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the video (default 10)")
    p.add_argument("--speed", type=float, default=2.0, help="maneuver seconds per video second (default 2)")
    p.add_argument("--frames", type=int, help="number of frames, evenly spread over the maneuver (overrides --fps)")
    p.add_argument("--size", default="960x720", help="frame size WxH in pixels (default 960x720)")
    p.add_argument("--fov-deg", type=float, default=40.0, help="drawn camera field of view, full angle (deg)")
    p.add_argument("--view", default="12,-120", help="camera elevation,azimuth of the 3D view (deg, default 12,-120)")
    p.add_argument("--frames-dir", help="also write every frame as PNG with frames.json (see above)")
    a = p.parse_args(argv)
    try:
        a.width, a.height = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        p.error(f"--size: expected WxH in pixels, got '{a.size}'")
    if not (a.fps > 0 and a.speed > 0 and a.width >= 64 and a.height >= 64 and 0 < a.fov_deg < 170):
        p.error("--fps, --speed must be > 0, --size at least 64x64, --fov-deg in (0, 170)")
    try:
        a.elev, a.azim = (float(v) for v in a.view.split(","))
    except ValueError:
        p.error(f"--view: expected ELEV,AZIM in degrees, got '{a.view}'")
    if a.frames is not None and a.frames < 2:
        p.error("--frames: expected at least 2")
    return a


def fail(message):
    print(f"replay.py: {message}", file=sys.stderr)
    raise SystemExit(2)


def load_motion(tg, a):
    db = tg.Database(a.db)
    sc = db.scenario
    if a.run:
        if not os.path.isfile(os.path.join(a.run, "record.csv")):
            fail(f"{a.run}: no record.csv (not a `tumblegrasp simulate --out` directory)")
        t_rec = rs.read_record(os.path.join(a.run, "record.csv"))["t"]
        t0, t1 = float(t_rec[0]), float(t_rec[-1])
        return sc, lambda times: rs.run_motion(sc, a.run, times), t0, t1
    if a.key is not None:
        try:
            key = [float(v) for v in a.key.split(",")]
        except ValueError:
            fail(f"--key: expected wx,wy,wz in rad/s, got '{a.key}'")
        entry = db.lookup(key)
    else:
        entry = db.entry(a.index)
    if not entry.usable:
        fail(f"entry {entry.grid_index} is {entry.status}: it has no maneuver")
    return sc, lambda times: rs.entry_motion(tg, entry, sc, times), 0.0, entry.duration


class Scene:
    """The figure and its artists, updated in place per frame."""

    def __init__(self, sc, motion, a):
        import matplotlib.pyplot as plt
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        self.plt = plt
        self.fig = plt.figure(figsize=(a.width / 100, a.height / 100), dpi=100)
        self.ax = self.fig.add_axes([0.0, 0.0, 1.0, 0.93], projection="3d")
        self.ax.computed_zorder = False
        shapes = sc.geometry()
        self.polys, self.owner, colours = [], [], []
        for s in shapes:
            for poly in rs.shape_polygons(s):
                self.polys.append(poly)
                self.owner.append(("T", 0) if s["on_target"] else ("B", s["body"]))
                colours.append(rs.shape_colour(s))
        self.mesh = Poly3DCollection([], facecolors=colours, edgecolors=(0.25, 0.25, 0.25, 0.4), linewidths=0.3)
        self.ax.add_collection3d(self.mesh)
        self.half_fov = np.radians(a.fov_deg) / 2
        ax = self.ax
        ax.plot(*motion.ee_path.T, "--", color="#1f77b4", lw=1.2, label="E planned path")
        ax.plot(*motion.grasp_path.T, ":", color="#ff7f0e", lw=1.2, label="G path")
        self.fov = [ax.plot([], [], [], color="#2ca02c", lw=0.8)[0] for _ in range(8)]
        self.axes_g = [ax.plot([], [], [], color=c, lw=2.0)[0] for c in ("r", "g", "b")]
        self.ee_dot = ax.scatter([0], [0], [0], s=30, color=(1, 0, 1), depthshade=False, zorder=10)
        self.text = self.fig.text(0.02, 0.95, "", fontsize=12, family="monospace")
        self.fig.text(0.98, 0.95, motion.title, fontsize=8, ha="right")
        ax.legend(loc="lower left", fontsize=8)
        self.set_limits(motion)
        ax.view_init(elev=a.elev, azim=a.azim)
        ax.set_xlabel("x_I (m)")
        ax.set_ylabel("y_I (m)")
        ax.set_zlabel("z_I (m)")

    def set_limits(self, motion):
        pts = np.vstack([motion.bodies[:, :, :3, 3].reshape(-1, 3), motion.target[:, :3, 3], motion.ee_path])
        lo, hi = pts.min(axis=0) - 0.4, pts.max(axis=0) + 0.4
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        self.ax.set_xlim(centre[0] - half, centre[0] + half)
        self.ax.set_ylim(centre[1] - half, centre[1] + half)
        self.ax.set_zlim(centre[2] - half, centre[2] + half)
        self.ax.set_box_aspect((1, 1, 1))

    def update(self, motion, k):
        verts = []
        for poly, (kind, body) in zip(self.polys, self.owner):
            H = motion.target[k] if kind == "T" else motion.bodies[k, body]
            verts.append(poly @ H[:3, :3].T + H[:3, 3])
        self.mesh.set_verts(verts)
        E = motion.ee[k]
        length = float(np.clip(motion.depth[k], 0.2, 1.5))
        r = length * np.tan(self.half_fov)
        corners = [E[:3, :3] @ np.array([sx * r, sy * r, length]) + E[:3, 3] for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
        for i, c in enumerate(corners):
            self.fov[i].set_data_3d(*np.stack([E[:3, 3], c]).T)
            self.fov[4 + i].set_data_3d(*np.stack([c, corners[(i + 1) % 4]]).T)
        G = motion.grasp[k]
        for i, line in enumerate(self.axes_g):
            line.set_data_3d(*np.stack([G[:3, 3], G[:3, 3] + 0.2 * G[:3, i]]).T)
        self.ee_dot._offsets3d = ([E[0, 3]], [E[1, 3]], [E[2, 3]])
        self.text.set_text(f"t = {motion.t[k]:6.2f} s   {motion.phase[k]}")

    def projection(self):
        """The view's projection after a draw: proj (4x4) and display (3x3), see the module doc."""
        return {"proj": np.asarray(self.ax.get_proj()).tolist(),
                "display": np.asarray(self.ax.transData.get_matrix()).tolist(),
                "height": int(self.fig.canvas.get_width_height()[1])}

    def image(self):
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()


def writer_for(path):
    from matplotlib import animation
    if path.lower().endswith(".gif") or shutil.which("ffmpeg") is None:
        if not path.lower().endswith(".gif"):
            path = os.path.splitext(path)[0] + ".gif"
            print(f"replay.py: ffmpeg not found; writing a GIF: {path}", file=sys.stderr)
        return path, animation.PillowWriter
    return path, animation.FFMpegWriter


def render(tg, a):
    sc, motion_at, t0, t1 = load_motion(tg, a)
    n = a.frames if a.frames else int(round((t1 - t0) * a.fps / a.speed)) + 1
    times = np.linspace(t0, t1, n)
    motion = motion_at(times)
    scene = Scene(sc, motion, a)
    out, writer_class = writer_for(a.out)
    writer = writer_class(fps=a.fps)
    records = []
    if a.frames_dir:
        os.makedirs(a.frames_dir, exist_ok=True)
    with writer.saving(scene.fig, out, dpi=100):
        for k in range(n):
            scene.update(motion, k)
            writer.grab_frame()
            if a.frames_dir:
                scene.fig.savefig(os.path.join(a.frames_dir, f"frame_{k:04d}.png"), dpi=100)
                records.append({"index": k, "t": float(motion.t[k]), "phase": motion.phase[k],
                                "ee_position": motion.ee[k, :3, 3].tolist(), **scene.projection()})
    if a.frames_dir:
        with open(os.path.join(a.frames_dir, "frames.json"), "w") as f:
            json.dump({"frames": records, "width": a.width, "height": a.height}, f)
    print(f"wrote {out} ({n} frames, {a.fps:g} fps)")
    if a.strip:
        write_strip(scene, motion_at, a.strip)
    scene.plt.close(scene.fig)


def write_strip(scene, motion_at, path):
    """Key frames at the phase boundaries (and the end), side by side, into one PNG."""
    import matplotlib.image
    first = motion_at(np.array([0.0]))
    marks = sorted(set(first.markers.values()))
    motion = motion_at(np.array(marks))
    images = []
    for k in range(len(marks)):
        scene.update(motion, k)
        images.append(scene.image())
    matplotlib.image.imsave(path, np.concatenate(images, axis=1))
    print(f"wrote {path} ({len(marks)} key frames at t = {', '.join(f'{t:g}' for t in marks)} s)")


def main(argv=None):
    a = parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        import tumblegrasp as tg
    except ImportError as e:
        fail(f"cannot import the tumblegrasp module ({e}); set PYTHONPATH=<build>/python")
    try:
        render(tg, a)
    except (tg.Error, ValueError) as e:
        print(f"replay.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
