"""Planar bipeds with point feet and one degree of underactuation, derived once from their MJCF.

The MJCF (mjcf/<robot>.xml) is the one source: its body tree, joint placements, masses, COMs and
inertias are read through MuJoCo, and the Lagrangian model (D, C qd, gradP, the foot's Jacobian,
the plastic impact and the leg swap) is derived from them symbolically in CasADi. Coordinates: q1
the stance link's absolute angle from the ground's +x, the other hinges relative to their parent;
the extended coordinates put the stance foot's (x, z) first, as MuJoCo's slides do.
"""
from __future__ import annotations

import functools
import importlib
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Link:
    """One rigid body of the chain: its hinge, where it hangs on its parent, its COM, mass and inertia."""

    name: str
    parent: int  # index into the links (-1: the stance link, on the foot)
    joint: str
    pos: tuple[float, float]  # hinge in the parent's frame (x, z)
    com: tuple[float, float]  # in the link's own frame
    mass: float
    inertia: float  # about the COM, normal to the plane


@dataclass(frozen=True)
class Robot:
    """A planar biped: links from its MJCF and the short description beside it (mjcf/<name>.py)."""

    name: str
    xml: str
    links: tuple[Link, ...]
    actuated: tuple[str, ...]  # joint names with a motor, in MuJoCo's actuator order
    swing_foot: tuple[int, tuple[float, float]]  # link index and the foot's position in it
    hip: tuple[int, tuple[float, float]]
    swap: tuple[tuple[str, str, bool], ...]  # (link, the link it becomes at a touchdown, direction reversed)
    g: float
    citation: str

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def weight(self) -> float:
        """m g of the whole robot (N)."""
        return sum(k.mass for k in self.links) * self.g

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(k.joint for k in self.links)

    def B(self) -> np.ndarray:
        """Input matrix (n x (n-1)): each motor drives one hinge."""
        B = np.zeros((self.n, len(self.actuated)))
        for j, name in enumerate(self.actuated):
            B[self.joints.index(name), j] = 1.0
        return B


def _planar(v) -> tuple[float, float]:
    return float(v[0]), float(v[2])


@functools.cache
def load(name: str) -> Robot:
    """The robot `name` from mjcf/<name>.xml and the description in mjcf/<name>.py."""
    import mujoco

    desc = importlib.import_module(f"walkover.mjcf.{name}")
    from importlib import resources

    xml = str(resources.files("walkover.mjcf") / f"{name}.xml")
    m = mujoco.MjModel.from_xml_path(xml)
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, desc.STANCE_LINK)
    order, index = [], {}
    for b in range(m.nbody):  # MuJoCo lists parents before children
        if b == root or (m.body_parentid[b] in index):
            index[b] = len(order)
            order.append(b)
    links = []
    for b in order:
        hinges = [j for j in range(m.njnt) if m.jnt_bodyid[j] == b and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        if len(hinges) != 1 or not np.allclose(m.jnt_axis[hinges[0]], [0, -1, 0]):
            raise ValueError(f"{name}: body {m.body(b).name} needs exactly one hinge about -y")
        if not (np.allclose(m.body_quat[b], [1, 0, 0, 0]) and np.allclose(m.body_iquat[b], [1, 0, 0, 0])):
            raise ValueError(f"{name}: body {m.body(b).name} must not be rotated (planar chain along its x axes)")
        links.append(Link(m.body(b).name, -1 if b == root else index[m.body_parentid[b]],
                          m.joint(hinges[0]).name, _planar(m.body_pos[b]), _planar(m.body_ipos[b]),
                          float(m.body_mass[b]), float(m.body_inertia[b][1])))

    def site(nm):
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, nm)
        return index[m.site_bodyid[s]], _planar(m.site_pos[s])

    acts = tuple(m.joint(m.actuator_trnid[a][0]).name for a in range(m.nu))
    return Robot(name, xml, tuple(links), acts, site("foot2"), site("hip"), desc.SWAP, -float(m.opt.gravity[2]),
                 desc.CITATION)


def _rot(a):
    return ca.vertcat(ca.horzcat(ca.cos(a), -ca.sin(a)), ca.horzcat(ca.sin(a), ca.cos(a)))


def _kinematics(robot: Robot, q, pf):
    """Absolute angles, hinge positions and COMs of every link, the swing foot and the hip (world x, z)."""
    phi, origin, com = [], [], []
    for k, link in enumerate(robot.links):
        if link.parent < 0:
            a, o = q[k], pf
        else:
            a = phi[link.parent] + q[k]
            o = origin[link.parent] + ca.mtimes(_rot(phi[link.parent]), ca.DM(link.pos))
        phi.append(a)
        origin.append(o)
        com.append(o + ca.mtimes(_rot(a), ca.DM(link.com)))

    def point(where):
        k, p = where
        return origin[k] + ca.mtimes(_rot(phi[k]), ca.DM(p))

    return phi, origin, com, point(robot.swing_foot), point(robot.hip)


def angle_matrix(robot: Robot) -> np.ndarray:
    """A with the links' absolute angles phi = A q (each hinge is relative to its parent)."""
    A = np.zeros((robot.n, robot.n))
    for k, link in enumerate(robot.links):
        A[k, k] = 1.0
        if link.parent >= 0:
            A[k] += A[link.parent]
    return A


def _arms(robot: Robot) -> list[list[tuple[int, np.ndarray]]]:
    """Each link's COM as the stance foot plus a sum of rotated arms: (link a, r) for R(phi_a) r."""
    hinge, arms = [], []
    for k, link in enumerate(robot.links):
        hinge.append([] if link.parent < 0 else [*hinge[link.parent], (link.parent, np.array(link.pos))])
        arms.append([*hinge[k], (k, np.array(link.com))])
    return arms


def _mass_matrix(robot: Robot, q, angles):
    """D (n x n) and the momentum block Sum m_k dCOM_k/dq (2 x n) of the extended mass matrix, for a chain whose
    absolute angles are phi = A q: with R' = R S, (R'(phi_a) r)^T R'(phi_b) s = r^T R(phi_b - phi_a) s, so D
    is a sum over link pairs of constants times cos and sin of relative angles (q1 drops out, as it must)."""
    n = robot.n
    A = angle_matrix(robot)
    cos_c, sin_c = np.zeros((n, n)), np.zeros((n, n))  # D = Sum_ab (cos_c cos + sin_c sin)(phi_b - phi_a) A_a A_b^T
    momentum = ca.SX.zeros(2, n)
    for k, arms in enumerate(_arms(robot)):
        m = robot.links[k].mass
        for a, r in arms:
            ca_, sa = ca.cos(angles[a]), ca.sin(angles[a])
            momentum += m * ca.mtimes(ca.vertcat(-sa * r[0] - ca_ * r[1], ca_ * r[0] - sa * r[1]), ca.DM(A[a]).T)
            for b, s in arms:
                cos_c[a, b] += m * (r @ s)
                sin_c[a, b] += m * (r[1] * s[0] - r[0] * s[1])
    D = ca.SX(ca.DM(sum(link.inertia * np.outer(A[k], A[k]) for k, link in enumerate(robot.links))))
    for a in range(n):
        D += ca.DM(cos_c[a, a] * np.outer(A[a], A[a]))
        for b in range(a + 1, n):
            rel = sum(float(c) * q[i] for i, c in enumerate(A[b] - A[a]) if c)
            cb, sb = ca.cos(rel), ca.sin(rel)  # (phi_b - phi_a); the pair (b, a) has -sin
            D += (cos_c[a, b] * cb + sin_c[a, b] * sb) * ca.DM(np.outer(A[a], A[b]))
            D += (cos_c[b, a] * cb - sin_c[b, a] * sb) * ca.DM(np.outer(A[b], A[a]))
    return D, momentum


def _velocity_terms(M, x, xd):
    """C(x, xd) xd of the Lagrangian with kinetic energy xd^T M(x) xd / 2: d/dt (M xd) - dT/dx."""
    return ca.jtimes(ca.mtimes(M, xd), x, xd) - ca.gradient(0.5 * ca.dot(xd, ca.mtimes(M, xd)), x)


@functools.cache
def symbolic(name: str) -> dict[str, ca.Function]:
    """CasADi functions of the robot's model; q the n hinges, qe = (x, z, q) with the stance foot free."""
    robot = load(name)
    n = robot.n
    q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    pf, pfd = ca.SX.sym("pf", 2), ca.SX.sym("pfd", 2)
    qe, qed = ca.vertcat(pf, q), ca.vertcat(pfd, qd)
    phi, _, com, foot, hip = _kinematics(robot, q, pf)
    P = sum(link.mass * robot.g * com[k][1] for k, link in enumerate(robot.links))
    D, J = _mass_matrix(robot, q, phi)
    mass = sum(link.mass for link in robot.links)
    De = ca.vertcat(ca.horzcat(mass * ca.DM.eye(2), J), ca.horzcat(J.T, D))  # the COMs move with the free foot
    T = 0.5 * ca.dot(qed, ca.mtimes(De, qed))
    bias_e = _velocity_terms(De, qe, qed) + ca.gradient(P, qe)  # C qd + G, extended

    def pin(x):
        return ca.substitute([x], [ca.vertcat(pf, pfd)], [ca.DM.zeros(4)])[0]

    gradP = pin(ca.gradient(P, q))
    coriolis = pin(_velocity_terms(D, q, qd))
    E = ca.jacobian(foot, qe)  # the swing foot's Jacobian, extended
    # plastic impact (9): the swing foot stops, the stance foot is free; impulse on the landing foot
    K = ca.vertcat(ca.horzcat(De, -E.T), ca.horzcat(E, ca.DM.zeros(2, 2)))
    qed_minus = ca.SX.sym("qed_minus", n + 2)
    sol = ca.solve(K, ca.vertcat(ca.mtimes(De, qed_minus), ca.DM.zeros(2)))
    grf = pin(ca.mtimes(De[:2, 2:], qdd) + bias_e[:2])  # the pinned foot's reaction (x, z)
    foot_p, hip_p = pin(foot), pin(hip)
    return {
        "D": ca.Function("D", [q], [D]),
        "De": ca.Function("De", [q], [De]),
        "bias_e": ca.Function("bias_e", [q, qd], [pin(bias_e)]),
        "coriolis": ca.Function("coriolis", [q, qd], [coriolis]),
        "gradP": ca.Function("gradP", [q], [gradP]),
        "P": ca.Function("P", [q], [pin(P)]),
        "T": ca.Function("T", [q, qd], [pin(T)]),
        "grf": ca.Function("grf", [q, qd, qdd], [grf]),
        "swing_foot": ca.Function("swing_foot", [q], [foot_p]),
        "swing_foot_jac": ca.Function("swing_foot_jac", [q], [ca.jacobian(foot_p, q)]),
        "hip": ca.Function("hip", [q], [hip_p]),
        "hip_jac": ca.Function("hip_jac", [q], [ca.jacobian(hip_p, q)]),
        "E": ca.Function("E", [q], [pin(E)]),
        "impact": ca.Function("impact", [q, qed_minus], [pin(sol[: n + 2]), pin(sol[n + 2:])]),
        "angles": ca.Function("angles", [q], [pin(ca.vertcat(*phi))]),
    }


@functools.cache
def relabelling(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, c): after a touchdown the legs swap, q+ = R q- + c (mod 2 pi), and qd+ = R qd- (relative joints
    follow from the links' absolute angles; a link whose direction reverses turns by pi)."""
    robot = load(name)
    n = robot.n
    A = angle_matrix(robot)
    names = [k.name for k in robot.links]
    S, shift = np.zeros((n, n)), np.zeros(n)  # phi+ = S phi- + shift
    for new, old, flip in robot.swap:
        S[names.index(new), names.index(old)] = 1.0
        shift[names.index(new)] = math.pi if flip else 0.0
    Ainv = np.linalg.inv(A)
    return Ainv @ S @ A, Ainv @ shift


def wrap(q) -> np.ndarray:
    """Angles into (-pi, pi]."""
    q = np.asarray(q, float)
    return q - 2 * math.pi * np.round(q / (2 * math.pi))


__all__ = ["Link", "Robot", "load", "symbolic", "relabelling", "wrap"]
