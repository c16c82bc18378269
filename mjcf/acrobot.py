"""The walking acrobot of Table I as a planar biped: what its MJCF cannot say, for the compass gait."""
import math

STANCE_LINK = "leg1"  # the link on the stance foot (the chain's root)
# at a touchdown the legs swap: (link, the link it becomes, whether its direction along the chain reverses)
SWAP = (("leg1", "leg2", True), ("leg2", "leg1", True))
CITATION = ("E. Kao-Vukovich and M. Maggiore, 'On the synthesis of stable walkover gaits for the acrobot', Table I "
            "(m = 0.3 kg, l = 1 m, lc = 0.5 m, Iz = 0.025 kg m^2)")
GAIT_LIMITS = {}
# the swing-foot clearance bump (m): negative, as straight legs of equal length pass the ground at mid-stance
# (a scuff, measured and ignored by touchdown detection as in the literature)
CLEARANCE = -0.05
# a Bezier design's phase variable xi = c . q (Section XI): the stance leg's angle, the foot-to-hip direction
BEZIER_PHASE = (1.0, 0.0)


def touchdown_posture(step_length: float) -> list[float]:
    """q- of the two straight legs a step apart, the swing leg in front: the compass gait's initial guess. q2 is
    pi + 2a rather than the same angle -pi + 2a, so that the guess swings the leg down past the stance leg
    (q2 through pi) rather than over the top (through 0, the walkover)."""
    a = math.asin(step_length / 2.0)  # legs of 1 m
    return [math.pi / 2 - a, math.pi + 2 * a]
