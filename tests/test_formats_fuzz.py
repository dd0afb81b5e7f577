"""Hypothesis fuzzing of every reader: truncated, mutated, wrong types, huge numbers,
binary noise, wrong encodings. The only acceptable outcomes are a Mission/Targets (or
``(mission, problems)``) or an InputError with a one-line message -- never another
exception. Every mission a reader returns must also pack as MAVLink MISSION_ITEM_INT
(so the link can send it) and write back out without a traceback."""

from __future__ import annotations

import json
import random
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import FIXTURES
from uavmission.errors import InputError
from uavmission.formats import FormatProblem, read_mission, read_plan, read_targets, read_wpl, write_plan, write_wpl
from uavmission.mavlink import mavlink
from uavmission.mission import Mission
from uavmission.targets import Targets

F = FIXTURES / "formats"
PLANS = [p.read_text() for p in sorted(F.glob("*.plan"))]
WPLS = [p.read_text() for p in sorted(F.glob("*.txt"))]
FUZZ = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
_PACKER = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def check_mission(result, strict: bool) -> None:
    if strict:
        mission = result
    else:
        mission, problems = result
        assert all(isinstance(p, FormatProblem) and p.message and "\n" not in p.message for p in problems)
    assert isinstance(mission, Mission)
    for it in mission.items + mission.fence + mission.rally:
        it.to_message().pack(_PACKER)  # fits MISSION_ITEM_INT: uint8/uint16/int32/float32 fields
    for writer in (write_plan, write_wpl):
        try:
            writer(mission)
        except InputError as exc:
            assert "\n" not in str(exc)


def run(reader, data, **kw) -> None:
    for strict in (True, False):
        try:
            result = reader(data, **kw, strict=strict)
        except InputError as exc:
            assert str(exc) and "\n" not in str(exc)
            continue
        check_mission(result, strict)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-(10 ** 40), max_value=10 ** 40)
    | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


@FUZZ
@given(st.sampled_from(PLANS), st.data())
def test_plan_with_a_node_replaced(text, data):
    doc = json.loads(text)
    paths = list(_paths(doc))[1:]
    path = data.draw(st.sampled_from(paths))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = data.draw(json_values)
    run(read_plan, json.dumps(doc))


@FUZZ
@given(st.sampled_from(PLANS + WPLS), st.integers(0, 12000), st.binary(max_size=40), st.integers(0, 2 ** 32))
def test_truncated_and_spliced_bytes(text, cut, noise, seed):
    raw = text.encode()
    cut %= len(raw) + 1
    rng = random.Random(seed)
    variants = [raw[:cut], raw[:cut] + noise + raw[cut:], bytearray(raw)]
    if raw:
        i = rng.randrange(len(raw))
        variants[2][i] = rng.randrange(256)
    for data in variants:
        run(read_mission, bytes(data))


@FUZZ
@given(st.binary(max_size=300))
def test_binary_noise(data):
    run(read_mission, data)
    run(read_plan, data)
    run(read_wpl, data)


_field = st.one_of(
    st.sampled_from(["", "-", "nan", "NaN", "inf", "-inf", "1e400", "-1e400", "1e39", "3.5e38", "99999999999",
                     "-2147483649", "4294967296", "65536", "256", "0x10", "1,5", "٣", "½", "1e-400", "+", "."]),
    st.integers(-(10 ** 20), 10 ** 20).map(str), st.floats().map(repr), st.text(max_size=6))


@FUZZ
@given(st.sampled_from(WPLS), st.data())
def test_wpl_with_fields_replaced(text, data):
    lines = text.split("\n")
    for _ in range(data.draw(st.integers(1, 4))):
        k = data.draw(st.integers(1, max(1, len(lines) - 1)))
        if k >= len(lines) or not lines[k].strip():
            continue
        fields = lines[k].split("\t")
        j = data.draw(st.integers(0, len(fields) - 1))
        fields[j] = data.draw(_field)
        lines[k] = "\t".join(fields)
    run(read_wpl, "\n".join(lines))
    run(read_wpl, "\n".join(lines), firmware="px4")


@FUZZ
@given(st.sampled_from(PLANS + WPLS), st.sampled_from(["utf-16-le", "utf-16-be", "utf-32", "latin-1", "cp1252",
                                                      "utf-16"]))
def test_wrong_encodings(text, encoding):
    data = (text.replace("QGroundControl", "QGroundControl é ü") if encoding in ("latin-1", "cp1252") else text)
    run(read_mission, data.encode(encoding, errors="replace"))


# ---------------------------------------------------------------------------- targets

_SAMPLES = {
    ".csv": "lat,lon,alt,name\n47.40188459,8.55068826,100,A\n# c\n47.40453696,8.55372684,,B\n",
    ".geojson": json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "A"}, "geometry": {"type": "Point", "coordinates": [8.5, 47.4]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString",
                                                            "coordinates": [[8.51, 47.41, 90], [8.52, 47.42]]}}]}),
    ".kml": ('<?xml version="1.0"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
             "<Placemark><name>A</name><Point><coordinates>8.5,47.4,0</coordinates></Point></Placemark>"
             "<Placemark><LineString><coordinates>8.51,47.41 8.52,47.42</coordinates></LineString></Placemark>"
             "</Document></kml>"),
}


def run_targets(data: bytes, ext: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"t{ext}"
        path.write_bytes(data)
        try:
            t = read_targets(path)
        except InputError as exc:
            assert str(exc).startswith(str(path)) and "\n" not in str(exc)
            return
        assert isinstance(t, Targets) and len(t) >= 2
        assert ((abs(t.lat_deg) <= 90) & (abs(t.lon_deg) <= 180)).all()


@FUZZ
@given(st.sampled_from(sorted(_SAMPLES)), st.integers(0, 10 ** 6), st.binary(max_size=12), st.data())
def test_targets_mutated(ext, cut, noise, data):
    raw = _SAMPLES[ext].encode()
    cut %= len(raw) + 1
    run_targets(raw[:cut], ext)
    run_targets(raw[:cut] + noise + raw[cut:], ext)
    text = _SAMPLES[ext]
    numbers = [m for m in __import__("re").finditer(r"-?\d+\.?\d*", text)]
    m = data.draw(st.sampled_from(numbers))
    run_targets((text[:m.start()] + data.draw(_field) + text[m.end():]).encode(), ext)


@FUZZ
@given(st.binary(max_size=200), st.sampled_from([".csv", ".geojson", ".kml", ".plan", ".waypoints", ".txt"]))
def test_targets_binary_noise(data, ext):
    run_targets(data, ext)
