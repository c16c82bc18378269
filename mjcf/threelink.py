"""The three-link biped with a torso (Grizzle, Abba and Plestan 2001): what its MJCF cannot say."""
import math

STANCE_LINK = "stance_leg"  # the link on the stance foot (the chain's root)
# at a touchdown the legs swap: (link, the link it becomes, whether its direction along the chain reverses)
SWAP = (("stance_leg", "swing_leg", True), ("torso", "torso", False), ("swing_leg", "stance_leg", True))
CITATION = ("J. W. Grizzle, G. Abba, F. Plestan, 'Asymptotically stable walking for biped robots: analysis via "
            "systems with impulse effects', IEEE TAC 46(1), 2001, Table I")


# bounds the gait problem keeps along the step: ("angle", link) is a link's absolute angle, ("q", k) a coordinate
GAIT_LIMITS = {("angle", 1): (math.pi / 2 - 0.6, math.pi / 2 + 0.3)}  # the torso stays within 35 deg of upright
# the swing-foot clearance bump (m): negative, as straight legs of equal length pass the ground at mid-stance
# (a scuff, measured and ignored by touchdown detection as in the literature)
CLEARANCE = -0.05
# a Bezier design's phase variable xi = c . q (Section XI): the stance leg's angle, the foot-to-hip direction
BEZIER_PHASE = (1.0, 0.0, 0.0)


def touchdown_posture(step_length: float) -> list[float]:
    """q- of straight legs a step apart with the torso upright: the initial guess of the gait problem. q3 is
    pi + 2a rather than the same angle -pi + 2a, so that the guess swings the leg under the hip (q3 through pi),
    the literature's step, rather than over the top through the torso."""
    a = math.asin(step_length / 2.0)  # legs of 1 m
    q1 = math.pi / 2 - a
    return [q1, math.pi / 2 - 0.05 - q1, math.pi + 2 * a]
