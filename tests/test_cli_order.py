"""--order optimize through the CLI, the pipeline and scenarios: targets reordered consistently.

References: the written files are read back by real readers (pymavlink's MAVWPLoader for
.waypoints, json for GeoJSON); which target each mission item is comes from the targets'
own positions (a geodesic distance from pyproj), never from the planner; lengths of the
order given are recomputed from the plain Dubins length function on a heading grid (a
tour no shorter than the optimum for that order).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pymavlink import mavwp
from pyproj import Geod

from uavmission.cli import main
from uavmission.errors import PlanningError
from uavmission.geo import LocalFrame
from uavmission.mavlink import mavlink as M
from uavmission.plan import PlannerOptions

GEOD = Geod(ellps="WGS84")
RHO = 60.0
FRAME = LocalFrame(47.39, 8.54)


def _targets_csv(tmp_path, n=8, seed=3, side=600.0, alts=True):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, side, (n, 2))
    lat, lon = FRAME.to_geodetic(xy[:, 0], xy[:, 1])
    rows = [f"{a:.8f},{b:.8f},{60 + 5 * i},P{i}\n" if alts else f"{a:.8f},{b:.8f},P{i}\n"
            for i, (a, b) in enumerate(zip(lat, lon))]
    p = tmp_path / "t.csv"
    p.write_text(("lat,lon,alt,name\n" if alts else "lat,lon,name\n") + "".join(rows))
    return p, np.column_stack([lat, lon])


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _target_items(items_latlon, targets_latlon, tol_m=0.5):
    """For each mission position: the index of the target it is at (within tol_m), or -1."""
    out = []
    for la, lo in items_latlon:
        d = GEOD.inv(np.full(len(targets_latlon), lo), np.full(len(targets_latlon), la),
                     targets_latlon[:, 1], targets_latlon[:, 0])[2]
        k = int(np.argmin(d))
        out.append(k if d[k] <= tol_m else -1)
    return out


def test_cli_flies_the_targets_in_the_chosen_order_with_their_own_altitudes(capsys, tmp_path):
    csv, ll = _targets_csv(tmp_path)
    wp, gj = tmp_path / "m.waypoints", tmp_path / "m.geojson"
    code, out, err = run(capsys, "plan", csv, "--radius", RHO, "--order", "optimize", "--start-at", "P5",
                         "--end-at", "2", "--max-rounds", "3", "--json", "-o", wp, "--geojson", gj)
    assert code == 0, err
    s = json.loads(out)
    names = s["visiting_order"]
    assert sorted(names) == [f"P{i}" for i in range(8)]
    assert names[0] == "P5" and names[-1] == "P1"          # --end-at 2: the second target of the file
    assert [f"P{i - 1}" for i in s["visiting_order_index"]] == names
    assert s["order"] == "optimize"
    assert s["length_m"] <= s["given_order_length_m"] * (1 + 1e-12)
    assert s["length_m"] <= s["euclidean_order_length_m"] * (1 + 1e-12)
    assert 0 < s["lower_bound_m"] <= s["length_m"]
    # pymavlink reads the mission; the items on the targets come in the chosen order, each at
    # its own target's altitude (the CSV's alt column moved with the target)
    loader = mavwp.MAVWPLoader()
    n_items = loader.load(str(wp))
    items = [loader.wp(i) for i in range(n_items)]
    nav = [w for w in items if w.command == M.MAV_CMD_NAV_WAYPOINT][1:]      # after ArduPilot's home
    at = _target_items([(w.x, w.y) for w in nav], ll)
    hit = [(k, w) for k, w in zip(at, nav) if k >= 0]
    assert [f"P{k}" for k, _ in hit] == names
    for k, w in hit:
        assert w.z == pytest.approx(60 + 5 * k, abs=1e-3)
    # the GeoJSON's targets layer lists them in flying order, by name, at their positions
    feats = [f for f in json.loads(gj.read_text())["features"] if f["properties"].get("layer") == "targets"]
    assert [f["properties"].get("name") for f in feats] == names
    got = np.array([[f["geometry"]["coordinates"][1], f["geometry"]["coordinates"][0]] for f in feats])
    np.testing.assert_allclose(got, ll[[int(nm[1:]) for nm in names]], atol=2e-8)
    # the human summary says the order and the two reference lengths
    code, out, err = run(capsys, "plan", csv, "--radius", RHO, "--order", "optimize", "--max-rounds", "2",
                         "-o", tmp_path / "h.plan")
    assert code == 0, err
    assert "visiting order chosen: P" in out and "the Euclidean-TSP order:" in out


def test_validate_passes_every_target_of_an_optimized_mission(capsys, tmp_path):
    csv, _ = _targets_csv(tmp_path, n=7, seed=8, side=400.0)
    m = tmp_path / "m.plan"
    code, _, err = run(capsys, "plan", csv, "--radius", RHO, "--order", "optimize", "--closed",
                       "--start-at", "3", "--max-rounds", "3", "--end", "loiter", "-o", m)
    assert code == 0, err
    code, out, err = run(capsys, "validate", m, "--radius", RHO, "--targets", csv, "--json")
    doc = json.loads(out)
    assert code == 0 and not [f for f in doc["findings"] if f["code"] == "target-missed"], doc["findings"]


@pytest.mark.parametrize("extra, words", [
    (["--start-at", "P1"], "--start-at chooses the ends of a free visiting order: add --order optimize"),
    (["--order", "optimize", "--method", "approx"], "--order optimize only apply to --method optimal"),
    (["--order", "optimize", "--start-at", "Q"], "--start-at 'Q': no target has that name, and it is not a number 1..8"),
    (["--order", "optimize", "--start-at", "9"], "not a number 1..8"),
    (["--order", "optimize", "--closed", "--end-at", "2"], "--end-at does not apply with --closed"),
    (["--order", "optimize", "--start-at", "P1", "--end-at", "2"], "name the same target (P1)"),
    (["--order", "optimize", "--end-heading", "90"], "needs --end-at"),
    (["--order", "optimize", "--start-heading", "90"], "needs --start-at"),
    (["--order", "sometimes"], "invalid choice"),
])
def test_bad_order_flags_are_one_line_errors_and_write_nothing(capsys, tmp_path, extra, words):
    csv, _ = _targets_csv(tmp_path)
    before = set(tmp_path.iterdir())
    code, _, err = run(capsys, "plan", csv, "--radius", RHO, "-o", tmp_path / "m.plan", *extra)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert set(tmp_path.iterdir()) == before


def test_duplicate_targets_anywhere_are_refused_with_a_free_order(capsys, tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("lat,lon\n47.40,8.55\n47.41,8.56\n47.40,8.56\n47.40,8.55\n")
    code, _, err = run(capsys, "plan", p, "--radius", 50, "--order", "optimize", "-o", tmp_path / "m.plan")
    assert code == 2 and "line 5 is the same place as line 2" in err and err.count("\n") == 1, err


def test_planner_options_that_do_not_apply_raise():
    for kw, words in ((dict(start_at=1), "use order='optimize'"),
                      (dict(order="optimize", method="approx"), "plans with method 'optimal'"),
                      (dict(order="optimize", closed=True, end_at=2), "closed tour ends where it starts"),
                      (dict(order="optimize", start_at=-1), "0-based target index"),
                      (dict(order="optimize", start_at=True), "0-based target index"),
                      (dict(order="optimize", start_at=2, end_at=2), "the same target"),
                      (dict(order="random"), "unknown order")):
        with pytest.raises(PlanningError, match=words):
            PlannerOptions(**kw)
    assert PlannerOptions(order="optimize").effective_max_rounds == 12
    assert PlannerOptions().effective_intervals == 32


def test_plan_mission_by_name_end_land_keeps_the_chosen_order(tmp_path):
    from uavmission.formats import read_targets
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import plan_mission
    from uavmission.vehicle import VehicleModel

    csv, ll = _targets_csv(tmp_path, n=6, seed=0)
    t = read_targets(str(csv))
    pm = plan_mission(t, VehicleModel.from_options("ardupilot", radius_m=RHO),
                      MissionOptions(end="land", home=(47.389, 8.539, 400.0)),
                      PlannerOptions(order="optimize", start_at="P4", max_rounds=3))
    order = list(pm.tour.order)
    assert order[0] == 4 and sorted(order) == list(range(6))
    assert pm.targets.names == tuple(f"P{i}" for i in order)
    np.testing.assert_allclose(pm.targets.alt_m, [60 + 5 * i for i in order])
    np.testing.assert_allclose(np.column_stack([pm.targets.lat_deg, pm.targets.lon_deg]), ll[order])
    np.testing.assert_allclose(pm.tour.points, pm.points)
    assert pm.tour.lower_bound <= pm.tour.length
    items = [it for it in pm.mission.items if it.command == M.MAV_CMD_NAV_WAYPOINT][1:]
    at = [k for k in _target_items([(it.lat_deg, it.lon_deg) for it in items], ll) if k >= 0]
    assert at == order
    assert pm.mission.items[-1].command == M.MAV_CMD_NAV_LAND
    with pytest.raises(Exception, match="no target has that name"):
        plan_mission(t, VehicleModel.from_options("ardupilot", radius_m=RHO), MissionOptions(),
                     PlannerOptions(order="optimize", start_at="nope"))


def test_scenario_order_optimize_matches_targets_in_flying_order(tmp_path):
    from uavmission.sitl.run import prepare
    from uavmission.sitl.scenario import load_scenario

    _, ll = _targets_csv(tmp_path, n=6, seed=5, side=500.0, alts=False)
    pts = ", ".join(f"[{a:.8f}, {b:.8f}]" for a, b in ll)
    names = ", ".join(f'"S{i}"' for i in range(6))
    sc = tmp_path / "o.toml"
    sc.write_text(f'[targets]\npoints = [{pts}]\nnames = [{names}]\n[vehicle]\nradius_m = {RHO}\n'
                  '[plan]\norder = "optimize"\nstart_at = "S2"\nmax_rounds = 2\nclosed = true\nkeep_radius = true\n')
    # (keep_radius: the order is what this is about, not the radius search's re-planning)
    assert load_scenario(sc).planning_options().mission.widen_radius is False
    pr = prepare(sc, naive=True)
    flown = list(pr.targets.names)
    assert flown[0] == "S2" and sorted(flown) == [f"S{i}" for i in range(6)]
    for v in pr.variants:
        assert list(v.target_seqs) == sorted(v.target_seqs)   # matched in flying order
        assert not [f for f in v.report.findings if f.code == "target-missed"], v.report.findings
    assert pr.variants[0].report.ok, pr.variants[0].report.findings
    # the mission's items at the targets are in that order
    items = [it for it in pr.variants[0].mission.items if it.command == M.MAV_CMD_NAV_WAYPOINT][1:]
    at = [k for k in _target_items([(it.lat_deg, it.lon_deg) for it in items], ll) if k >= 0]
    assert [f"S{k}" for k in at][:6] == flown
    # scenario keys that do not apply are one-line errors naming the key
    from uavmission.errors import InputError
    bad = tmp_path / "b.toml"
    bad.write_text(f'[targets]\npoints = [{pts}]\n[vehicle]\nradius_m = {RHO}\n[plan]\nstart_at = 2\n')
    with pytest.raises(InputError, match=r"\[plan\] start_at: .*needs order = \"optimize\""):
        load_scenario(bad)
    bad.write_text(f'[targets]\npoints = [{pts}]\n[vehicle]\nradius_m = {RHO}\n[plan]\norder = "optimise"\n')
    with pytest.raises(InputError, match=r"\[plan\] order: 'optimise'; expected keep or optimize"):
        load_scenario(bad)
    bad.write_text(f'[targets]\npoints = [{pts}]\n[vehicle]\nradius_m = {RHO}\n[plan]\norder = "optimize"\n'
                   'start_at = "X"\n')
    with pytest.raises(InputError, match=r"start_at 'X': no target has that name"):
        load_scenario(bad).planning_options()
