#!/usr/bin/env python3
"""Reads bbsea episode files with the independent `mcap` Python reader and checks every
Foxglove-schema message against the official protobuf schemas (foxglove-schemas-protobuf):
the schema each file declares must match the official message descriptor field for field, and
every message must decode with the official class. Prints one line per file; exits 1 on any
failure. Usage: validate_mcap.py FILE_OR_DIR..."""
import json
import pathlib
import sys

from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

OFFICIAL = {c.DESCRIPTOR.full_name: c for c in (CameraCalibration, FrameTransform, JointStates, RawImage)}


def fields(desc_proto):
    return sorted((f.name, f.number, f.type, f.label, f.type_name.lstrip(".")) for f in desc_proto.field)


def declared_fields(schema):
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    package_name = schema.name.rsplit(".", 1)
    for fd in fds.file:
        for m in fd.message_type:
            if f"{fd.package}.{m.name}" == schema.name:
                return fields(m)
    raise ValueError(f"schema {schema.name}: message not in its own descriptor set ({package_name})")


def check(path):
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("no summary section")
        for schema in summary.schemas.values():
            if schema.name in OFFICIAL:
                official = descriptor_pb2.DescriptorProto()
                OFFICIAL[schema.name].DESCRIPTOR.CopyToProto(official)
                if declared_fields(schema) != fields(official):
                    raise ValueError(f"schema {schema.name} differs from the official one")
        meta = [m for m in reader.iter_metadata() if m.name == "bbsea.episode"]
        if len(meta) != 1:
            raise ValueError("no bbsea.episode metadata")
        episode = json.loads(meta[0].metadata["json"])
        steps = 0
        for schema, channel, message in reader.iter_messages():
            if schema.name in OFFICIAL:
                msg = OFFICIAL[schema.name].FromString(message.data)
                if schema.name == "foxglove.RawImage":
                    bpp = {"rgb8": 3, "32FC1": 4}[msg.encoding]
                    if msg.step != bpp * msg.width or len(msg.data) != msg.step * msg.height:
                        raise ValueError(f"{channel.topic}: image size does not match its step")
            elif schema.name == "bbsea.Step":
                step = json.loads(message.data)
                if len(step["q"]) != 6 or len(step["action"]) != 10:
                    raise ValueError("a step without 6 joints or a 10-D action")
                steps += 1
            elif schema.name == "bbsea.Episode":
                if json.loads(message.data)["task"] != episode["task"]:
                    raise ValueError("the /bbsea/episode message names another task than the metadata")
            else:
                raise ValueError(f"unknown schema {schema.name}")
            counts[schema.name] = counts.get(schema.name, 0) + 1
    return episode, steps, counts


def main(args):
    files = []
    for a in args:
        p = pathlib.Path(a)
        files.extend(sorted(p.rglob("*.mcap")) if p.is_dir() else [p])
    if not files:
        print("no .mcap files", file=sys.stderr)
        return 1
    bad = 0
    for f in files:
        try:
            episode, steps, counts = check(f)
            print(f"ok {f}: task '{episode['task']}', seed {episode['seed']}, {steps} steps, " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        except Exception as e:  # noqa: BLE001 - report every failure by file
            bad += 1
            print(f"FAIL {f}: {e}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
