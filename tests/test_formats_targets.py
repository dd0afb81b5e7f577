"""Targets readers: CSV, GeoJSON, KML, and an existing .plan / .waypoints. Expected
values are the literals written into each test file; every bad input must give one
InputError line naming the file and the line/feature."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import FIXTURES
from uavmission.errors import InputError
from uavmission.formats import read_targets

F = FIXTURES / "formats"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


def test_recorded_targets_csv():
    t = read_targets(F / "targets.csv")
    assert len(t) == 10 and t.source.endswith("targets.csv")
    assert t.lat_deg[0] == 47.40188459 and t.lon_deg[9] == 8.56869091
    assert np.isnan(t.alt_m).all() and t.locations[0] == "line 2" and t.names[0] == "T1"


def test_csv_without_header_with_comments_alt_and_names(tmp_path):
    p = write(tmp_path, "t.csv", "# survey\n47.1, 8.1\n\n47.2,8.2,120\n  # another\n47.3,8.3,90,\"North, mast\"\n")
    t = read_targets(p)
    assert list(t.lat_deg) == [47.1, 47.2, 47.3] and list(t.lon_deg) == [8.1, 8.2, 8.3]
    assert math.isnan(t.alt_m[0]) and list(t.alt_m[1:]) == [120, 90]
    assert t.names == ("T1", "T2", "North, mast") and t.locations == ("line 2", "line 4", "line 6")


def test_csv_semicolon_or_tab_separated(tmp_path):
    for sep in (";", "\t"):
        t = read_targets(write(tmp_path, "s.csv", f"lat{sep}lon\n47.1{sep}8.1\n47.2{sep}8.2\n"))
        assert list(t.lon_deg) == [8.1, 8.2]


def test_csv_header_any_order_and_synonyms(tmp_path):
    t = read_targets(write(tmp_path, "t.csv", "Name,Longitude,Latitude,altitude\nA,8.1,47.1,50\nB,8.2,47.2,\n"))
    assert list(t.lat_deg) == [47.1, 47.2] and t.names == ("A", "B") and t.alt_m[0] == 50 and math.isnan(t.alt_m[1])
    t = read_targets(write(tmp_path, "u.csv", "lat,lon,name\n47.1,8.1,first\n47.2,8.2,second\n"))
    assert t.names == ("first", "second")


@pytest.mark.parametrize("text, message", [
    ("lat,lon,speed\n47,8,3\n47.1,8.1,3\n", "line 1: unknown column 'speed'"),
    ("lat,alt\n47,100\n", "line 1: the header needs a lat and a lon column"),
    ("47.1,8.1\n47.2,eight\n", "line 2: longitude 'eight' is not a number"),
    ("47.1,8.1\n95,8.2\n", "line 2: latitude 95 is outside -90..90"),
    ("47.1,8.1\n47.2,181\n", "line 2: longitude 181 is outside -180..180"),
    ("47.1,8.1\nnan,8.2\n", "line 2: latitude 'nan' is not a number"),
    ("47.1,8.1\n47.2,8.2,inf\n", "line 2: altitude 'inf' is not a number"),
    ("47.1,8.1\n", "1 target found, at least 2 are needed"),
    ("# nothing\n", "0 targets found"),
    ("47.1,8.1\n47.2\n", "line 2: 1 field"),
    ("47.1,8.1,1,a,b\n", "line 1: 5 fields"),
    ("lat,lon\n47.1,8.1,5\n47.2,8.2\n", "line 2: 3 fields but 2 columns"),
])
def test_csv_errors_name_file_and_line(tmp_path, text, message):
    p = write(tmp_path, "bad.csv", text)
    with pytest.raises(InputError) as exc:
        read_targets(p)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value) and "\n" not in str(exc.value)


def test_geojson_points_multipoint_linestring_in_file_order(tmp_path):
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "A"}, "geometry": {"type": "Point", "coordinates": [8.1, 47.1]}},
        {"type": "Feature", "properties": {"title": "M"}, "geometry": {"type": "MultiPoint",
                                                                        "coordinates": [[8.2, 47.2, 80], [8.3, 47.3]]}},
        {"type": "Feature", "properties": None, "geometry": {"type": "LineString",
                                                             "coordinates": [[8.4, 47.4], [8.5, 47.5]]}},
    ]}
    t = read_targets(write(tmp_path, "t.geojson", json.dumps(doc)))
    assert list(t.lat_deg) == [47.1, 47.2, 47.3, 47.4, 47.5] and list(t.lon_deg) == [8.1, 8.2, 8.3, 8.4, 8.5]
    assert t.alt_m[1] == 80 and np.isnan(t.alt_m[[0, 2, 3, 4]]).all()
    assert t.names[:3] == ("A", "M.1", "M.2")
    assert t.locations == ("feature 1", "feature 2 vertex 1", "feature 2 vertex 2", "feature 3 vertex 1",
                           "feature 3 vertex 2")


@pytest.mark.parametrize("geometry, message", [
    ({"type": "Polygon", "coordinates": [[[8, 47], [8.1, 47], [8, 47.1], [8, 47]]]}, "feature 2: geometry type 'Polygon'"),
    ({"type": "Point", "coordinates": [47.1, 95.0]}, "feature 2: latitude 95 is outside"),
    ({"type": "Point", "coordinates": ["8", 47]}, "feature 2: longitude \"8\" is not a number"),
    ({"type": "Point", "coordinates": [8.0]}, "feature 2: position [8.0] is not [lon, lat(, alt)]"),
    ({"type": "LineString", "coordinates": [[8, 47], [8.1, None]]}, "feature 2 vertex 2: latitude null"),
    (None, "feature 2: has no geometry"),
])
def test_geojson_errors_name_the_feature(tmp_path, geometry, message):
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [8.0, 47.0]}},
        {"type": "Feature", "properties": {}, "geometry": geometry}]}
    p = write(tmp_path, "bad.geojson", json.dumps(doc))
    with pytest.raises(InputError) as exc:
        read_targets(p)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value)


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Folder>
  <Placemark><name>Mast</name><Point><coordinates>8.1,47.1,0</coordinates></Point></Placemark>
  <Placemark><name>Line</name><LineString><altitudeMode>relativeToGround</altitudeMode>
    <coordinates>8.2,47.2,120 8.3,47.3,130
    </coordinates></LineString></Placemark>
</Folder></Document></kml>
"""


def test_kml_placemarks_and_linestring(tmp_path):
    t = read_targets(write(tmp_path, "t.kml", KML))
    assert list(t.lat_deg) == [47.1, 47.2, 47.3] and list(t.lon_deg) == [8.1, 8.2, 8.3]
    assert math.isnan(t.alt_m[0])  # clampToGround (the default): the 0 is not an altitude
    assert list(t.alt_m[1:]) == [120, 130]
    assert t.names == ("Mast", "Line.1", "Line.2") and t.locations[1] == "placemark 2 (Line) vertex 1"


@pytest.mark.parametrize("text, message", [
    (KML.replace("8.1,47.1,0", "8.1;47.1"), "placemark 1 (Mast): coordinates '8.1;47.1' are not lon,lat[,alt]"),
    (KML.replace("<Point><coordinates>8.1,47.1,0</coordinates></Point>",
                 "<Polygon><outerBoundaryIs><LinearRing><coordinates>8,47 8.1,47 8,47.1 8,47</coordinates>"
                 "</LinearRing></outerBoundaryIs></Polygon>"), "placemark 1 (Mast): Polygon geometry is not supported"),
    (KML.replace("</Folder>", ""), "not valid XML"),
    ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>'
     "<kml><Placemark><name>&lol2;</name></Placemark></kml>", "DOCTYPE or ENTITY declaration is refused"),
    ("<svg></svg>", "not a KML document"),
])
def test_kml_errors(tmp_path, text, message):
    p = write(tmp_path, "bad.kml", text)
    with pytest.raises(InputError) as exc:
        read_targets(p)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value)


def test_targets_from_an_existing_plan_and_waypoints():
    t = read_targets(F / "ArduPilotSITL-ArduPlane.plan")
    # the NAV_WAYPOINTs (command 16) of the plan, in order; home is not a target
    assert list(t.lat_deg) == [-35.3497863, -35.363261, -35.3902103, -35.363261, -35.3408032]
    assert list(t.lon_deg) == [149.1817532, 149.1982764, 149.16523, 149.1321836, 149.143199]
    # relative-frame altitudes as given; frame 0 (AMSL 784) relative to home 584; terrain frame unknown
    assert t.alt_m[0] == 120 and t.alt_m[1] == 200 and math.isnan(t.alt_m[2]) and t.alt_m[3] == 60
    w = read_targets(F / "ArduPlane_MainFlight_ap1.txt")
    assert list(w.lat_deg) == [-35.361553, -35.36454, -35.361721, -35.36797, -35.366814]
    assert list(w.alt_m) == [100, 100, 40, 28, 28] and w.locations[0] == "line 3"


def test_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_targets(tmp_path / "none.csv")
    p = write(tmp_path, "bin.csv", b"\x00\x01\x02\xff")
    with pytest.raises(InputError, match="binary data"):
        read_targets(p)
    p = write(tmp_path, "latin1.csv", "lat,lon,name\n47.1,8.1,Z\xfcrich\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8 text"):
        read_targets(p)
    p = write(tmp_path, "u16.csv", "47.1,8.1\n47.2,8.2\n".encode("utf-16"))
    assert len(read_targets(p)) == 2
    with pytest.raises(InputError, match="fewer|at least 2"):
        read_targets(write(tmp_path, "one.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n"))
