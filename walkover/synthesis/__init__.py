"""Synthesis layer: an OCP language with its transcriptions, the gait problem (28)-(36) stated in it,
and the solve, smoothing and re-check of Section IX."""
from walkover.common.values import BadValue, integer, real

# the transcriptions and the curve's resolution, light enough for the command line's parser to import
# collocation of (38) on Legendre or Radau points; B-splines of the graph; a Bezier design (Section XI)
TRANSCRIPTIONS = ("legendre", "radau", "spline", "bezier")
SCHEME = "legendre"  # the default transcription
FALLBACK_SCHEME = "spline"  # the command line's, where SCHEME finds no gait (Proposition 2's sliver, beta 130-150)
NODES = 40  # collocation intervals of the default transcription
# intervals, B-spline spans, or the Bezier polynomial's Gauss points (where its constraints and quadratures hold)
DEFAULT_NODES = {"legendre": NODES, "radau": NODES, "spline": 12, "bezier": 16}
# the polynomials' degree; a Bezier curve's is the HZD literature's 4-6 (RABBIT: Westervelt et al. 2003)
DEFAULT_DEGREE = {"legendre": 3, "radau": 3, "spline": 3, "bezier": 5}
MAX_BEZIER_NODES = 40  # Gauss points on one span: beyond, the quadrature's interpolant loses precision
MIN_NODES = 10
MAX_NODES = 400  # a 400-interval NLP already takes minutes to build; more is a typo, not a finer gait
BETA_RANGE = (5.0, 170.0)  # degrees: beyond, steps are under 9 % of a leg or the hip is within 9 % of the ground


def check_arguments(beta_deg, nodes: int = NODES) -> None:
    """The aperture and the interval count, as the command line and the library both check them."""
    b = real("beta_deg", beta_deg)
    if not BETA_RANGE[0] <= b <= BETA_RANGE[1]:
        raise BadValue(f"beta_deg={b:g} must lie in [{BETA_RANGE[0]:g}, {BETA_RANGE[1]:g}] degrees: beyond it a step "
                       "is shorter than 9 % of a leg or the hip sits within 9 % of a leg length of the ground, where "
                       "the optimizer only spends minutes failing")
    integer("nodes", nodes, low=MIN_NODES, high=MAX_NODES)
