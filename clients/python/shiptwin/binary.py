"""Decoder of the binary telemetry frame of the WebSocket subprotocol `shiptwin.bin.v1`
(docs/api.md, "Binary telemetry frames"): little-endian, header, id, zero padding to a multiple
of 8, seq, tick_wall_unix_ns, then N = 20 float64 values in FIELDS order."""
import struct
from typing import Any, Dict

SUBPROTOCOL = "shiptwin.bin.v1"
JSON_SUBPROTOCOL = "shiptwin.json.v1"
FIELDS = ("t_s", "phi_deg", "p_deg_s", "psi_deg", "r_deg_s", "v_mps", "psi_d_deg", "delta_cmd_deg",
          "delta_deg", "fin_force_cmd_n", "fin_force_n", "fin_angle_deg", "w_rudder_deg", "w_fin_n",
          "s1", "s2", "eta", "phi_shadow_deg", "rsr_roll_pct", "rsr_roll_rate_pct")
STATUSES = ("running", "paused", "faulted")


class FrameError(ValueError):
    """A binary message that is not a version-1 telemetry frame."""


def decode_frame(b: bytes) -> Dict[str, Any]:
    """-> a dict shaped like the JSON telemetry frame (`type`, `twin`, `seq`, `tick_wall_unix_ns`,
    `status` and the 20 values; NaN/inf stay floats where JSON writes null)."""
    if len(b) < 8:
        raise FrameError(f"binary frame of {len(b)} bytes is too short")
    magic, version, kind, status, n, l = struct.unpack_from("<BBBBHB", b, 0)
    if magic != 0x53:
        raise FrameError(f"bad magic 0x{magic:02x}")
    if version != 1 or kind != 1:
        raise FrameError(f"unsupported frame version {version} type {kind}")
    if n != len(FIELDS):
        raise FrameError(f"version 1 has {len(FIELDS)} values, frame says {n}")
    h = (7 + l + 7) // 8 * 8
    if len(b) != h + 16 + 8 * n:
        raise FrameError(f"frame of {len(b)} bytes, layout needs {h + 16 + 8 * n}")
    if status >= len(STATUSES):
        raise FrameError(f"bad status {status}")
    seq, tick_wall_unix_ns = struct.unpack_from("<Qq", b, h)
    frame = {"type": "telemetry", "twin": b[7:7 + l].decode("ascii"), "seq": seq,
             "tick_wall_unix_ns": tick_wall_unix_ns, "status": STATUSES[status]}
    frame.update(zip(FIELDS, struct.unpack_from(f"<{n}d", b, h + 16)))
    return frame


def encode_frame(frame: Dict[str, Any]) -> bytes:
    """The inverse of decode_frame (for tests and fakes): None values encode as NaN."""
    twin = frame["twin"].encode("ascii")
    h = (7 + len(twin) + 7) // 8 * 8
    head = struct.pack("<BBBBHB", 0x53, 1, 1, STATUSES.index(frame.get("status", "running")),
                       len(FIELDS), len(twin)) + twin
    head += b"\0" * (h - len(head))
    vals = [float("nan") if frame.get(f) is None else float(frame[f]) for f in FIELDS]
    return head + struct.pack("<Qq", frame["seq"], frame.get("tick_wall_unix_ns", 0)) + \
        struct.pack(f"<{len(FIELDS)}d", *vals)
