"""Protobuf messages of a walkover recording, built at runtime from a FileDescriptorProto (no protoc).

Foxglove's own schemas carry the frame transforms and the event log; these carry the rest.
"""
from __future__ import annotations

import functools

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

_D = descriptor_pb2.FieldDescriptorProto
MESSAGES = {
    # one physics sample in the controller's (stance, swing) coordinates
    "Sample": [("step", _D.TYPE_INT32), ("stance", _D.TYPE_INT32), ("theta", _D.TYPE_DOUBLE),
               ("theta_dot", _D.TYPE_DOUBLE), ("q1", _D.TYPE_DOUBLE), ("q2", _D.TYPE_DOUBLE),
               ("qd1", _D.TYPE_DOUBLE), ("qd2", _D.TYPE_DOUBLE), ("tau", _D.TYPE_DOUBLE), ("h", _D.TYPE_DOUBLE),
               ("hdot", _D.TYPE_DOUBLE), ("grf_tangential", _D.TYPE_DOUBLE), ("grf_normal", _D.TYPE_DOUBLE),
               ("friction_ratio", _D.TYPE_DOUBLE), ("hip_x", _D.TYPE_DOUBLE), ("hip_z", _D.TYPE_DOUBLE),
               ("swing_x", _D.TYPE_DOUBLE), ("swing_z", _D.TYPE_DOUBLE), ("stance_x", _D.TYPE_DOUBLE)],
    "Impact": [("step", _D.TYPE_INT32), ("time", _D.TYPE_DOUBLE), ("q_minus", _D.TYPE_DOUBLE, True),
               ("qd_minus", _D.TYPE_DOUBLE, True), ("q_plus", _D.TYPE_DOUBLE, True), ("qd_plus", _D.TYPE_DOUBLE, True),
               ("impulse_tangential", _D.TYPE_DOUBLE), ("impulse_normal", _D.TYPE_DOUBLE),
               ("theta_dot_minus", _D.TYPE_DOUBLE), ("h_plus", _D.TYPE_DOUBLE), ("hdot_plus", _D.TYPE_DOUBLE),
               ("trailing_foot_vz", _D.TYPE_DOUBLE), ("predicted_qd_plus", _D.TYPE_DOUBLE, True),
               ("foot_drift", _D.TYPE_DOUBLE), ("grf_min_normal", _D.TYPE_DOUBLE), ("grf_max_ratio", _D.TYPE_DOUBLE),
               ("max_abs_h", _D.TYPE_DOUBLE), ("stance_before", _D.TYPE_INT32), ("stance_lift", _D.TYPE_DOUBLE),
               ("contact_lost", _D.TYPE_DOUBLE)],
    "Disturbance": [("fx", _D.TYPE_DOUBLE), ("fz", _D.TYPE_DOUBLE), ("start", _D.TYPE_DOUBLE),
                    ("duration", _D.TYPE_DOUBLE), ("body", _D.TYPE_STRING), ("active", _D.TYPE_BOOL)],
}


@functools.cache
def message_classes() -> dict:
    fdp = descriptor_pb2.FileDescriptorProto(name="walkover.proto", package="walkover", syntax="proto3")
    for name, fields in MESSAGES.items():
        msg = fdp.message_type.add(name=name)
        for number, spec in enumerate(fields, 1):
            fname, ftype = spec[0], spec[1]
            label = _D.LABEL_REPEATED if len(spec) > 2 else _D.LABEL_OPTIONAL
            msg.field.add(name=fname, number=number, type=ftype, label=label)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return {name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"walkover.{name}")) for name in MESSAGES}
