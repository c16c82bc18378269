"""The MuJoCo walker: mjcf/acrobot.xml specialised to Params, with named, semantic accessors.

Leg 1 is the root of MuJoCo's chain (on the weld it carries the slides and the absolute hinge, on the
exact hinge only that hinge); at every touchdown the legs' names swap so the landing leg is leg 1. The
controller's (stance, swing) coordinates are read from the geometry of whichever leg is stance; the
paper's relabelling formula is never used here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import mujoco
import numpy as np

from walkover.common.values import BadValue
from walkover.theory.model import other_leg, symbolic, velocity_relabel
from walkover.theory.params import Params

XML = str(resources.files("walkover.mjcf") / "acrobot.xml")


JOINTS = ("x", "z", "q1", "q2")
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}


# Frictional contact (measured on the pin-free gait, see the README): 0.2 mm foot spheres (a rolling
# 1 mm foot cost theta_dot_b 0.15 %)
# A near-hard (d = 0.9999), overdamped contact stops a landing foot without a bounce; the
# floor overlaps a foot placed at z = 0 by 0.1 um so that its contact exists from the first step.
FOOT_RADIUS = 2e-4
CONTACT_SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2]
CONTACT_DAMPRATIO = 5.0
CONTACT_OVERLAP = 1e-7


def build_model(params: Params, timestep: float = 5e-4, integrator: str = "rk4", contact: str = "pin",
                mu: float = 0.6, servo: tuple[float, float] | None = None) -> mujoco.MjModel:
    """Compile the walker with masses, lengths, inertias, gravity and slope taken from params.

    contact="pin": welds pin the stance foot, no contacts. contact="hinge": the stance foot is a hinge to the
    ground, exact and with no constraint to solve (2 joints, no slides or welds; Walker moves the hinge at
    impacts). contact="friction": no welds; small foot spheres touch the floor through MuJoCo's frictional
    contact (friction cone mu, stiff contact).
    servo=(kp, kv) adds a position actuator "hip_servo" on the hip (N m/rad, N m s/rad), beside the motor.
    """
    spec = mujoco.MjSpec.from_file(XML)
    l, lc, m, Iz = params.l, params.lc, params.m, params.Iz
    spec.option.timestep = timestep
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -params.g]
    a = params.slope  # positive uphill: the ground's x axis rises by a
    spec.body("ground").quat = [math.cos(a / 2), 0.0, -math.sin(a / 2), 0.0]
    for leg, com in (("leg1", lc), ("leg2", l - lc)):  # each COM at lc from its own foot
        b = spec.body(leg)
        b.mass, b.ipos, b.inertia = m, [com, 0.0, 0.0], [Iz, Iz, Iz]
        spec.geom(leg).fromto = [0.0, 0.0, 0.0, l, 0.0, 0.0]
    spec.body("leg2").pos = [l, 0.0, 0.0]
    spec.site("hip").pos = [l, 0.0, 0.0]
    spec.site("foot2").pos = [l, 0.0, 0.0]
    spec.equality("pin1").solref = [2 * timestep, 1.0]
    spec.equality("pin2").solref = [2 * timestep, 1.0]
    if contact == "friction":
        spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        # the floor sits in the static "ground" body, leg 1's parent: parent-child filtering would drop its contacts
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        solref = [2 * timestep, CONTACT_DAMPRATIO]
        floor = spec.geom("floor")
        floor.contype, floor.conaffinity, floor.pos = 1, 1, [0.0, 0.0, -FOOT_RADIUS + CONTACT_OVERLAP]
        floor.friction = [mu, 0.0, 0.0]
        # MuJoCo mixes the two geoms' solref/solimp: a default floor made the impact take ~30 ms
        floor.solref, floor.solimp = solref, CONTACT_SOLIMP
        for leg, x in (("leg1", 0.0), ("leg2", l)):
            spec.body(leg).add_geom(name=f"{leg}_foot", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[FOOT_RADIUS, 0, 0],
                                    pos=[x, 0.0, 0.0], contype=1, conaffinity=1, condim=3, friction=[mu, 0.0, 0.0],
                                    solref=solref, solimp=CONTACT_SOLIMP, mass=0.0)
    elif contact == "hinge":
        for name in ("x", "z"):
            spec.delete(spec.joint(name))
        for name in ("pin1", "pin2"):
            spec.delete(spec.equality(name))
    elif contact != "pin":
        raise BadValue(f"contact '{contact}' must be 'pin', 'hinge' or 'friction'")
    if servo is not None:
        act = spec.add_actuator(name="hip_servo", target="q2", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=float(servo[0]), kv=float(servo[1]))
    return spec.compile()


_EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY
WORLD_X, WORLD_Z = 0, 2  # the plane of motion's axes among MuJoCo's world x, y, z
FORCE, TORQUE = slice(0, 3), slice(3, 6)  # the halves of a body's xfrc_applied row


class Named:
    """An MjData array read and written by name through each element's own address (dm_control-style)."""

    def __init__(self, array: np.ndarray, address: dict[str, int]):
        self._array, self.address = array, address

    def _index(self, key):
        return self.address[key] if isinstance(key, str) else [self.address[k] for k in key]

    def __getitem__(self, key):
        return self._array[self._index(key)]

    def __setitem__(self, key, value) -> None:
        self._array[self._index(key)] = value


def _wrap(x: float, low: float) -> float:
    """x shifted by multiples of 2 pi into [low, low + 2 pi)."""
    return (x - low) % (2 * math.pi) + low


@dataclass
class Walker:
    """A compiled walker and its data, seen through (stance, swing) coordinates."""

    params: Params
    model: mujoco.MjModel
    data: mujoco.MjData

    contact: str = "pin"
    stance_leg: int = 1  # in frictional contact and on the hinge, which leg the controller treats as stance
    companion: Walker | None = None  # the hinge's: the same robot with free feet, for the impact

    @classmethod
    def create(cls, params: Params, timestep: float = 5e-4, integrator: str = "rk4", contact: str = "pin",
               mu: float = 0.6, servo: tuple[float, float] | None = None) -> Walker:
        m = build_model(params, timestep, integrator, contact, mu, servo)
        w = cls(params, m, mujoco.MjData(m), contact)
        w._ids()
        if contact == "hinge":
            w.companion = cls.create(params, timestep, integrator, "pin", mu)
        return w

    def _ids(self):
        m = self.model
        self.site = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("foot1", "foot2", "hip")}
        self.eq = {1: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "pin1"),
                   2: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "pin2")}
        self.mocap = {1: m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "anchor1")],
                      2: m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "anchor2")]}
        self.body = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("leg1", "leg2", "ground")}
        joints = {n: i for n in JOINTS if (i := mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)) >= 0}
        self.qpos = Named(self.data.qpos, {n: int(m.jnt_qposadr[i]) for n, i in joints.items()})
        self.qvel = Named(self.data.qvel, {n: int(m.jnt_dofadr[i]) for n, i in joints.items()})
        acts = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ("hip", "hip_servo")}
        self.ctrl = Named(self.data.ctrl, {n: i for n, i in acts.items() if i >= 0})
        self._foot_geom = {leg: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"leg{leg}_foot") for leg in (1, 2)}
        a = self.params.slope
        self.R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])  # slope frame -> world (x, z)
        self._cs = (math.cos(a), math.sin(a))

    # --- geometry in the slope frame (x along the ground, z normal to it) ---
    def to_slope(self, world_xyz) -> np.ndarray:
        x, z = world_xyz[WORLD_X], world_xyz[WORLD_Z]
        c, s = self._cs
        return np.array([c * x + s * z, -s * x + c * z])

    def point(self, name: str) -> np.ndarray:
        """Slope-frame (x, z) of a site: 'foot1', 'foot2' or 'hip'."""
        return self.to_slope(self.data.site_xpos[self.site[name]])

    @property
    def stance(self) -> int:
        if self.contact != "pin":
            return self.stance_leg
        return 1 if self.data.eq_active[self.eq[1]] else 2

    @property
    def swing(self) -> int:
        return 3 - self.stance

    def stance_foot(self) -> np.ndarray:
        return self.point(f"foot{self.stance}")

    def swing_foot(self) -> np.ndarray:
        return self.point(f"foot{self.swing}")

    def leg_angles(self) -> tuple[float, float]:
        """Absolute angles of leg 1 and leg 2 (from foot towards hip for leg 1, hip towards foot for leg 2)."""
        q1 = self.qpos["q1"]
        return q1, q1 + self.qpos["q2"]

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the pinned model: q1 stance angle from the ground, q2 swing relative to stance."""
        w1, w2 = self.qvel["q1"], self.qvel["q1"] + self.qvel["q2"]
        hip = self.point("hip")
        st, sw = self.stance_foot(), self.swing_foot()
        a_st = math.atan2(hip[1] - st[1], hip[0] - st[0])
        a_sw = math.atan2(sw[1] - hip[1], sw[0] - hip[0])
        q1 = _wrap(a_st, -math.pi / 2)
        q2 = _wrap(a_sw - q1, -math.pi)
        ws, ww = (w1, w2) if self.stance == 1 else (w2, w1)
        return np.array([q1, q2]), np.array([ws, ww - ws])

    def joint_coordinates(self) -> tuple[float, float, float, float]:
        """The same (q1, q2, qd1, qd2) as `coordinates`, from the legs' absolute angles (fast path)."""
        a1, r, w1, wr = self.qpos["q1"], self.qpos["q2"], self.qvel["q1"], self.qvel["q2"]
        if (self.stance_leg == 1) if self.contact != "pin" else self.data.eq_active[self.eq[1]]:
            q1, q2, v1, v2 = a1, r, w1, wr
        else:  # leg 2 stance: its foot-to-hip direction is leg 2's angle + pi; leg 1 swings
            q1, q2, v1, v2 = other_leg(a1, r, w1, wr)
        return _wrap(q1, -math.pi / 2), _wrap(q2, -math.pi), v1, v2

    def hip_torque_sign(self) -> float:
        """The controller's torque acts on q2 = swing relative to stance; MuJoCo's motor on leg 2 vs leg 1."""
        return 1.0 if self.stance == 1 else -1.0

    # --- setting the state ---
    def place(self, q, qd, stance: int = 1, foot_x: float = 0.0) -> None:
        """Pin foot `stance` at slope-frame (foot_x, 0) with the robot at (q, qd) in (stance, swing) coordinates."""
        q = np.asarray(q, float)
        qd = np.asarray(qd, float)
        foot = np.array([foot_x, 0.0])
        if self.contact == "hinge":
            if stance != 1:
                raise BadValue("the hinge walker stands on leg 1, the root of MuJoCo's chain")
            self.set_hinge(foot)
            self.qpos[JOINTS[2:]] = [q[0], (q[0] + q[1]) - q[0]]
            self.qvel[JOINTS[2:]] = [qd[0], qd[1]]
            mujoco.mj_forward(self.model, self.data)
            return
        if stance == 1:
            # the hip angle through the legs' absolute angles, (q1 + q2) - q1: runs are reproducible to the
            # bit from this start (the converged cycle's +-4e-4 jitter amplifies a 1e-16 change of it)
            a1, r, w1, wr = q[0], (q[0] + q[1]) - q[0], qd[0], qd[1]
            root, vroot = foot, np.zeros(2)
        else:  # leg 1 swings: its joints are the relabelled (stance, swing) coordinates, its foot is the root
            a1, r, w1, wr = other_leg(q[0], q[1], qd[0], qd[1])
            p = self.params.vector()
            root = foot + np.array(symbolic()["swing_foot"](q, p)).reshape(-1)
            vroot = np.array(symbolic()["swing_foot_jac"](q, p)) @ qd
        self.qpos[JOINTS] = [root[0], root[1], a1, r]
        self.qvel[JOINTS] = [vroot[0], vroot[1], w1, wr]
        pinned = self.contact == "pin"
        d = self.data
        d.eq_active[self.eq[stance]] = 1 if pinned else 0
        d.eq_active[self.eq[3 - stance]] = 0
        self.stance_leg = stance
        if not pinned:  # the trailing foot leaves the ground; see physics.impact for why its contact waits
            self.set_foot_contact(stance, True)
            self.set_foot_contact(3 - stance, False)
        mujoco.mj_kinematics(self.model, d)
        self.set_anchor(stance)
        mujoco.mj_forward(self.model, d)

    def swap_legs(self) -> None:
        """Make the swing leg MuJoCo's leg 1, the root of the chain, with the same physical state.

        At every touchdown, so the stance foot is always the root. A weld or contact on the root foot acts
        on the slide joints directly; on the foot at the end of the chain it is softer: pinned, that
        foot crept at 4e-5 m/s against 6e-7 m/s for the root, which showed as a leg-to-leg alternation
        of the step's minimum normal force (-2.60 N against -2.45 N); on frictional contact it crept
        up at (dJ/dt qd)_n / b (~1 mm/s) under load and lost contact on 12 % of the physics steps. The
        legs are identical: renaming them changes no physics. Pins are left to the caller.
        """
        a1, r, w1, wr = (float(x) for x in (self.qpos["q1"], self.qpos["q2"], self.qvel["q1"], self.qvel["q2"]))
        foot = self.point("foot2")
        v = self.foot_velocity(2)
        a, r, w, wr = other_leg(a1, r, w1, wr)
        self.qpos[JOINTS] = [foot[0], foot[1], _wrap(a, -math.pi), r]
        self.qvel[JOINTS] = [v[0], v[1], w, wr]
        if self.contact == "friction":
            self.set_foot_contact(1, True)
            self.set_foot_contact(2, False)
        mujoco.mj_forward(self.model, self.data)

    def set_hinge(self, foot) -> None:
        """Put the hinge walker's stance hinge at slope-frame (x, z) `foot` (leg 1's frame is the ground's)."""
        self.model.body_pos[self.body["leg1"]] = [foot[0], 0.0, foot[1]]

    def hinge_impact(self) -> tuple[np.ndarray, float]:
        """The exact plastic impact of the hinge walker, from MuJoCo's M and foot Jacobian of its free-footed
        companion at the same state (stance foot at rest); the landing foot becomes the hinge.

        Returns the impulse on the landing foot (slope frame) and the trailing foot's normal velocity after it.
        """
        c, foot = self.companion, self.point("foot1")
        c.data.eq_active[:] = 0
        c.qpos[JOINTS] = [foot[0], foot[1], self.qpos["q1"], self.qpos["q2"]]
        c.qvel[JOINTS] = [0.0, 0.0, self.qvel["q1"], self.qvel["q2"]]
        mujoco.mj_forward(c.model, c.data)
        c.swap_legs()
        qvel, impulse = c.plastic_impact(1)
        trailing_vz = float(c.foot_velocity(2, qvel)[1])
        c.data.qvel[:] = qvel
        self.set_hinge(c.qpos[JOINTS[:2]])  # the landing foot, at rest: J qvel+ = 0 there to round-off
        self.qpos[JOINTS[2:]] = c.qpos[JOINTS[2:]]
        self.qvel[JOINTS[2:]] = c.qvel[JOINTS[2:]]
        mujoco.mj_forward(self.model, self.data)
        return impulse, trailing_vz

    def set_anchor(self, leg: int) -> None:
        """Put leg's mocap anchor where its foot is now (an anchor left behind would snap the foot back)."""
        self.data.mocap_pos[self.mocap[leg]] = self.data.site_xpos[self.site[f"foot{leg}"]]

    def extended_velocity_map(self, q) -> np.ndarray:
        """T: analytic extended velocities (qd1, qd2, stance-foot vx, vz) -> MuJoCo's (x, z, q1, q2) velocities."""
        v = self.qvel.address
        T = np.zeros((self.model.nv, 4))
        if self.stance == 1:
            T[[v["q1"], v["q2"]], 0:2] = np.eye(2)
        else:  # leg 1 swings: its joint rates are P (qd1, qd2), its foot rides on the swing foot
            T[[v["q1"], v["q2"]], 0:2] = velocity_relabel("physical")
            T[[v["x"], v["z"]], 0:2] = np.array(symbolic()["swing_foot_jac"](q, self.params.vector()))
        T[[v["x"], v["z"]], 2:4] = np.eye(2)
        return T

    # --- dynamics quantities from MuJoCo ---
    def mass_matrix(self) -> np.ndarray:
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, M)  # mujoco >= 4 signature (d.qM is gone)
        return M

    def foot_jacobian(self, leg: int) -> np.ndarray:
        """World x, z rows of the foot site's translational Jacobian."""
        jacp = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, None, self.site[f"foot{leg}"])
        return jacp[[WORLD_X, WORLD_Z]]

    def foot_velocity(self, leg: int, qvel=None) -> np.ndarray:
        """Slope-frame (tangential, normal) velocity of foot `leg` at MuJoCo's qvel (or the given one), m/s."""
        return self.R.T @ (self.foot_jacobian(leg) @ (self.data.qvel if qvel is None else qvel))

    def contact_force(self, leg: int) -> np.ndarray:
        """Frictional contact force of the floor on foot `leg`, slope frame (tangential, normal), N."""
        m, d = self.model, self.data
        gid = self._foot_geom[leg]
        total = np.zeros(3)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if gid not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            world = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2 by geom1; the floor is geom1 or geom2
            total += world if c.geom2 == gid else -world
        return self.to_slope(total)

    def foot_contact(self, leg: int) -> bool:
        return bool(self.model.geom_contype[self._foot_geom[leg]])

    def set_foot_contact(self, leg: int, on: bool) -> None:
        g = self._foot_geom[leg]
        self.model.geom_contype[g] = self.model.geom_conaffinity[g] = 1 if on else 0

    def stance_force(self) -> np.ndarray:
        """Ground force on the stance foot: the pin's, or the frictional contact's."""
        return self.contact_force(self.stance) if self.contact == "friction" else self.pin_force()

    def pin_force(self) -> np.ndarray:
        """Force of the active pin (or the hinge) on the stance foot, slope frame (tangential, normal), N."""
        d = self.data
        if self.contact == "hinge":  # the hinge's reaction on leg 1: cfrc_int's force half, in world axes
            mujoco.mj_rnePostConstraint(self.model, d)
            return self.to_slope(d.cfrc_int[self.body["leg1"], 3:6])
        rows = np.flatnonzero((d.efc_type == _EQUALITY) & (d.efc_id == self.eq[self.stance]))
        if rows.size < 3:
            return np.zeros(2)
        return self.to_slope(d.efc_force[rows[:3]])

    def plastic_impact(self, leg: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact plastic impact at foot `leg` from MuJoCo's own M and foot Jacobian; returns (qvel+, impulse)."""
        M = self.mass_matrix()
        J = self.foot_jacobian(leg)
        v = self.data.qvel.copy()
        MiJt = np.linalg.solve(M, J.T)
        lam = -np.linalg.solve(J @ MiJt, J @ v)
        return v + MiJt @ lam, self.R.T @ lam
