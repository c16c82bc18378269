"""A planar biped's MJCF as drawn in its reviews: the capsules of its links placed by MuJoCo's kinematics, and
each link's pose with a URDF of the capsules for Foxglove's 3D panel (the MCAP /tf and /robot_description)."""
from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from walkover.theory.biped import load

STANCE, SWING, BODY = [70, 140, 255], [255, 150, 40], [200, 200, 200]


@functools.cache
def capsules(name: str):
    """The robot's MJCF, its capsule geoms and a colour for each (stance side blue, swing side orange)."""
    m = mujoco.MjModel.from_xml_path(load(name).xml)
    ids = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in ids]
    colors = [STANCE if n.startswith(("stance", "leg1")) else SWING if n.startswith(("swing", "leg2")) else BODY
              for n in names]
    return m, ids, colors


def _placed(m, d, root, q) -> None:
    d.qpos[:] = np.r_[root[0], root[1], q]
    mujoco.mj_kinematics(m, d)


def kinematics(name: str, roots, qs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each sample, the stance foot at `roots` (x, z) and the hinges at `qs`: every capsule's two ends
    (samples, capsules, 2, 2), the hip and the swing foot (samples, 2), all (x, z), by MuJoCo's kinematics."""
    m, ids, _ = capsules(name)
    d = mujoco.MjData(m)
    hip, foot = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, k) for k in ("hip", "foot2"))
    half = np.array([-1.0, 1.0])[:, None]
    segs, hips, feet = [], [], []
    for root, q in zip(np.atleast_2d(roots), np.atleast_2d(qs)):
        _placed(m, d, root, q)
        segs.append([(d.geom_xpos[g][None, :] + half * m.geom_size[g][1] * d.geom_xmat[g].reshape(3, 3)[:, 2])[:, [0, 2]]
                     for g in ids])
        hips.append(d.site_xpos[hip][[0, 2]].copy())
        feet.append(d.site_xpos[foot][[0, 2]].copy())
    return np.array(segs), np.array(hips), np.array(feet)


def link_segments(name: str, root, q) -> np.ndarray:
    """Each capsule's two ends (x, z) with the stance foot at `root` (x, z) and the hinges at q: (capsules, 2, 2)."""
    return kinematics(name, [root], [q])[0][0]


def _rpy(quat) -> tuple[float, float, float]:
    """URDF's roll, pitch, yaw (fixed axes x, y, z) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)), math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class CapsuleFrames:
    """The link bodies that carry capsules: their world poses at a sample, and a URDF with one link each."""

    def __init__(self, name: str):
        self.m, self.ids, self.colors = capsules(name)
        self.d = mujoco.MjData(self.m)
        self.bodies = sorted({int(self.m.geom_bodyid[g]) for g in self.ids})
        self.names = [mujoco.mj_id2name(self.m, mujoco.mjtObj.mjOBJ_BODY, b) for b in self.bodies]
        self.name = name

    def poses(self, root, q):
        """(link name, position (x, y, z), quaternion (w, x, y, z)) of each link in the world."""
        _placed(self.m, self.d, root, q)
        return [(n, self.d.xpos[b].copy(), self.d.xquat[b].copy()) for n, b in zip(self.names, self.bodies)]

    def urdf(self) -> str:
        """Each link a cylinder per capsule in its body frame, hung from the world by a floating joint (/tf poses it)."""
        m = self.m
        links, joints = ['<link name="world"/>'], []
        for n, b in zip(self.names, self.bodies):
            vis = []
            for g, rgba in zip(self.ids, self.colors):
                if int(m.geom_bodyid[g]) != b:
                    continue
                r, half = m.geom_size[g][0], m.geom_size[g][1]
                xyz = " ".join(f"{v:.6g}" for v in m.geom_pos[g])
                rpy = " ".join(f"{v:.6g}" for v in _rpy(m.geom_quat[g]))
                color = " ".join(f"{c / 255:.3g}" for c in rgba)
                vis.append(f'<visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry><cylinder radius="{r:.4g}" '
                           f'length="{2 * half:.6g}"/></geometry><material name="{n}_m"><color rgba="{color} 1"/>'
                           '</material></visual>')
            links.append(f'<link name="{n}">{"".join(vis)}</link>')
            joints.append(f'<joint name="{n}_pose" type="floating"><parent link="world"/><child link="{n}"/></joint>')
        return f'<?xml version="1.0"?><robot name="{self.name}">{"".join(links)}{"".join(joints)}</robot>'


@functools.cache
def capsule_frames(name: str) -> CapsuleFrames:
    return CapsuleFrames(name)


__all__ = ["capsules", "kinematics", "link_segments", "CapsuleFrames", "capsule_frames"]
