"""Meshcat animations built from arrays: rotations to three.js quaternions, and the
``set_animation`` command packed as msgpack directly.

meshcat's own path (``Animation`` + ``at_frame`` + u-msgpack) builds and packs one Python
dict per keyframe: for Talos, 52 bodies x 250 frames x 2 tracks took 1.0 s here, against
20 ms for :func:`animation_command`. The bytes are the same message meshcat would send
(maps, arrays, strings, integers, float64), read by the same viewer code.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

_F64 = np.dtype(">f8")
_SIGNED = ((0xD0, ">b", -(2**7)), (0xD1, ">h", -(2**15)), (0xD2, ">i", -(2**31)), (0xD3, ">q", -(2**63)))


def _rotation_scale(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split the linear part of transforms (..., 4, 4) as three.js's ``Matrix4.decompose``
    does: column norms as scale, the first negated when the determinant is negative
    (mirrored meshes); returns rotations (..., 3, 3) and scales (..., 3)."""
    L = np.asarray(M, dtype=float)[..., :3, :3]
    s = np.linalg.norm(L, axis=-2)
    s[..., 0] *= np.where(np.linalg.det(L) < 0, -1.0, 1.0)
    return L / s[..., None, :], s


def quaternions_xyzw(M: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as ``[x, y, z, w]`` of the rotation part of transforms
    (..., 4, 4) (possibly scaled or mirrored, split as three.js does), by Shepperd's method
    (the largest of the four squared components picks the stable formula).

    Keyframes must use the split three.js applies to the static transform, or mirrored
    bodies (Talos's ``scale="1 -1 1"``) turn by 180 deg.
    """
    R = _rotation_scale(M)[0]
    r = R.reshape(-1, 3, 3)
    tr = np.trace(r, axis1=1, axis2=2)
    cand = np.stack([tr, r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((len(r), 4))  # x, y, z, w
    for case in range(4):
        i = k == case
        if not i.any():
            continue
        a = r[i]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[i])
            q[i] = np.stack([(a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s, 0.25 * s], 1)
        else:
            j, m, n = case - 1, case % 3, (case + 1) % 3
            s = 2.0 * np.sqrt(np.maximum(1.0 + a[:, j, j] - a[:, m, m] - a[:, n, n], 0.0))
            out = np.empty((len(a), 4))
            out[:, j] = 0.25 * s
            out[:, m] = (a[:, m, j] + a[:, j, m]) / s
            out[:, n] = (a[:, n, j] + a[:, j, n]) / s
            out[:, 3] = (a[:, n, m] - a[:, m, n]) / s
            q[i] = out
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(*np.shape(M)[:-2], 4)


def continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along axis 0 of quaternions (T, ..., 4) so consecutive ones lie in the
    same hemisphere (the same rotations; interpolation takes the short way)."""
    q = np.array(q, dtype=float)
    if len(q) > 1:
        flips = np.sum(q[1:] * q[:-1], axis=-1) < 0
        sign = np.cumprod(np.where(flips, -1.0, 1.0), axis=0)
        q[1:] *= sign[..., None]
    return q


# ---------------------------------------------------------------------- msgpack
class _Raw(bytes):
    """Bytes already packed as msgpack (spliced as they are)."""


def _header(n: int, fix: int, fix_max: int, codes: tuple[int, int, int]) -> bytes:
    if n <= fix_max:
        return bytes([fix | n])
    for code, fmt, limit in zip(codes, (">B", ">H", ">I"), (0xFF, 0xFFFF, 0xFFFFFFFF)):
        if code and n <= limit:
            return bytes([code]) + struct.pack(fmt, n)
    raise ValueError(f"msgpack: length {n} too large")


def _pack(obj: Any, out: bytearray) -> None:
    if isinstance(obj, _Raw):
        out += obj
    elif obj is None or isinstance(obj, bool):
        out.append({None: 0xC0, False: 0xC2, True: 0xC3}[obj])
    elif isinstance(obj, (int, np.integer)):
        n = int(obj)
        if 0 <= n < 128:
            out.append(n)
        elif n >= 0:
            out += _header(n, 0, -1, (0xCC, 0xCD, 0xCE)) if n <= 0xFFFFFFFF else b"\xcf" + struct.pack(">Q", n)
        else:
            out += bytes([n & 0xFF]) if n >= -32 else next(bytes([c]) + struct.pack(f, n) for c, f, lo in _SIGNED if n >= lo)
    elif isinstance(obj, (float, np.floating)):
        out += b"\xcb" + struct.pack(">d", float(obj))
    elif isinstance(obj, str):
        b = obj.encode("utf-8")
        out += _header(len(b), 0xA0, 31, (0xD9, 0xDA, 0xDB)) + b
    elif isinstance(obj, Mapping):
        out += _header(len(obj), 0x80, 15, (0, 0xDE, 0xDF))
        for k, v in obj.items():
            _pack(k, out)
            _pack(v, out)
    elif isinstance(obj, (list, tuple)):
        out += _header(len(obj), 0x90, 15, (0, 0xDC, 0xDD))
        for v in obj:
            _pack(v, out)
    else:
        raise TypeError(f"msgpack: cannot pack {type(obj).__name__}")


def packb(obj: Any) -> bytes:
    """msgpack of maps, lists, strings, ints, floats (as float64), bools and None."""
    out = bytearray()
    _pack(obj, out)
    return bytes(out)


def _keys(values: np.ndarray) -> _Raw:
    """The packed list ``[{"time": t, "value": values[t]}, ...]`` of a track, values (T, d)."""
    T, d = values.shape
    body = np.empty((T, d, 9), dtype=np.uint8)
    body[:, :, 0] = 0xCB
    body[:, :, 1:] = np.ascontiguousarray(values, dtype=_F64).view(np.uint8).reshape(T, d, 8)
    body = body.reshape(T, 9 * d)
    out = bytearray(_header(T, 0x90, 15, (0, 0xDC, 0xDD)))
    mid = np.frombuffer(b"\xa5value" + bytes([0x90 | d]), dtype=np.uint8)
    for t, head in _key_heads(T):  # keys whose time stamps pack to the same length
        out += np.hstack([head, np.broadcast_to(mid, (t.size, mid.size)), body[t]]).tobytes()
    return _Raw(out)


@functools.lru_cache(maxsize=8)
def _key_heads(T: int) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Per run of keys whose times 0 .. T-1 pack to the same length: their indices and the
    packed ``{"time": t, "value"`` prefix of each (shared by every track of length T)."""
    out = []
    for lo, hi in ((0, 128), (128, 256), (256, 65536), (65536, 2**32)):
        t = np.arange(lo, min(hi, T))
        if t.size:
            time = np.frombuffer(b"".join(packb(int(x)) for x in t), dtype=np.uint8).reshape(t.size, -1)
            head = np.broadcast_to(np.frombuffer(b"\x82\xa4time", dtype=np.uint8), (t.size, 6))
            out.append((t, np.hstack([head, time])))
    return tuple(out)


def animation_command(tracks: Mapping[str, Mapping[str, np.ndarray]], fps: float, repetitions: int = 1, play: bool = True) -> bytes:
    """The msgpack ``set_animation`` command meshcat's viewer plays.

    Args:
        tracks: ``{node path: {"position": (T, 3), "quaternion": (T, 4) [x, y, z, w]}}``
            (either track may be absent); a node path is ``/meshcat/...``.
        fps: keyframes per second (keyframe t is at t / fps seconds).
        repetitions: times the clip plays.
        play: start playing when loaded.
    """
    kinds = {"position": "vector3", "quaternion": "quaternion"}
    animations = [
        {"path": path, "clip": {"fps": float(fps), "name": "default", "tracks": [
            {"name": f".{prop}", "type": kinds[prop], "keys": _keys(np.asarray(v, dtype=float))} for prop, v in props.items()
        ]}}
        for path, props in tracks.items()
    ]
    return packb({"type": "set_animation", "animations": animations, "options": {"play": play, "repetitions": int(repetitions)}, "path": ""})


__all__ = ["animation_command", "continuous", "packb", "quaternions_xyzw"]
