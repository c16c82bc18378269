"""Observers served from a second thread (recording.background): every call, in order, errors not lost."""
import os

import numpy as np
import pytest

from walkover.physics.runner import run
from walkover.physics.values import SAMPLE_FIELDS, Sample, Samples
from walkover.recording.background import Background
from walkover.recording.mcap import Recorder, read_recording


class Log:
    def __init__(self):
        self.calls = []

    def sample(self, smp):
        self.calls.append(("sample", smp))

    def impact(self, imp):
        self.calls.append(("impact", imp))

    def event(self, t, text, level="info"):
        self.calls.append(("event", t, text, level))


class Blocks(Log):
    def samples(self, block):
        self.calls.append(("samples", block.columns["t"].tolist()))


def _block(times):
    return Samples.of([Sample(float(t), 0, 1, *([0.0] * (len(SAMPLE_FIELDS) - 3))) for t in times])


def test_every_call_reaches_every_observer_in_order():
    """A block goes whole to an observer's samples(), row by row to one with only sample(), in call order."""
    rows, blocks = Log(), Blocks()
    bg = Background([rows, blocks])
    expected_rows, expected_blocks = [], []
    k = 0
    for size in [100] * 8 + [7, 300, 1]:  # blocks below BATCH, past it, and events between them
        times = list(range(k, k + size))
        k += size
        bg.samples(_block(times))
        expected_rows += [("sample", float(t)) for t in times]
        expected_blocks.append(("samples", [float(t) for t in times]))
        if size % 3 == 1:
            bg.impact(-k)
            expected_rows.append(("impact", -k))
            expected_blocks.append(("impact", -k))
    bg.disturbance("push", True, 1.0)  # an observer without the method is skipped, not an error
    bg.event(2.0, "done")
    expected_rows.append(("event", 2.0, "done", "info"))
    expected_blocks.append(("event", 2.0, "done", "info"))
    bg.close()
    assert [(c[0], c[1].t) if c[0] == "sample" else c for c in rows.calls] == expected_rows
    assert blocks.calls == expected_blocks


def test_an_observers_error_is_raised_in_the_runners_thread():
    class Broken(Log):
        def impact(self, imp):
            raise OSError("disk full")

    log = Broken()
    bg = Background([log])
    bg.samples(_block([1.0]))
    bg.impact(1)
    with pytest.raises(OSError, match="disk full"):
        bg.close()
    assert [c[1].t for c in log.calls] == [1.0]


def test_a_recording_made_in_the_background_has_the_messages_of_one_made_in_line(gait_j2, tmp_path):
    paths = tmp_path / "inline.mcap", tmp_path / "background.mcap"
    with Recorder(os.fspath(paths[0]), gait_j2, gait_j2.params) as rec:
        run(gait_j2, steps=3, observers=[rec])
    with Recorder(os.fspath(paths[1]), gait_j2, gait_j2.params) as rec:
        bg = Background([rec])
        try:
            run(gait_j2, steps=3, observers=[bg])
        finally:
            bg.close()
    inline, background = (read_recording(os.fspath(p)) for p in paths)
    assert inline.counts == background.counts and inline.counts["/walker/state"] > 1000
    for k, v in inline.samples.items():
        assert np.array_equal(v, background.samples[k]), k
    assert inline.impacts == background.impacts and inline.logs == background.logs
