"""Recordings: exact MCAP read-back, rerun files, crash safety and clear errors."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rerun.chunk as rc
from command_line import walkover

from walkover.physics.runner import run
from walkover.recording.mcap import CHUNK_BYTES, Recorder, RecordingError, read_recording, recording_info
from walkover.recording.review import LiveReview, Review
from walkover.recording.schemas import encode_rows, message_classes, to_message
from walkover.validation.evaluate import paper_push


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, gait_j1):
    folder = tmp_path_factory.mktemp("rec")
    path = str(folder / "run.mcap")
    rrd = str(folder / "live.rrd")
    push = paper_push(gait_j1)
    review = Review(f"save:{rrd}", gait_j1.name, gait_j1.params)
    review.predicted_cycle(gait_j1)
    live = LiveReview(review, [push])
    with Recorder(path, gait_j1, gait_j1.params, {"note": "test"}) as rec:
        res = run(gait_j1, steps=7, pushes=[push], observers=[rec, live])
        live.flush()
        rec.result({"passed": True, "steps_completed": res.steps_completed})
    review.close()
    return path, rrd, res, rec.counts, gait_j1


def test_recording_holds_the_runs_samples_exactly(recorded):
    path, _, res, counts, _ = recorded
    r = read_recording(path, validate_crcs=True)
    s = r.samples
    assert len(s["t"]) == len(res.t) == counts["/walker/state"]
    assert np.array_equal(s["t"], np.round(res.t * 1e9) / 1e9)
    for name, arr in (("q1", res.q[:, 0]), ("q2", res.q[:, 1]), ("qd1", res.qd[:, 0]), ("tau", res.tau),
                      ("theta", res.theta), ("theta_dot", res.theta_dot), ("h", res.h), ("grf_normal", res.grf[:, 1]),
                      ("grf_tangential", res.grf[:, 0]), ("hip_x", res.hip[:, 0]), ("swing_z", res.swing_foot[:, 1])):
        assert np.array_equal(s[name], arr), name
    assert len(r.impacts) == res.steps_completed == 7
    for got, imp in zip(r.impacts, res.impacts):
        assert got.theta_dot_minus == imp.theta_dot_minus and list(got.qd_plus) == list(imp.qd_plus)
    assert [d.active for _, d in r.disturbances] == [True, False]
    assert r.metadata["settings"] == {"note": "test"} and r.metadata["result"]["passed"] is True
    assert r.metadata["robot_params"]["m"] == 0.3
    g = r.gait()
    assert g.name == "beta45-J1" and len(g.q) >= 200
    assert "walking_acrobot" in r.robot_description


def test_a_block_of_samples_is_written_as_protobuf_writes_each_sample(recorded):
    """encode_rows packs the doubles with numpy and puts protobuf's own encoding of the integers in front: every
    sample of the run parses to the message protobuf makes of it (the inf friction ratio of a foot without
    load included)."""
    _, _, res, _, _ = recorded
    cls = message_classes()["Sample"]
    rows = list(res.samples)
    encoded = encode_rows("Sample", res.samples.columns)
    assert len(encoded) == len(rows) and any(math.isinf(s.friction_ratio) for s in rows)
    assert all(cls.FromString(data) == to_message("Sample", smp) for data, smp in zip(encoded, rows))
    assert [s.t for s in rows] == res.t.tolist()


def test_the_frames_on_tf_put_the_legs_where_mujoco_had_the_hip_and_the_feet(recorded):
    """Composing /tf's world -> leg1 -> leg2 transforms, leg 1 runs from the stance foot to the hip and leg 2 from
    the hip to the swing foot, as the run measured them (slope frame turned into the world), every 5th sample."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path, _, res, counts, gait = recorded
    frames = {}
    with open(path, "rb") as fh:
        for _, _, msg, tf in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages("/tf"):
            frames[msg.log_time / 1e9] = {t.child_frame_id: t for t in tf.transforms}
    assert len(frames) == counts["/tf"] == (len(res.t) + 4) // 5

    def rotation(q):
        w, x, y, z = q.w, q.x, q.y, q.z
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    def pose(t):
        return rotation(t.rotation), np.array([t.translation.x, t.translation.y, t.translation.z])

    c, s, l = math.cos(gait.params.slope), math.sin(gait.params.slope), gait.params.l
    world = lambda x, z: np.array([c * x - s * z, 0.0, s * x + c * z])  # noqa: E731
    for k in range(0, len(res.t), 5):
        f = frames[round(res.t[k] * 1e9) / 1e9]
        r1, p1 = pose(f["leg1"])
        r2, p2 = pose(f["leg2"])
        hip = p1 + r1 @ [l, 0, 0]
        end = p1 + r1 @ (p2 + r2 @ [l, 0, 0])
        assert res.stance[k] == 1  # the legs are renamed at every touchdown, so leg 1 always stands
        assert np.allclose(p1, world(res.samples.columns["stance_x"][k], res.samples.columns["stance_z"][k]))
        assert np.allclose(hip, world(*res.hip[k]), atol=1e-9), k
        assert np.allclose(end, world(*res.swing_foot[k]), atol=1e-9), k


def test_info_reads_the_summary(recorded):
    info = recording_info(recorded[0])
    assert info["steps"] == 7 and info["finished_run"] and info["checks_passed"] is True
    assert info["topics"]["/walker/state"] == recorded[3]["/walker/state"]
    assert "gait.json" in info["attachments"] and info["duration_s"] > 5


def _rrd_entities(path):
    out = {}
    for ch in rc.RrdReader(path).store().stream():
        out.setdefault(ch.entity_path, []).append(ch)
    return out


def _scalars(chunks):
    vals, times = [], []
    for ch in chunks:
        rb = ch.to_record_batch()
        if "Scalars:scalars" in rb.schema.names:
            vals.extend(x[0] for x in rb.column("Scalars:scalars").to_pylist())
            times.extend(rb.column("sim_time").cast("int64").to_pylist())
    order = np.argsort(times, kind="stable")
    return np.array(vals)[order]


@pytest.mark.parametrize("which", ["live", "replay"])
def test_rrd_files_read_back_with_rerun(recorded, tmp_path, which):
    path, live_rrd, res, _, _ = recorded
    if which == "replay":
        rrd = str(tmp_path / "replay.rrd")
        r = walkover("replay", path, "--save", rrd)
        assert r.returncode == 0, r.stderr
    else:
        rrd = live_rrd
    ents = _rrd_entities(rrd)
    for e in ("/robot/world/legs", "/robot/world/hip", "/robot/world/ground", "/robot/world",
              "/robot/world/paths/step001", "/robot/world/impacts/step001", "/plots/theta_dot/theta_dot",
              "/plots/grf/grf_normal", "/plots/grf/zero", "/plots/h/h", "/plots/q/q1",
              "/plots/friction_ratio/friction_ratio", "/events", "/phase/steps/step001", "/phase/jumps/step002",
              "/phase/axes", "/plots/tau/push_fx"):
        assert e in ents, (e, sorted(ents))
    assert np.allclose(_scalars(ents["/plots/theta_dot/theta_dot"]), res.theta_dot, rtol=0, atol=1e-12)
    assert np.allclose(_scalars(ents["/plots/grf/grf_normal"]), res.grf[:, 1], rtol=0, atol=1e-12)
    push = _scalars(ents["/plots/tau/push_fx"])
    assert push.min() < 0 and push.max() == 0
    # the phase portrait carries the theory's limit cycle (18): theta from 0 to theta_b, theta_dot from delta
    # theta_dot_b* at the start to theta_dot_b* at impact (drawn with y = -PHASE_Y theta_dot)
    from walkover.recording.review import PHASE_Y

    cyc = np.array([p for ch in ents["/phase/predicted"] for col in [ch.to_record_batch()]
                    if "LineStrips2D:strips" in col.schema.names
                    for p in col.column("LineStrips2D:strips").to_pylist()[0][0]])
    g = recorded[4]
    assert np.isclose(cyc[0, 0], 0) and np.isclose(cyc[-1, 0], g.theta_b)
    w = -cyc[:, 1] / PHASE_Y
    assert np.isclose(w[0], g.delta * g.theta_dot_b, rtol=1e-6) and np.isclose(w[-1], g.theta_dot_b, rtol=1e-6)
    # the robot view follows the hip: its frame is shifted by minus the hip's distance walked (level ground)
    shift = [x[0][0] for ch in ents["/robot/world"] for col in [ch.to_record_batch()]
             if "Transform3D:translation" in col.schema.names for x in col.column("Transform3D:translation").to_pylist()]
    hip_x = np.array([smp.hip_x for smp in res.samples])
    assert np.isclose(-min(shift), hip_x.max(), atol=0.05) and np.isclose(-max(shift), hip_x.min(), atol=0.05)


def _start_writer(tmp_path, steps=60):
    gait = tmp_path / "g.json"
    assert walkover("synth", "--beta", "45", "--cost", "J2", "-o", str(gait)).returncode == 0
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "walkover", "validate", str(gait), "--steps", str(steps),
                             "--record", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    t0 = time.time()
    while (not out.exists() or out.stat().st_size < 200_000) and time.time() - t0 < 120:
        time.sleep(0.05)
    return proc, out


def test_sigkill_loses_only_the_open_chunk_and_recover_salvages_the_rest(tmp_path):
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader

    proc, out = _start_writer(tmp_path)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with pytest.raises(RecordingError, match="recover"):
        read_recording(str(out))
    # what is on disk: complete chunks; count their messages and check each spans <= 0.1 s of simulation
    on_disk, spans = 0, []
    for emit, fh in ((True, open(out, "rb")), (False, open(out, "rb"))):
        with fh:
            try:
                for rec in StreamReader(fh, emit_chunks=emit).records:
                    if isinstance(rec, Chunk):
                        spans.append((rec.message_end_time - rec.message_start_time) / 1e9)
                    on_disk += isinstance(rec, Message)
            except Exception:
                pass  # the torn tail
    fixed = tmp_path / "fixed.mcap"
    r = walkover("recover", str(out), "-o", str(fixed))
    assert r.returncode == 0, r.stderr
    rec = read_recording(str(fixed))
    assert sum(rec.counts.values()) == on_disk  # every message of every complete chunk is salvaged
    assert max(spans) <= 0.1  # a killed writer loses at most the open chunk: <= ~0.1 s
    t = rec.samples["t"]
    assert len(t) > 100 and np.all(np.diff(t) > 0) and t[0] == 0.0
    assert rec.gait().name and "result" not in rec.metadata


@pytest.mark.slow
def test_sigterm_finishes_the_file(tmp_path):
    proc, out = _start_writer(tmp_path)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode != 0
    r = read_recording(str(out))  # readable: footer and summary written
    assert len(r.samples["t"]) > 100
    assert not recording_info(str(out))["finished_run"]


@pytest.mark.parametrize("content,match", [(b"", "empty"), (b"garbage" * 10, "not an MCAP file")])
@pytest.mark.parametrize("cmd", ["info", "replay", "recover"])
def test_bad_files_get_clear_errors(tmp_path, content, match, cmd):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    extra = {"replay": ["--save", str(tmp_path / "o.rrd")], "recover": ["-o", str(tmp_path / "o.mcap")], "info": []}[cmd]
    r = walkover(cmd, str(bad), *extra)
    assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o.rrd").exists() and not (tmp_path / "o.mcap").exists()


@pytest.mark.parametrize("cmd", ["info", "replay"])
def test_truncated_file_points_to_recover(recorded, tmp_path, cmd):
    data = open(recorded[0], "rb").read()
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(data[: len(data) // 2])
    extra = ["--save", str(tmp_path / "o.rrd")] if cmd == "replay" else []
    r = walkover(cmd, str(bad), *extra)
    assert r.returncode == 2 and "walkover recover" in r.stderr and "Traceback" not in r.stderr


def test_chunks_are_small(recorded):
    assert CHUNK_BYTES <= 64 * 1024
    assert os.path.getsize(recorded[0]) > 10 * CHUNK_BYTES / 4
    json.dumps(recording_info(recorded[0]))


@pytest.mark.parametrize("which", ["live", "replay"])
def test_events_sit_on_the_step_they_happened_in(recorded, tmp_path, which):
    """Each event row's `step` equals the impacts before its time (the push starts in step 6, not the last)."""
    path, live_rrd, res, _, _ = recorded
    rrd = live_rrd
    if which == "replay":
        rrd = str(tmp_path / "replay.rrd")
        r = walkover("replay", path, "--save", rrd)
        assert r.returncode == 0, r.stderr
    rows = []
    for ch in _rrd_entities(rrd)["/events"]:
        rb = ch.to_record_batch()
        if "TextLog:text" in rb.schema.names:
            rows += zip(rb.column("sim_time").cast("int64").to_pylist(), rb.column("step").to_pylist(),
                        rb.column("TextLog:text").to_pylist())
    impacts = np.array([i.time for i in res.impacts])
    assert len(rows) >= 3
    for t_ns, step, text in rows:
        assert step == int(np.sum(impacts <= t_ns / 1e9 + 1e-9)), (t_ns, step, text)
    assert len({step for _, step, _ in rows}) > 1  # not every row on one step


def test_foxglove_layout_names_only_what_recordings_hold(recorded, tmp_path):
    """Every topic and field the shipped layout shows exists in a recording (decoded with its own schema)."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out = tmp_path / "layout.json"
    r = walkover("foxglove-layout", "-o", str(out))
    assert r.returncode == 0, r.stderr
    layout = json.loads(out.read_text())
    wanted = {}  # topic -> fields
    for cfg in layout["configById"].values():
        paths = [p["value"] for p in cfg.get("paths", [])] + ([cfg["xAxisPath"]["value"]] if "xAxisPath" in cfg else [])
        for path in paths:
            topic, field = path.split(".", 1)
            wanted.setdefault(topic, set()).add(field)
        for key in ("topicPath", "topicToRender"):
            if key in cfg:
                wanted.setdefault(cfg[key], set())
        for layer in cfg.get("layers", {}).values():
            if layer.get("sourceType") == "topic":
                wanted.setdefault(layer["topic"], set())
    assert {"/walker/state", "/walker/impact", "/log", "/robot_description"} <= set(wanted)
    seen, decode = {}, DecoderFactory()
    with open(recorded[0], "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            if channel.topic not in seen:  # the URDF is a CDR string: present, with no fields to check
                dec = decode.decoder_for(channel.message_encoding, schema)
                seen[channel.topic] = dec(message.data) if dec else None
    for topic, fields in wanted.items():
        assert topic in seen, topic
        for f in fields:
            assert f in seen[topic].DESCRIPTOR.fields_by_name, (topic, f)
    panels = {pid.split("!")[0] for pid in layout["configById"]}
    assert {"3D", "Plot", "RosOut", "RawMessages"} <= panels
    ids = json.dumps(layout["layout"])
    assert all(pid in ids for pid in layout["configById"])  # every configured panel is placed in the layout


def test_reading_two_recordings_decodes_each_with_its_own_schemas(recorded, tmp_path, gait_j1):
    """Schema ids are per file: a recording whose /log channel came first must not be decoded with the
    schemas of one read before it."""
    other = str(tmp_path / "log_first.mcap")
    with Recorder(other, gait_j1, gait_j1.params, {}) as rec:
        rec.log(0.0, "written before any sample")
        run(gait_j1, steps=1, observers=[rec])
    first, second = read_recording(recorded[0]), read_recording(other)
    assert [text for _, _, text in second.logs][0] == "written before any sample"
    assert len(second.impacts) == 1 and second.impacts[0].step == 1
    assert np.array_equal(read_recording(recorded[0]).samples["theta_dot"], first.samples["theta_dot"])


def test_two_runs_replay_side_by_side_each_under_its_own_root(recorded, tmp_path, gait_j2):
    path, _, res, _, _ = recorded
    other = str(tmp_path / "j2.mcap")
    with Recorder(other, gait_j2, gait_j2.params, {"contact": "friction", "mu": 0.6}) as rec:
        res2 = run(gait_j2, steps=3, observers=[rec])
    rrd = str(tmp_path / "cmp.rrd")
    r = walkover("replay", path, other, "--labels", "J1,J2", "--save", rrd)
    assert r.returncode == 0, r.stderr
    ents = _rrd_entities(rrd)
    assert np.allclose(_scalars(ents["/runs/1/plots/theta_dot/theta_dot"]), res.theta_dot, rtol=0, atol=1e-12)
    assert np.allclose(_scalars(ents["/runs/2/plots/theta_dot/theta_dot"]), res2.theta_dot, rtol=0, atol=1e-12)
    for root in ("/runs/1", "/runs/2"):
        assert f"{root}/robot/world/legs" in ents and f"{root}/phase/predicted" in ents and f"{root}/events" in ents
    # the friction limit is drawn for the run on frictional settings only, at its mu
    assert "/runs/1/plots/friction_ratio/mu" not in ents
    assert set(_scalars(ents["/runs/2/plots/friction_ratio/mu"])) == {0.6}
    bad = walkover("replay", path, "--labels", "a,b", "--save", str(tmp_path / "x.rrd"))
    assert bad.returncode == 2 and "one non-empty label per recording" in bad.stderr
    assert not (tmp_path / "x.rrd").exists()
