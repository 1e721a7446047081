"""Helpers shared by the retarget tests: per-limb world directions, angle
statistics and foot sliding, all computed with NumPy from world positions
(independent of the retargeting code)."""
from __future__ import annotations

import numpy as np

import motionpatch
from motionpatch import _core
from motionpatch import retargeting as rt

MB_05_20 = "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh"
DAZ_05_20 = "cmu_daz_creativeinquiry/05_20-daz.bvh"
MB_01_01 = "cmu_motionbuilder_fairmotion/01_01.bvh"
ICLONE_01_01 = "cmu_iclone_dragonforged/001_01.bvh"
BANDAI_WALK = "bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh"

# (label, role of the bone's joint, role of the joint it points to)
LIMBS = [
    ("left thigh", "left_thigh", "left_shin"), ("right thigh", "right_thigh", "right_shin"),
    ("left shin", "left_shin", "left_foot"), ("right shin", "right_shin", "right_foot"),
    ("left upper arm", "left_upper_arm", "left_forearm"), ("right upper arm", "right_upper_arm", "right_forearm"),
    ("left forearm", "left_forearm", "left_hand"), ("right forearm", "right_forearm", "right_hand"),
    ("spine", "pelvis", "head"),
]


def load(mocap_dir, rel, **kw):
    path = str(mocap_dir / rel)
    return motionpatch.load_bvh(path, position_mode=motionpatch.mocap.guess_units(path)["position_mode"], **kw)


def limb_directions(db, roles) -> dict:
    pos = db.world_positions(z_up=False)
    names = db.joint_names
    out = {}
    for label, a, b in LIMBS:
        d = pos[:, names.index(roles[b])] - pos[:, names.index(roles[a])]
        out[label] = d / np.linalg.norm(d, axis=1, keepdims=True)
    return out


def angles_deg(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(axis=1), -1.0, 1.0)))


def oracle_table(db_a, db_b):
    """Per limb: (files median, p95, A->B median, p95, B->A median, p95) in degrees.
    A->B: A retargeted onto B's skeleton, compared with B; B->A likewise."""
    ra, _ = rt.find_roles(db_a.skeleton)
    rb, _ = rt.find_roles(db_b.skeleton)
    a_on_b = rt.retarget(db_a, rt.target_from_database(db_b))
    b_on_a = rt.retarget(db_b, rt.target_from_database(db_a))
    da, db_, dab, dba = (limb_directions(db_a, ra), limb_directions(db_b, rb),
                         limb_directions(a_on_b, rb), limb_directions(b_on_a, ra))
    n = min(db_a.frame_count, db_b.frame_count)
    table = {}
    for label, _, _ in LIMBS:
        files = angles_deg(da[label][:n], db_[label][:n])
        ab = angles_deg(dab[label][:n], db_[label][:n])
        ba = angles_deg(dba[label][:n], da[label][:n])
        table[label] = tuple(float(x) for x in (np.median(files), np.percentile(files, 95), np.median(ab),
                                                 np.percentile(ab, 95), np.median(ba), np.percentile(ba, 95)))
    return table


def format_table(title, table) -> str:
    lines = [title, f"{'limb':16s} {'files med':>9s} {'p95':>6s} | {'A->B med':>8s} {'p95':>6s} | "
                    f"{'B->A med':>8s} {'p95':>6s}"]
    for label, row in table.items():
        lines.append(f"{label:16s} {row[0]:9.2f} {row[1]:6.2f} | {row[2]:8.2f} {row[3]:6.2f} | {row[4]:8.2f} {row[5]:6.2f}")
    return "\n".join(lines)


def source_contacts(db, roles):
    """Contacts of the source's ankles per frame (the definition the foot IK
    uses), the floor detected per take: {"left": bool array, "right": ...}."""
    pos = db.world_positions(z_up=False)
    names = db.joint_names
    leg = _core.leg_length(db.skeleton, roles)
    feet = [names.index(roles[k]) for k in ("left_foot", "right_foot", "left_toe", "right_toe") if roles.get(k)]
    out = {}
    for side in ("left", "right"):
        flags = np.zeros(db.frame_count, bool)
        for _, first, count in db.takes:
            p = pos[first:first + count]
            floor = _core.detect_floor(p, feet, db.fps, leg)
            flags[first:first + count] = _core.foot_contacts(p, names.index(roles[f"{side}_foot"]), floor, db.fps, leg)
        out[side] = flags
    return out


def ankle_sliding(db, roles, contacts, with_count: bool = False):
    """Mean horizontal ankle speed over the contact frames [units per second]
    (central differences inside each take; a take's first and last frames
    have none and are left out). with_count: (mean, contact frames used)."""
    pos = db.world_positions(z_up=False)
    names = db.joint_names
    speeds = []
    for side in ("left", "right"):
        a = pos[:, names.index(roles[f"{side}_foot"])]
        d = a[2:] - a[:-2]
        v = np.full(len(a), np.nan)
        v[1:-1] = np.hypot(d[:, 0], d[:, 2]) * db.fps / 2.0
        for _, first, count in db.takes:  # no differences across take boundaries
            v[first] = v[first + count - 1] = np.nan
        sel = v[contacts[side]]
        speeds.append(sel[np.isfinite(sel)])
    speeds = np.concatenate(speeds)
    mean = float(speeds.mean())
    return (mean, int(len(speeds))) if with_count else mean


#: A Mixamo-style rig as an FBX import leaves it (bones in cm, Y up): the add-on's
#: mixamo_rig (addon_retarget_fixtures) and the USD character files build it.
MIXAMO = [  # name, parent, head (cm, Y up, facing +Z), tail
    ("Hips", None, (0, 100, 0), (0, 110, 0)),
    ("Spine", "Hips", (0, 110, 0), (0, 122, 1)),
    ("Spine1", "Spine", (0, 122, 1), (0, 134, 1)),
    ("Spine2", "Spine1", (0, 134, 1), (0, 148, 0)),
    ("Neck", "Spine2", (0, 148, 0), (0, 158, 1)),
    ("Head", "Neck", (0, 158, 1), (0, 175, 2)),
    ("HeadTop_End", "Head", (0, 175, 2), (0, 185, 2)),
]
for side, sx in (("Left", 1), ("Right", -1)):
    MIXAMO += [
        (f"{side}Shoulder", "Spine2", (sx * 3, 144, 0), (sx * 15, 145, -1)),
        (f"{side}Arm", f"{side}Shoulder", (sx * 15, 145, -1), (sx * 44, 145, -2)),
        (f"{side}ForeArm", f"{side}Arm", (sx * 44, 145, -2), (sx * 70, 145, 0)),
        (f"{side}Hand", f"{side}ForeArm", (sx * 70, 145, 0), (sx * 79, 145, 1)),
        (f"{side}HandIndex1", f"{side}Hand", (sx * 79, 145, 2), (sx * 83, 145, 2)),
        (f"{side}UpLeg", "Hips", (sx * 10, 96, 0), (sx * 11, 51, 1)),
        (f"{side}Leg", f"{side}UpLeg", (sx * 11, 51, 1), (sx * 11, 8, -2)),
        (f"{side}Foot", f"{side}Leg", (sx * 11, 8, -2), (sx * 11, 1, 12)),
        (f"{side}ToeBase", f"{side}Foot", (sx * 11, 1, 12), (sx * 11, 1, 20)),
    ]
