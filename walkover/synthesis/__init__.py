"""Synthesis layer: an OCP language with its transcriptions, the gait problem (28)-(36) stated in it,
and the solve, smoothing and re-check of Section IX."""

# the transcriptions and the curve's resolution, light enough for the command line's parser to import
TRANSCRIPTIONS = ("legendre", "radau", "spline")  # collocation of (38) on Legendre or Radau points; B-splines of the graph
SCHEME = "legendre"  # the default transcription
NODES = 40  # collocation intervals of the default transcription
DEFAULT_NODES = {"legendre": NODES, "radau": NODES, "spline": 12}  # intervals, or B-spline spans
MIN_NODES = 10
MAX_NODES = 400  # a 400-interval NLP already takes minutes to build; more is a typo, not a finer gait
