"""RABBIT (Chevallereau et al. 2003): what its MJCF cannot say."""
import math

STANCE_LINK = "stance_tibia"
SWAP = (("stance_tibia", "swing_tibia", True), ("stance_femur", "swing_femur", True), ("torso", "torso", False),
        ("swing_femur", "stance_femur", True), ("swing_tibia", "stance_tibia", True))
CITATION = ("C. Chevallereau et al., 'RABBIT: a testbed for advanced control theory', IEEE Control Systems "
            "Magazine 23(5), 2003; E. R. Westervelt, J. W. Grizzle, D. E. Koditschek, 'Hybrid zero dynamics of "
            "planar biped walkers', IEEE TAC 48(1), 2003")


TIBIA, FEMUR = 0.4, 0.4
# bounds the gait problem keeps along the step: ("angle", link) a link's absolute angle, ("q", k) a coordinate
GAIT_LIMITS = {("q", 1): (0.0, 1.5), ("q", 4): (-1.8, 0.0), ("angle", 2): (math.pi / 2 - 0.4, math.pi / 2 + 0.3)}
# a Bezier design's phase variable xi = c . q (Section XI): the virtual stance leg, from the foot to the hip,
# whose angle is the tibia's plus half the knee's exactly, as tibia and femur are equally long (Westervelt 2003)
BEZIER_PHASE = (1.0, 0.5, 0.0, 0.0, 0.0)
CLEARANCE = 0.05  # the swing-foot clearance bump (m): the knees let the foot clear the ground


def touchdown_posture(step_length: float, hip_height: float = 0.74) -> list[float]:
    """q- with the hip midway between the feet, both knees bent forward and the torso upright. The swing femur's
    angle is taken 2 pi up, so that the guess (straight from q+, which lies in (-pi, pi]) swings the leg forward
    under the hip, the femurs passing each other, rather than backward over the top."""
    half = step_length / 2.0
    a = math.acos(min(math.hypot(half, hip_height) / (TIBIA + FEMUR), 1.0))  # each knee's half-opening
    g_st, g_sw = math.atan2(hip_height, half), math.atan2(-hip_height, half)
    phi = [g_st - a, g_st + a, math.pi / 2 - 0.05, g_sw + a + 2 * math.pi, g_sw - a + 2 * math.pi]  # absolute angles
    return [phi[0], phi[1] - phi[0], phi[2] - phi[1], phi[3] - phi[1], phi[4] - phi[3]]
