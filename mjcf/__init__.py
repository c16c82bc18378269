"""MJCF models of the walkers, shipped inside the wheel as the package `walkover.mjcf`."""
