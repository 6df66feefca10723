"""The Rust serde mirrors of the custom messages produce rclpy's bytes (padding excepted).
The Rust side (tests/wire.rs, run by cargo test first) wrote target/wire/."""

import json
from pathlib import Path

from rclpy.serialization import serialize_message, deserialize_message
from particle_sim_msgs.msg import SimStats, SimParams

WIRE = Path(__file__).resolve().parents[2] / "target" / "wire"
SIZES = {"int32": 4, "uint32": 4, "float": 4, "double": 8, "uint64": 8, "int64": 8, "uint8": 1, "octet": 1, "boolean": 1}


def fill(msg, values):
    for name, v in values.items():
        if isinstance(v, dict):
            fill(getattr(msg, name), v)
        else:
            setattr(msg, name, v)
    return msg


def value_bytes(msg, off=0, out=None):
    """Offsets (into the CDR body) of the bytes that hold values; the rest is padding."""
    out = set() if out is None else out
    for name, ty in msg.get_fields_and_field_types().items():
        v = getattr(msg, name)
        if ty == "string":
            off += (-off) % 4
            n = len(v.encode()) + 1
            out.update(range(off, off + 4 + n))
            off += 4 + n
        elif ty in SIZES:
            s = SIZES[ty]
            off += (-off) % s
            out.update(range(off, off + s))
            off += s
        else:
            off, _ = value_bytes(v, off, out)
    return off, out


def check(ty, key):
    rust = (WIRE / f"{ty.__name__}.bin").read_bytes()
    msg = fill(ty(), json.loads((WIRE / "samples.json").read_text())[key])
    py = serialize_message(msg)
    assert len(rust) == len(py), (len(rust), len(py))
    _, values = value_bytes(msg)
    assert rust[:4] == py[:4], "encapsulation header"
    diff = [i for i in range(4, len(py)) if rust[i] != py[i]]
    assert all((i - 4) not in values for i in diff), f"value bytes differ at {diff}"
    assert deserialize_message(rust, ty) == msg


def test_sim_stats_bytes():
    check(SimStats, "SimStats")


def test_sim_params_bytes():
    check(SimParams, "SimParams")


def test_a_packed_cloud_decodes_in_rclpy():
    """The node's clouds are packed in place (header and stamp written before the engine packs
    the points): rclpy reads the bytes tests/wire.rs wrote as the PointCloud2 it means."""
    import struct
    from sensor_msgs.msg import PointCloud2

    msg = deserialize_message((WIRE / "PackedCloud.bin").read_bytes(), PointCloud2)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (12, 345_678, "world")
    assert (msg.height, msg.width, msg.point_step, msg.row_step, msg.is_dense) == (1, 5, 32, 160, True)
    assert [f.name for f in msg.fields] == ["x", "y", "z", "speed", "rgb", "vx", "vy", "vz"]
    data = bytes(msg.data)
    points = [struct.unpack_from("<8f", data, 32 * i) for i in range(5)]
    got = [tuple(round(p[k], 6) for k in (0, 1, 2, 6, 7)) for p in points]
    assert got == [(i, -0.5 * i, 0.25, round(0.1 * i, 6), -1.0) for i in range(5)]
    assert [round(p[3], 6) for p in points] == [round((0.01 * i * i + 1) ** 0.5, 6) for i in range(5)], "speed"
