"""Protobuf messages of a walkover recording, made from the physics layer's dataclasses at runtime (no protoc).

`walkover.Sample` and `walkover.Impact` have one field per dataclass field (arrays become repeated
doubles), so the runner's values, the file and the review cannot drift apart. Foxglove's own
schemas carry the frame transforms and the event log.
"""
from __future__ import annotations

import dataclasses
import functools
import operator

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from walkover.physics.values import BipedImpact, BipedSample, Impact, Sample

_D = descriptor_pb2.FieldDescriptorProto
_TYPES = {"int": (_D.TYPE_INT32, False), "float": (_D.TYPE_DOUBLE, False), "np.ndarray": (_D.TYPE_DOUBLE, True),
          "str": (_D.TYPE_STRING, False), "bool": (_D.TYPE_BOOL, False)}
# log time carries a sample's t
SKIP = {"Sample": {"t"}, "Impact": set(), "BipedSample": {"t"}, "BipedImpact": set()}
DATACLASSES = {"Sample": Sample, "Impact": Impact, "BipedSample": BipedSample, "BipedImpact": BipedImpact}
DISTURBANCE = [("fx", "float"), ("fz", "float"), ("start", "float"), ("duration", "float"), ("body", "str"),
               ("active", "bool")]


def message_fields(name: str) -> list[tuple[str, str]]:
    """(field, type name) of a message, in field-number order."""
    if name == "Disturbance":
        return DISTURBANCE
    cls = DATACLASSES[name]
    return [(f.name, f.type) for f in dataclasses.fields(cls) if f.name not in SKIP[name]]


@functools.cache
def message_classes() -> dict:
    fdp = descriptor_pb2.FileDescriptorProto(name="walkover.proto", package="walkover", syntax="proto3")
    names = ("Sample", "Impact", "Disturbance", "BipedSample", "BipedImpact")
    for name in names:
        msg = fdp.message_type.add(name=name)
        for number, (fname, tname) in enumerate(message_fields(name), 1):
            ftype, repeated = _TYPES[tname]
            msg.field.add(name=fname, number=number, type=ftype,
                          label=_D.LABEL_REPEATED if repeated else _D.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return {n: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"walkover.{n}")) for n in names}


@functools.cache
def _plan(name: str):
    """What to_message needs of a message, looked up once: its class, field names, readers and array fields."""
    fields = message_fields(name)
    names = tuple(f for f, _ in fields)
    return message_classes()[name], names, operator.attrgetter(*names), {f for f, t in fields if t == "np.ndarray"}


@functools.cache
def _row_plan(name: str):
    """How encode_rows writes a message: its scalar double fields' names, a numpy record of (tag, value) pairs
    for them, and its integer fields' names. The tags are protobuf's own (a message with one field set,
    less its 8 value bytes)."""
    cls = message_classes()[name]
    doubles, integers, layout, tags = [], [], [], {}
    for field, tname in message_fields(name):
        if tname not in ("float", "int"):
            raise ValueError(f"{name}.{field} is not a scalar double or int32: encode it with to_message")
        if tname == "int":
            integers.append(field)
            continue
        tags[field] = cls(**{field: 1.0}).SerializeToString()[:-8]
        doubles.append(field)
        layout += [(f"tag_{field}", f"V{len(tags[field])}"), (field, "<f8")]
    return cls, doubles, np.dtype(layout), tags, integers


def encode_rows(name: str, columns: dict) -> list[bytes]:
    """Row i of `columns` (field -> array) as the serialized message `name`, for a message of scalar double and
    int32 fields: the doubles packed by numpy, the integers serialized by protobuf in front of them (a message's
    encodings concatenate into one message). The bytes parse to the message to_message makes of the same row."""
    cls, doubles, record, tags, integers = _row_plan(name)
    n = len(columns[doubles[0]])
    packed = np.empty(n, record)
    for f in doubles:
        packed[f"tag_{f}"] = tags[f]
        packed[f] = columns[f]
    raw, width = packed.tobytes(), record.itemsize
    heads: dict = {}
    keys = list(zip(*(np.asarray(columns[f]).tolist() for f in integers))) if integers else [()] * n
    out = []
    for i, key in enumerate(keys):
        head = heads.get(key)
        if head is None:
            head = heads[key] = cls(**dict(zip(integers, key))).SerializeToString()
        out.append(head + raw[i * width:(i + 1) * width])
    return out


def to_message(name: str, value):
    """A Sample or Impact dataclass as its protobuf message."""
    cls, names, read, arrays = _plan(name)
    kw = dict(zip(names, read(value)))
    for f in arrays:
        kw[f] = [float(x) for x in np.asarray(kw[f]).reshape(-1)]
    return cls(**kw)
