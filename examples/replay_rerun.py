"""Record a short run and build its rerun review from the MCAP file alone.

    python examples/replay_rerun.py GAIT.json OUT_DIR
"""
import os
import sys

import walkover

gait = walkover.load_gait(sys.argv[1])
os.makedirs(sys.argv[2], exist_ok=True)
mcap = os.path.join(sys.argv[2], "run.mcap")
verdict = walkover.record(gait, mcap, steps=4)
rrd = os.path.join(sys.argv[2], "run.rrd")
walkover.replay(mcap, rrd)
print(f"recorded {verdict['steps_completed']} steps to {mcap}; review: rerun {rrd}")
