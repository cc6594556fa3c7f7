"""What scripts/replay.py draws, as arrays: the motion of an entry (through the tumblegrasp Python
module's Entry.sample) or of a `tumblegrasp simulate` run directory (record.csv), and the collision
shapes of the chaser and the Target meshed into polygons in their bodies' frames.

Frames and units: every pose is a 4x4 homogeneous matrix H_I(body) (m); quaternions are
[w, x, y, z]; times are maneuver time (s from the start of the approach)."""
import csv
from dataclasses import dataclass, field

import numpy as np


def rotation_wxyz(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) [w, x, y, z]."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=-2)


def homogeneous(position, quaternion_wxyz):
    """4x4 matrices (..., 4, 4) from positions (..., 3) and quaternions (..., 4)."""
    position = np.asarray(position, dtype=float)
    H = np.zeros(position.shape[:-1] + (4, 4))
    H[..., :3, :3] = rotation_wxyz(quaternion_wxyz)
    H[..., :3, 3] = position
    H[..., 3, 3] = 1.0
    return H


def inverse(H):
    """Inverse of rigid transforms (..., 4, 4)."""
    Hi = np.zeros_like(H)
    R = np.swapaxes(H[..., :3, :3], -1, -2)
    Hi[..., :3, :3] = R
    Hi[..., :3, 3] = -np.einsum("...ij,...j->...i", R, H[..., :3, 3])
    Hi[..., 3, 3] = 1.0
    return Hi


@dataclass
class Motion:
    """The maneuver at the frame times: n frames, n_bodies chaser bodies."""
    t: np.ndarray                  # (n,) s
    phase: list                    # n phase names
    bodies: np.ndarray             # (n, n_bodies, 4, 4) chaser body poses
    ee: np.ndarray                 # (n, 4, 4) E
    target: np.ndarray             # (n, 4, 4) T
    grasp: np.ndarray              # (n, 4, 4) G
    depth: np.ndarray              # (n,) T's CoM depth along z_E (m), for the field-of-view drawing
    ee_path: np.ndarray            # (m, 3) E's path over the whole maneuver (planned or recorded)
    grasp_path: np.ndarray         # (m, 3) G's path over the same times
    title: str = ""
    markers: dict = field(default_factory=dict)  # phase boundary name -> time (s)


def entry_motion(tg, entry, scenario, times):
    """The entry's replay (Entry.sample) at `times`, its E and G paths at 20 Hz."""
    s = entry.sample(np.asarray(times, dtype=float))
    bodies = scenario.body_poses(s["q"], s["base_position"], s["base_quaternion_wxyz"])
    dense = entry.sample(np.linspace(0.0, entry.duration, int(entry.duration * 20) + 1))
    ph = entry.phases
    return Motion(t=s["t"], phase=[tg.PHASES[int(p)] for p in s["phase"]], bodies=bodies,
                  ee=homogeneous(s["ee_position"], s["ee_quaternion_wxyz"]),
                  target=homogeneous(s["target_position"], s["target_quaternion_wxyz"]),
                  grasp=homogeneous(s["grasp_position"], s["grasp_quaternion_wxyz"]), depth=s["camera_depth"],
                  ee_path=dense["ee_position"], grasp_path=dense["grasp_position"],
                  title=f"entry {entry.grid_index}: key {np.array2string(entry.key, precision=4)} rad/s, "
                        f"{entry.status}, cost {entry.cost:.4g}",
                  markers={"approach": 0.0, "tracking": ph["t_f1"], "rigidization": ph["t_f2"],
                           "end": entry.duration})


RUN_PHASES = ("observation", "approach", "tracking", "rigidization")


def read_record(path):
    """record.csv of a `tumblegrasp simulate` run as name -> array."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no rows (a refused run?)")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def run_motion(scenario, run_dir, times):
    """A simulate run: E and the true G from record.csv (nearest row at or before each time), the
    base from E and the joints (H_IB = H_IE H_BE(q)^-1), T from G (H_IT = H_IG H_TG^-1)."""
    rec = read_record(f"{run_dir}/record.csv")
    nj = len(scenario.joint_names)
    q_all = np.stack([rec[f"q{j + 1}"] for j in range(nj)], axis=1)
    ee_all = homogeneous(np.stack([rec["ee_x"], rec["ee_y"], rec["ee_z"]], 1),
                         np.stack([rec["ee_qw"], rec["ee_qx"], rec["ee_qy"], rec["ee_qz"]], 1))
    g_all = homogeneous(np.stack([rec["g_x"], rec["g_y"], rec["g_z"]], 1),
                        np.stack([rec["g_qw"], rec["g_qx"], rec["g_qy"], rec["g_qz"]], 1))
    rows = np.clip(np.searchsorted(rec["t"], np.asarray(times) + 1e-9, side="right") - 1, 0, len(rec["t"]) - 1)
    q = q_all[rows]
    n = len(rows)
    in_base = scenario.body_poses(q, np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)))
    place = scenario.end_effector_placement
    H_BE = in_base[:, place["body"]] @ homogeneous(place["position"], place["quaternion_wxyz"])
    H_IB = ee_all[rows] @ inverse(H_BE)
    bodies = np.einsum("nij,nbjk->nbik", H_IB, in_base)
    gp = scenario.grasp_placement
    target = g_all[rows] @ inverse(homogeneous(gp["position"], gp["quaternion_wxyz"]))
    r = np.einsum("nji,nj->ni", ee_all[rows][:, :3, :3], target[:, :3, 3] - ee_all[rows][:, :3, 3])
    boundaries = {RUN_PHASES[int(p)]: float(rec["t"][np.argmax(rec["phase"] == p)])
                  for p in range(4) if np.any(rec["phase"] == p)}
    boundaries["end"] = float(rec["t"][-1])
    return Motion(t=rec["t"][rows], phase=[RUN_PHASES[int(p)] for p in rec["phase"][rows]], bodies=bodies,
                  ee=ee_all[rows], target=target, grasp=g_all[rows], depth=r[:, 2],
                  ee_path=ee_all[:, :3, 3], grasp_path=g_all[:, :3, 3], title=f"closed-loop run {run_dir}",
                  markers=boundaries)


def shape_polygons(shape, segments=16):
    """A collision shape (Scenario.geometry()) as polygons (list of (k, 3) arrays) in its body's frame."""
    size = np.asarray(shape["size"], dtype=float)
    if shape["type"] == "box":
        hx, hy, hz = size / 2
        c = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
        polys = [c[list(f)] for f in faces]
    elif shape["type"] == "cylinder":
        radius, half = size[0], size[1] / 2
        a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
        ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
        bottom = np.column_stack([ring, np.full(segments, -half)])
        top = np.column_stack([ring, np.full(segments, half)])
        polys = [np.array([bottom[i], bottom[(i + 1) % segments], top[(i + 1) % segments], top[i]])
                 for i in range(segments)] + [bottom, top]
    elif shape["type"] == "sphere":
        radius = size[0]
        lat = np.linspace(-np.pi / 2, np.pi / 2, segments // 2 + 1)
        lon = np.linspace(0, 2 * np.pi, segments + 1)
        pt = lambda la, lo: radius * np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
        polys = [np.array([pt(lat[i], lon[j]), pt(lat[i], lon[j + 1]), pt(lat[i + 1], lon[j + 1]),
                           pt(lat[i + 1], lon[j])]) for i in range(len(lat) - 1) for j in range(segments)]
    else:
        raise ValueError(f"shape {shape['name']}: type {shape['type']} cannot be drawn")
    H = homogeneous(shape["position"], shape["quaternion_wxyz"])
    return [p @ H[:3, :3].T + H[:3, 3] for p in polys]


def shape_colour(shape):
    """RGBA: the bus translucent gold, arm grey, gripper orange, the Target translucent blue (its
    panel dark blue, its ring grey), so that the arm stays visible behind the bodies."""
    from matplotlib.colors import to_rgba
    name, link = shape["name"], shape["link"]
    if shape["on_target"]:
        if "panel" in name:
            return to_rgba("#1f3f8f", 0.55)
        return to_rgba("#7a7a7a", 0.95) if "ring" in name else to_rgba("#5b8bd9", 0.3)
    if "gripper" in link:
        return to_rgba("#ff8c1a", 1.0)
    return to_rgba("#c9a227", 0.3) if shape["body"] == 0 and "link" not in link else to_rgba("#9a9a9a", 1.0)
