"""Every run as an MCAP file: written while the run goes, finished on errors, Ctrl-C and SIGTERM.

Topics: /walker/state (walkover.Sample), /walker/impact (walkover.Impact), /walker/disturbance,
/tf (foxglove.FrameTransforms of the two legs), /log (foxglove.Log), /robot_description (a URDF
as std_msgs/msg/String, so rerun and Foxglove draw the robot from the file alone). Log time is
simulation time from zero; the wall-clock start is in the metadata. Small chunks bound the loss
of a killed writer to about 0.1 s of simulation.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import struct
import time
from dataclasses import dataclass, field

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema

from walkover._version import __version__
from walkover.common.files import regular_file
from walkover.common.values import InvalidArgument, json_safe
from walkover.physics.values import SAMPLE_FIELDS
from walkover.recording.schemas import encode_rows, message_classes, to_message
from walkover.theory.model import other_leg

CHUNK_BYTES = 8 * 1024  # ~0.07 s of simulation at the default sampling (measured 0.148 s at 16 KiB)
TF_EVERY = 5  # frame transforms every 5th sample (100 Hz at the defaults)
NS = 1_000_000_000


class RecordingError(InvalidArgument):
    """A recording that cannot be read (the message says what is wrong)."""


def urdf(params) -> str:
    """The walker as URDF: links leg1, leg2 (capsule-like cylinders); /tf drives them."""
    l, r = params.l, 0.02

    def link(name, rgba):
        return (f'<link name="{name}"><visual><origin xyz="{l / 2} 0 0" rpy="0 1.5707963 0"/>'
                f'<geometry><cylinder radius="{r}" length="{l}"/></geometry>'
                f'<material name="{name}_m"><color rgba="{rgba}"/></material></visual></link>')

    return (f'<?xml version="1.0"?><robot name="walking_acrobot"><link name="world"/>{link("leg1", "0.15 0.35 0.8 1")}'
            f'{link("leg2", "0.1 0.1 0.1 1")}'
            '<joint name="root" type="floating"><parent link="world"/><child link="leg1"/></joint>'
            '<joint name="q2" type="continuous"><parent link="leg1"/><child link="leg2"/>'
            f'<origin xyz="{l} 0 0"/><axis xyz="0 -1 0"/></joint></robot>')


def _cdr_string(text: str) -> bytes:
    """std_msgs/msg/String in CDR: encapsulation header, length with terminator, bytes."""
    raw = text.encode() + b"\x00"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(raw)) + raw


def _meta(d: dict) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(json_safe(v), allow_nan=False) for k, v in d.items()}


def _quat_y(angle: float):
    """Quaternion of a rotation by `angle` about -y (the hinges' axis)."""
    return (math.cos(angle / 2), 0.0, -math.sin(angle / 2), 0.0)


@dataclass
class Recorder:
    """Streams a run into an MCAP file; use as a context manager so it is always finished."""

    path: str
    gait: object
    robot: object
    settings: dict = field(default_factory=dict)
    command: str = ""

    def __post_init__(self):
        self._fh = open(self.path, "wb")  # the folder is the caller's: outputs are planned before a run
        self._w = McapWriter(self._fh, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD, enable_crcs=True)
        self._w.start(profile="", library=f"walkover {__version__}")
        self._cls = message_classes()
        self._channels = {}
        self._finished = False
        self.counts = {"/walker/state": 0, "/walker/impact": 0, "/tf": 0, "/log": 0, "/walker/disturbance": 0}
        self._n = 0
        self._old_term = None
        self._describe()

    def _describe(self) -> None:
        """Metadata, the gait file and the robot's description, before the first message."""
        a = self.robot.slope
        self._cs = (math.cos(a), math.sin(a))
        self._header({}, {"robot_params": self.robot.to_dict(), "gait_params": self.gait.params.to_dict()},
                     urdf(self.robot))

    def _header(self, run: dict, metadata: dict, description: str) -> None:
        """The records every recording starts with: who wrote it (with `run`), `metadata`, the settings, the
        prediction, the gait file and the robot's URDF on /robot_description."""
        self._w.add_metadata("walkover", _meta({
            "version": __version__, "command": self.command, "wall_clock_start": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "gait": getattr(self.gait, "name", ""), **run, "time": "simulation time from 0, nanoseconds"}))
        for name, values in metadata.items():
            self._w.add_metadata(name, _meta(values))
        self._w.add_metadata("settings", _meta(self.settings))
        self._w.add_metadata("prediction", _meta({k: getattr(self.gait, k) for k in
                                                  ("theta_dot_b", "eigenvalue", "period", "delta", "theta_b")}))
        self._w.add_attachment(create_time=time.time_ns(), log_time=0, name="gait.json", media_type="application/json",
                               data=json.dumps(self.gait.to_dict()).encode())
        sid = self._w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        ch = self._w.register_channel("/robot_description", "cdr", sid)
        self._w.add_message(ch, log_time=0, data=_cdr_string(description), publish_time=0)

    # --- plumbing ---
    def _channel(self, topic: str, cls) -> int:
        if topic not in self._channels:
            sid = register_schema(self._w, cls)
            self._channels[topic] = self._w.register_channel(topic, "protobuf", sid)
        return self._channels[topic]

    def _write(self, topic: str, msg, t: float) -> None:
        self._add(self._channel(topic, type(msg)), topic, msg.SerializeToString(), int(round(t * NS)))

    def _add(self, channel: int, topic: str, data: bytes, ns: int) -> None:
        self._w.add_message(channel, log_time=ns, data=data, publish_time=ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def log(self, t: float, text: str, level: int = Log.INFO) -> None:
        msg = Log(message=text, level=level, name="walkover")
        msg.timestamp.FromNanoseconds(int(round(t * NS)))
        self._write("/log", msg, t)

    # --- the runner's observer interface ---
    def samples(self, block) -> None:
        """A block of samples on /walker/state, and every TF_EVERY-th of them on /tf, each /tf after its sample."""
        col = block.columns
        state = self._channel("/walker/state", self._cls["Sample"])
        times = np.round(col["t"] * NS).astype(np.int64).tolist()
        first = -self._n % TF_EVERY
        tf = iter(self._tf_rows(col, slice(first, None, TF_EVERY)))
        for i, (ns, data) in enumerate(zip(times, encode_rows("Sample", col))):
            self._add(state, "/walker/state", data, ns)
            if i % TF_EVERY == first:
                self._tf(ns, *next(tf))
        self._n += len(times)

    def _tf_rows(self, col, rows: slice):
        """(leg 1's absolute angle, the hip angle, leg 1's root) of those rows, from the (stance, swing)
        configuration: where leg 2 stands, relabelled, with leg 1's root at the swing foot."""
        q1, q2, stance = col["q1"][rows], col["q2"][rows], col["stance"][rows]
        a1, rel, _, _ = other_leg(q1, q2, 0.0, 0.0)
        two = stance != 1
        a1, rel = np.where(two, a1, q1), np.where(two, rel, q2)
        x = np.where(two, col["swing_x"][rows], col["stance_x"][rows])
        z = np.where(two, col["swing_z"][rows], col["stance_z"][rows])
        return zip(a1.tolist(), rel.tolist(), x.tolist(), z.tolist())

    def _tf(self, ns: int, a1: float, rel: float, x: float, z: float) -> None:
        """world -> leg1 -> leg2 frames: leg 1 at absolute angle a1 from its root (x, z), leg 2 at rel from it."""
        c, s = self._cs
        l = self.robot.l
        wx, wz = c * x - s * z, s * x + c * z
        slope = math.atan2(s, c)
        msg = FrameTransforms()
        for parent, child, xyz, ang in (("world", "leg1", (wx, 0.0, wz), a1 + slope), ("leg1", "leg2", (l, 0.0, 0.0), rel)):
            tr = FrameTransform(parent_frame_id=parent, child_frame_id=child)
            tr.timestamp.FromNanoseconds(ns)
            tr.translation.x, tr.translation.y, tr.translation.z = xyz
            w_, x_, y_, z_ = _quat_y(ang)
            tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z = w_, x_, y_, z_
            msg.transforms.append(tr)
        self._add(self._channel("/tf", FrameTransforms), "/tf", msg.SerializeToString(), ns)

    def impact(self, imp) -> None:
        self._write("/walker/impact", to_message("Impact", imp), imp.time)
        self.log(imp.time, f"impact {imp.step}: theta_dot- = {imp.theta_dot_minus:.4f} rad/s, "
                           f"impulse (t, n) = ({imp.impulse[0]:.3f}, {imp.impulse[1]:.3f}) N s")

    def disturbance(self, push, active: bool, t: float) -> None:
        msg = self._cls["Disturbance"](fx=push.force[0], fz=push.force[1], start=push.start, duration=push.duration,
                                       body=push.body, active=active)
        self._write("/walker/disturbance", msg, t)
        self.log(t, f"push {'starts' if active else 'ends'}: force {tuple(push.force)} N on the {push.body}",
                 Log.WARNING)

    def event(self, t: float, text: str, level: str = "info") -> None:
        self.log(t, text, {"info": Log.INFO, "warning": Log.WARNING, "error": Log.ERROR}[level])

    def result(self, summary: dict) -> None:
        """The run's verdict, written last (a file without it did not finish its run)."""
        self._w.add_metadata("result", _meta(summary))

    # --- lifetime ---
    def finish(self) -> None:
        if not self._finished:
            self._finished = True
            try:
                self._w.finish()
            finally:
                self._fh.close()

    def __enter__(self):
        def on_term(signum, frame):
            raise SystemExit(128 + signum)

        with contextlib.suppress(ValueError):  # not in the main thread: leave SIGTERM alone
            self._old_term = signal.signal(signal.SIGTERM, on_term)
        return self

    def __exit__(self, *exc):
        self.finish()
        if self._old_term is not None:
            signal.signal(signal.SIGTERM, self._old_term)
        return False


class BipedRecorder(Recorder):
    """A planar biped's walk (physics.biped.walk_biped's observer): /walker/biped_state and /walker/impact
    messages, /tf with every link's pose in the world and a URDF of MuJoCo's capsules for Foxglove's 3D panel.
    `robot` is the robot's name; `gait` its BipedGait."""

    def _describe(self) -> None:
        from walkover.recording.biped_geometry import capsule_frames

        self._frames = capsule_frames(self.robot)
        self.counts = {"/walker/biped_state": 0, "/walker/impact": 0, "/tf": 0, "/log": 0, "/walker/disturbance": 0}
        self._header({"robot": self.robot}, {}, self._frames.urdf())

    def sample(self, smp) -> None:
        self._write("/walker/biped_state", to_message("BipedSample", smp), smp.t)
        if self._n % TF_EVERY == 0:
            msg = FrameTransforms()
            ns = int(round(smp.t * NS))
            for name, pos, quat in self._frames.poses((smp.root_x, smp.root_z), smp.q):
                tr = FrameTransform(parent_frame_id="world", child_frame_id=name)
                tr.timestamp.FromNanoseconds(ns)
                tr.translation.x, tr.translation.y, tr.translation.z = (float(v) for v in pos)
                tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z = (float(v) for v in quat)
                msg.transforms.append(tr)
            self._write("/tf", msg, smp.t)
        self._n += 1

    def impact(self, imp) -> None:
        self._write("/walker/impact", to_message("BipedImpact", imp), imp.time)
        self.log(imp.time, f"impact {imp.step}: theta_dot- = {imp.theta_dot_minus:.5f} rad/s, peak |h| "
                           f"{imp.max_abs_h:.2e} rad")


def default_path(gait_name: str, folder: str = "recordings") -> str:
    return os.path.join(folder, f"{gait_name or 'gait'}-{time.strftime('%Y%m%d-%H%M%S')}.mcap")


__all__ = ["Recorder", "BipedRecorder", "RecordingError", "default_path", "urdf", "read_recording", "recording_info"]


# --- reading ---------------------------------------------------------------------------------

MESSAGE_SAMPLE_FIELDS = [f for f in SAMPLE_FIELDS if f != "t"]


@dataclass
class Recording:
    """A recording read back: samples as arrays, impacts, metadata and attachments."""

    path: str
    samples: dict  # field name -> array, plus "t"
    impacts: list
    disturbances: list
    logs: list  # (t, level, text)
    metadata: dict  # name -> dict (values JSON-decoded where possible)
    attachments: dict  # name -> bytes
    counts: dict  # topic -> messages
    robot_description: str = ""
    biped_samples: list = field(default_factory=list)  # (t, BipedSample message) of a biped's walk

    @property
    def robot(self) -> str:
        """The biped a BipedRecorder walked, or "acrobot" for the walkover's recordings."""
        return self.metadata.get("walkover", {}).get("robot") or "acrobot"

    @property
    def biped(self) -> bool:
        """Whether a BipedRecorder wrote it (the acrobot's compass gait too), rather than the walkover's run."""
        return "robot" in self.metadata.get("walkover", {})

    def gait(self):
        """The attached gait file as a Gait (a BipedGait for a biped's walk)."""
        from walkover.gait.biped import BipedGait
        from walkover.gait.gait import Gait

        if "gait.json" not in self.attachments:
            raise RecordingError(f"{self.path}: no gait attachment")
        d = json.loads(self.attachments["gait.json"])
        return (BipedGait if self.biped else Gait).from_dict(d)

    def biped_run(self):
        """A biped recording as the walk it recorded (physics.biped.BipedRun), for its review."""
        from walkover.physics.biped import BipedRun

        checks = {c["name"]: c for c in self.metadata.get("result", {}).get("checks", [])}
        walked = checks.get("walked all steps", {"passed": True})
        return BipedRun(self.robot, len(self.impacts), list(self.impacts), fell=not walked["passed"],
                        fall_reason="" if walked["passed"] else "the recorded run did not walk all its steps",
                        t=[t for t, _ in self.biped_samples], q=[np.asarray(m.q) for _, m in self.biped_samples],
                        root=[(m.root_x, m.root_z) for _, m in self.biped_samples])


def _decode_meta(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        try:
            out[k] = json.loads(v)
        except (TypeError, ValueError):
            out[k] = v
    return out


def checked_recording_file(path: str) -> None:
    """A readable regular file that starts like an MCAP file; RecordingError saying what it is otherwise."""
    regular_file(path, RecordingError)
    if os.path.getsize(path) == 0:
        raise RecordingError(f"{path}: the file is empty")
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as e:
        raise RecordingError(f"{path}: cannot read it ({e.strerror})") from None
    if head != b"\x89MCAP0\r\n":
        raise RecordingError(f"{path}: not an MCAP file (bad magic bytes); walkover records with 'validate --record'")


def read_recording(path: str, validate_crcs: bool = True) -> Recording:
    """Read every record with CRC validation; a file without footer gets a hint to recover it."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    checked_recording_file(path)
    samples = {k: [] for k in SAMPLE_FIELDS}
    impacts, disturbances, logs, counts, biped = [], [], [], {}, []
    desc = ""
    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh, validate_crcs=validate_crcs, decoder_factories=[DecoderFactory()])
            meta = {m.name: _decode_meta(m.metadata) for m in reader.iter_metadata()}
            atts = {a.name: a.data for a in reader.iter_attachments()}
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                topic = channel.topic
                counts[topic] = counts.get(topic, 0) + 1
                t = message.log_time / NS
                if topic == "/robot_description":
                    desc = message.data[8:].rstrip(b"\x00").decode()
                    continue
                dec = _decoder(schema)
                if dec is None:
                    continue
                msg = dec(message.data)
                if topic == "/walker/state":
                    samples["t"].append(t)
                    for k in MESSAGE_SAMPLE_FIELDS:
                        samples[k].append(getattr(msg, k, math.nan))  # older files lack newer fields
                elif topic == "/walker/biped_state":
                    biped.append((t, msg))
                elif topic == "/walker/impact":
                    impacts.append(msg)
                elif topic == "/walker/disturbance":
                    disturbances.append((t, msg))
                elif topic == "/log":
                    logs.append((t, msg.level, msg.message))
    except (McapError, EOFError, OSError, struct.error, ValueError, KeyError, IndexError) as e:
        raise RecordingError(f"{path}: cannot read it as a complete MCAP recording ({type(e).__name__}: {e}); "
                             f"if the writer was killed, salvage it with 'walkover recover {path} -o FIXED.mcap'") from None
    arr = {k: np.asarray(v, dtype=float) for k, v in samples.items()}
    return Recording(path, arr, impacts, disturbances, logs, meta, atts, counts, desc, biped)


_DECODERS: dict = {}


def _decoder(schema):
    """Protobuf class for a schema, from its embedded FileDescriptorSet."""
    if schema is None or schema.encoding != "protobuf":
        return None
    key = (schema.name, schema.data)  # a schema id is only unique within one file
    if key not in _DECODERS:
        from mcap_protobuf.decoder import DecoderFactory

        _DECODERS[key] = DecoderFactory().decoder_for("protobuf", schema)
    return _DECODERS[key]


def recording_info(path: str) -> dict:
    """What is in a recording, from its summary section (without reading every message)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    checked_recording_file(path)
    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is None:
                raise RecordingError(f"{path}: no summary (the writer did not finish); "
                                     f"salvage it with 'walkover recover {path} -o FIXED.mcap'")
            meta = {m.name: _decode_meta(m.metadata) for m in reader.iter_metadata()}
            atts = [a.name for a in reader.iter_attachments()]
    except (McapError, EOFError, OSError, struct.error, ValueError, KeyError, IndexError) as e:
        raise RecordingError(f"{path}: not a readable MCAP file ({type(e).__name__}: {e}); "
                             f"if the writer was killed, try 'walkover recover {path} -o FIXED.mcap'") from None
    st = summary.statistics
    topics = {summary.channels[cid].topic: n for cid, n in (st.channel_message_counts or {}).items()}
    result = meta.get("result", {})
    return {
        "file": path,
        "gait": meta.get("walkover", {}).get("gait"),
        "version": meta.get("walkover", {}).get("version"),
        "wall_clock_start": meta.get("walkover", {}).get("wall_clock_start"),
        "command": meta.get("walkover", {}).get("command"),
        "robot": meta.get("walkover", {}).get("robot") or "acrobot",
        "biped": "robot" in meta.get("walkover", {}),
        "robot_params": meta.get("robot_params"),
        "settings": meta.get("settings"),
        "prediction": meta.get("prediction"),
        "duration_s": (st.message_end_time - st.message_start_time) / NS if st.message_count else 0.0,
        "messages": st.message_count,
        "topics": topics,
        "steps": topics.get("/walker/impact", 0),
        "attachments": atts,
        "finished_run": bool(result),
        "checks_passed": result.get("passed") if result else None,
        "result": result,
    }
