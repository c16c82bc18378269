"""Researcher workflows built on the layers below: a recorded run, the demo, the paper's figures and
parallel sweeps."""
