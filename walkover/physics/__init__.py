"""Physics: the MuJoCo walker beside mjcf/acrobot.xml, the VHC controller (Python and native), and the
run loop with touchdown location, exact impacts, pushes and falls."""
