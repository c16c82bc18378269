"""Physics: the MuJoCo walker beside mjcf/acrobot.xml, the VHC controller (Python and native), and the
run loop with touchdown location, exact impacts, pushes and falls."""

# the VHC controller's PD gains on h (critically damped, kd = 2 sqrt(kp)), light enough for the command
# line's parser to import. The converged cycle's step-to-step jitter of theta_dot at impact scales with
# the gains: 2-4e-4 relative at kp = 1e4, 4-6e-5 at 1e5 (the beta = 45 deg J1 gait, README).
KP = 1e5
KD = 632.5
