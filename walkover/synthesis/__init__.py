"""Gait synthesis: an optimal-control language with selectable transcriptions, the gait problem
(28)-(36) stated in it, and the solve, smoothing and re-check of Section IX."""
