"""Observers served from a second thread (recording.background): every call, in order, errors not lost."""
import os

import numpy as np
import pytest

from walkover.physics.runner import run
from walkover.recording.background import BATCH, Background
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


def test_every_call_reaches_every_observer_in_order():
    a, b = Log(), Log()
    bg = Background([a, b])
    expected = []
    for k in range(3 * BATCH + 7):  # full batches, a partial one, and events between them
        bg.sample(k)
        expected.append(("sample", k))
        if k % 100 == 0:
            bg.impact(-k)
            expected.append(("impact", -k))
    bg.disturbance("push", True, 1.0)  # an observer without the method is skipped, not an error
    bg.event(2.0, "done")
    expected.append(("event", 2.0, "done", "info"))
    bg.close()
    assert a.calls == expected and b.calls == expected


def test_an_observers_error_is_raised_in_the_runners_thread():
    class Broken(Log):
        def impact(self, imp):
            raise OSError("disk full")

    log = Broken()
    bg = Background([log])
    bg.sample(1)
    bg.impact(1)
    with pytest.raises(OSError, match="disk full"):
        bg.close()
    assert log.calls == [("sample", 1)]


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
