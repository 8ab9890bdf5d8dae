"""Malformed messages for every topic sas_ros nodes subscribe to, generated from a seed (no ROS graph).

Each generator takes a valid message's content and returns ``(name, message)`` pairs: the name says
what was broken, for a failure message. Record topics (std_msgs/Float64MultiArray with labelled
``layout.dim``) get bad numbers in every field, broken layouts and bad sizes; strings get non-JSON,
deep, huge and wrong-schema JSON; byte blobs get non-npz data and npz archives of wrong keys,
dtypes, shapes and types.
"""

from __future__ import annotations

import array
import copy
import io
import json
import zipfile
from typing import Any

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String, UInt8MultiArray
from visualization_msgs.msg import Marker, MarkerArray

from sas_ros.integrity import seal

OVERSIZED = 200_000
"""Values in an oversized array (1.6 MB of float64)."""
HUGE_TEXT = 2_000_000
"""Characters of a huge string."""
BAD_NUMBERS = (float("nan"), float("inf"), float("-inf"), 1e300, -1e300, -1.0, 2.0**63, 0.5, 2.0**31)

Case = tuple[str, Any]
Fields = list[tuple[str, int]]


def f64(data: Any, dims: list[tuple[str, int, int]], offset: int = 0) -> Float64MultiArray:  # noqa: ANN401
    """A Float64MultiArray with exactly these dims ``(label, size, stride)``, whatever the data holds."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride) for label, size, stride in dims]
    msg.layout.data_offset = offset
    msg.data = array.array("d", np.asarray(data, dtype=np.float64).ravel().tobytes())
    return msg


def _dims(fields: Fields) -> list[tuple[str, int, int]]:
    return [(label, size, size) for label, size in fields]


def record_cases(data: np.ndarray, fields: Fields, rng: np.random.Generator) -> list[Case]:
    """Broken versions of the record ``(data, fields)``: numbers, layouts, sizes."""
    data = np.asarray(data, dtype=np.float64)
    starts = np.cumsum([0] + [size for _, size in fields])[:-1]
    cases: list[Case] = []
    for (label, size), start in zip(fields, starts, strict=True):
        if not size:
            continue
        for value in BAD_NUMBERS:
            bad = data.copy()
            bad[start] = value
            cases.append((f"{label}[0] = {value:g}", f64(bad, _dims(fields))))
    for value in (float("nan"), float("inf"), -1e300):
        cases.append((f"every value {value:g}", f64(np.full_like(data, value), _dims(fields))))
    for i, (label, size) in enumerate(fields):
        start = int(starts[i])
        without = fields[:i] + fields[i + 1:]
        cut = np.concatenate([data[:start], data[start + size:]])
        cases += [
            (f"{label} of size 0, data unchanged", f64(data, _dims(fields[:i] + [(label, 0)] + fields[i + 1:]))),
            (f"{label} of size 0, its values removed", f64(cut, _dims(fields[:i] + [(label, 0)] + fields[i + 1:]))),
            (f"{label} missing, data unchanged", f64(data, _dims(without))),
            (f"{label} missing, its values removed", f64(cut, _dims(without))),
            (f"{label} twice, data unchanged", f64(data, _dims(fields[: i + 1] + [(label, size)] + fields[i + 1:]))),
            (f"{label} twice, its values twice",
             f64(np.concatenate([data[: start + size], data[start: start + size], data[start + size:]]),
                 _dims(fields[: i + 1] + [(label, size)] + fields[i + 1:]))),
            (f"{label} one longer than the data", f64(data, _dims(fields[:i] + [(label, size + 1)] + fields[i + 1:]))),
            (f"{label} one longer, one value more",
             f64(np.concatenate([data[: start + size], [0.0], data[start + size:]]),
                 _dims(fields[:i] + [(label, size + 1)] + fields[i + 1:]))),
            (f"{label} of size 2^32-1", f64(data, _dims(fields[:i] + [(label, 2**32 - 1)] + fields[i + 1:]))),
            (f"{label} renamed", f64(data, _dims(fields[:i] + [(label + "_x", size)] + fields[i + 1:]))),
        ]
    label, size = fields[-1]
    cases += [
        ("no dims", f64(data, [])),
        ("no data", f64([], _dims(fields))),
        ("empty message", Float64MultiArray()),
        ("data_offset 3", f64(data, _dims(fields), offset=3)),
        ("strides 0 and 2^32-1", f64(data, [(lb, n, 0 if k % 2 else 2**32 - 1) for k, (lb, n) in enumerate(fields)])),
        ("labels of 10,000 characters", f64(data, [("x" * 10_000, n, n) for _, n in fields])),
        ("labels of other scripts", f64(data, [("эпизод", n, n) for _, n in fields])),
        ("dims in reverse", f64(data, _dims(fields[::-1]))),
        ("oversized, the last field as long",
         f64(np.concatenate([data, np.zeros(OVERSIZED)]), _dims(fields[:-1] + [(label, size + OVERSIZED)]))),
        ("oversized data, layout unchanged", f64(np.concatenate([data, np.zeros(OVERSIZED)]), _dims(fields))),
        ("1000 dims", f64(np.zeros(1000), [(f"d{k}", 1, 1) for k in range(1000)])),
    ]
    for k in range(8):  # random layouts over random data
        n_dims = int(rng.integers(0, 9))
        dims = [(str(rng.choice(["episode", "step", "obs", "skill", "low", "actions", ""])), int(rng.integers(0, 5)),
                 int(rng.integers(0, 5))) for _ in range(n_dims)]
        values = rng.choice([0.0, 1.0, -1.0, float("nan"), 1e300, 3.0], size=int(rng.integers(0, 20)))
        cases.append((f"random layout {k}", f64(values, dims)))
    return cases


def command_cases(action_dim: int) -> list[Case]:
    """``command`` (the bridge reads only ``data``): bad numbers, lengths and layouts."""
    cases: list[Case] = []
    for value in BAD_NUMBERS:
        data = np.zeros(action_dim)
        data[0] = value
        cases.append((f"action[0] = {value:g}", f64(data, [("action", action_dim, action_dim)])))
    cases += [
        ("empty", f64([], [])),
        ("one value short", f64(np.zeros(action_dim - 1), [("action", action_dim, action_dim)])),
        ("one value more", f64(np.zeros(action_dim + 1), [("action", action_dim, action_dim)])),
        ("oversized", f64(np.zeros(OVERSIZED), [("action", OVERSIZED, OVERSIZED)])),
        ("a layout of nonsense", f64(np.zeros(action_dim), [("x", 0, 7), ("x", 2**32 - 1, 0)], offset=99)),
    ]
    return cases


def _text(name: str, text: str) -> Case:
    return name, String(data=text)


def vocabulary_cases(valid_json: str) -> list[Case]:
    """``/skill_vocabulary``: not JSON, deep, huge, wrong schema or version, and the valid one with each
    top-level key broken."""
    cases = [
        _text("empty", ""),
        _text("not JSON", "this is not JSON"),
        _text("JSON null", "null"),
        _text("a JSON string", '"vocabulary"'),
        _text("1e400", "1e400"),
        _text("nested lists", "[" * 100_000),
        _text("nested objects", '{"a":' * 100_000),
        _text("huge JSON of the wrong schema", json.dumps({"data": [0] * (HUGE_TEXT // 3)})),
        _text("huge text", "x" * HUGE_TEXT),
        _text("cut short", valid_json[: len(valid_json) // 2]),
        _text("garbage after it", valid_json + "}}garbage"),
        _text("control characters", "".join(map(chr, range(1, 32))) * 30),
    ]
    valid = json.loads(valid_json)
    for key in ("format", "version"):
        broken = dict(valid, **{key: 99})
        cases.append(_text(f"{key} 99", json.dumps(broken)))
    bad_values = (None, -1, "x", [[1, 2, 3]], float("nan"))
    for key in sorted(valid):
        if key in ("format", "version"):
            continue
        for value in bad_values:
            broken = dict(valid, **{key: value})
            if broken == valid:
                continue
            cases.append(_text(f"{key} = {value!r}", json.dumps(broken)))  # NaN travels as JSON's NaN literal
    deep = copy.deepcopy(valid)
    nested: Any = {}
    for _ in range(36):
        nested = [nested]
    deep["provenance"] = {"a": nested}
    cases.append(_text("provenance nested 36 deep", json.dumps(deep)))
    skill = copy.deepcopy(valid)
    skill["skills"][0]["primitive_ids"] = [10**9]
    cases.append(_text("a primitive id out of range", json.dumps(skill)))
    skill = copy.deepcopy(valid)
    skill["skills"][0]["actions"] = [[1e400] * valid["action_dim"]] * skill["skills"][0]["length"]
    cases.append(_text("infinite actions", json.dumps(skill)))
    skill = copy.deepcopy(valid)
    skill["skills"][0]["length"] = -3
    cases.append(_text("a negative length", json.dumps(skill)))
    return cases


def refusal_cases() -> list[Case]:
    """``/skill_vocabulary/refused``: lines that are not refusals, and one of a vocabulary nobody uses."""
    return [
        _text("empty", ""),
        _text("not a refusal", "hello"),
        _text("no id", "/learner refused vocabulary"),
        _text("a bad id", "/learner refused vocabulary ZZZZ (3 skills): x"),
        _text("huge", "/learner refused vocabulary " + "0" * HUGE_TEXT),
        _text("nested JSON", "[" * 100_000),
        _text("an unknown vocabulary", "/nobody refused vocabulary 000000000000 (1 skills, action dim 1): a test"),
    ]


def _npz(arrays: dict[str, Any], *, sealed: bool = True) -> bytes:
    out = io.BytesIO()
    np.savez(out, **arrays)
    return seal(out.getvalue()) if sealed else out.getvalue()


def weights_arrays(obs_dim: int, n_actions: int, version: int, bias: np.ndarray | None = None) -> dict[str, Any]:
    """A one-layer actor (zero weights): its logits are ``bias`` whatever the observation."""
    b = np.zeros(n_actions, np.float32) if bias is None else np.asarray(bias, np.float32)
    return {"format": np.array(2, np.int64), "obs_dim": np.array(obs_dim, np.int64),
            "n_actions": np.array(n_actions, np.int64), "version": np.array(version, np.int64),
            "w0": np.zeros((obs_dim, n_actions), np.float32), "b0": b}


def weights_msg(blob: bytes, dims: list[tuple[str, int, int]] | None = None) -> UInt8MultiArray:
    msg = UInt8MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride) for label, size, stride in dims or []]
    msg.data = blob
    return msg


def weights_cases(obs_dim: int, n_actions: int, rng: np.random.Generator) -> list[Case]:
    """``/policy_weights``: blobs that are not npz, and npz of wrong keys, dtypes, shapes and types;
    weights for another vocabulary size or observation size."""
    good = weights_arrays(obs_dim, n_actions, 10**6)
    npy = io.BytesIO()
    np.save(npy, np.zeros(3))
    zipped = io.BytesIO()
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.writestr("format.npy", b"not a .npy")
        archive.writestr("obs_dim", b"no extension")
    cases: list[Case] = [
        ("empty", b""),
        ("random bytes", rng.integers(0, 256, 5000, dtype=np.uint8).tobytes()),
        ("text", b"these are not weights"),
        ("a .npy file", npy.getvalue()),
        ("a zip of non-arrays", seal(zipped.getvalue())),
        ("oversized random", rng.integers(0, 256, 3_000_000, dtype=np.uint8).tobytes()),
        ("unsealed format 2", _npz(good, sealed=False)),
        ("seal mismatch", _npz(good)[:-1] + b"\x00"),
        ("a byte flipped", bytes([_npz(good)[0] ^ 0xFF]) + _npz(good)[1:]),
        ("pickled object array", _npz({**good, "w0": np.array([object()], dtype=object)}, sealed=False)),
    ]
    for key in ("format", "obs_dim", "n_actions", "version", "w0", "b0"):
        arrays = dict(good)
        del arrays[key]
        cases.append((f"{key} missing", _npz(arrays)))
        for name, value in (("a float", np.array(2.5)), ("a string", np.array("two")), ("2-D", np.zeros((2, 2), np.int64)),
                            ("empty", np.zeros(0)), ("NaN", np.array(np.nan)), ("huge", np.array(2**62, np.int64)),
                            ("negative", np.array(-5, np.int64))):
            cases.append((f"{key} {name}", _npz({**good, key: value})))
    cases += [
        ("w0 transposed", _npz({**good, "w0": good["w0"].T.copy()})),
        ("b0 one short", _npz({**good, "b0": good["b0"][:-1]})),
        ("w0 NaN", _npz({**good, "w0": np.full_like(good["w0"], np.nan)})),
        ("w0 float64 of 1e300", _npz({**good, "w0": np.full(good["w0"].shape, 1e300)})),
        ("a second layer missing its bias", _npz({**good, "w1": np.zeros((n_actions, n_actions), np.float32)})),
        ("for no skills", _npz(weights_arrays(obs_dim, 0, 10**6))),
        ("for another vocabulary size", _npz(weights_arrays(obs_dim, n_actions + 1, 10**6))),
        ("for another observation size", _npz(weights_arrays(obs_dim + 3, n_actions, 10**6))),
    ]
    return [(name, weights_msg(blob)) for name, blob in cases] + [
        ("a layout of nonsense", weights_msg(_npz(good)[:100], [("x", 2**32 - 1, 0)] * 3)),
    ]


def marker_cases() -> list[Case]:
    """``/skill_vocabulary/markers``: paths of NaN, huge and empty points, huge ids, many markers."""
    from geometry_msgs.msg import Point

    def markers(ids: list[int], points: list[tuple[float, float]], ns: str = "skill_path") -> MarkerArray:
        msg = MarkerArray()
        for i in ids:
            marker = Marker(ns=ns, id=i)
            marker.points = [Point(x=x, y=y) for x, y in points]
            msg.markers.append(marker)
        return msg

    return [
        ("empty", MarkerArray()),
        ("NaN points", markers([0, 1], [(float("nan"), 0.0), (float("inf"), 1.0)])),
        ("huge points", markers([0], [(1e300, -1e300)] * 3)),
        ("no points", markers([0, 1, 2], [])),
        ("ids far out", markers([-(2**31), 2**31 - 1, -1], [(0.0, 0.0), (1.0, 1.0)])),
        ("50,000 points", markers([0], [(0.1 * k, 0.0) for k in range(50_000)])),
        ("2,000 markers", markers(list(range(2000)), [(0.0, 0.0), (1.0, 1.0)])),
        ("another namespace", markers([0], [(0.0, 0.0)], ns="walls")),
    ]
