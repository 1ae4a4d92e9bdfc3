"""The design exploration endpoints (web/routes_explore.py) without a browser: the sweep is the library's
sweep of the form's drive, the front is a true non-dominated set of designs that re-evaluate to the
objectives shown, and mistakes are 422 bodies naming the tab's control."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("fastapi", reason="the web app needs fastapi")
pytest.importorskip("httpx", reason="FastAPI's TestClient needs httpx")

from fastapi.testclient import TestClient

from swingdrive.explore.objectives import evaluate
from swingdrive.explore.requirement import paper_requirement, requirement_from_dict
from swingdrive.explore.search import non_dominated
from swingdrive.explore.sweep import parse_param, sweep
from swingdrive.web.app import create_app


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture(scope="module")
def form(client):
    d = client.get("/api/defaults").json()
    return {"design": {k: str(v) for k, v in d["design"].items()}, "errors": d["errors"], "tolerances": d["tolerances"],
            "options": {"model": "linear", "combine": "loaded", "tooth": "0"}}


def sweep_body(form, **explore):
    ex = {"p1": {"name": "swing_coefficient", "lo": "0.1", "hi": "0.3", "n": "9"}, "metrics": ["outer_diameter"]}
    ex.update(explore)
    return {**form, "explore": ex}


def test_sweep_is_the_library_sweep_of_the_form_design(client, form):
    r = client.post("/api/explore/sweep", json=sweep_body(form, metrics=["outer_diameter", "min_transmission_angle"]))
    assert r.status_code == 200, r.text
    got = r.json()
    from swingdrive.config import parse_config

    cfg = parse_config({"design": {k: _num(v) for k, v in form["design"].items()}})
    base = cfg.design.to_dict()
    base["face_width"] = 10.0  # the form leaves the face width empty: the loaded-drive default
    req = requirement_from_dict({"tolerances": form["tolerances"]})
    lib = sweep(base, [parse_param("swing_coefficient=0.1:0.3:9")], ["outer_diameter", "min_transmission_angle"], req)
    assert got["params"][0]["unit"] == "rad"
    for m in ("outer_diameter", "min_transmission_angle"):
        # identity: the same function on the same inputs; JSON floats round-trip exactly
        assert np.array_equal(np.array(got["metrics"][m]["values"], float), lib.metrics[m], equal_nan=True)
    assert got["valid"] == lib.valid.tolist()
    assert got["metrics"]["outer_diameter"]["unit"] == "mm"
    # the paper's drive (A = 0.18 rad, grid point 0.1 + 3 x 0.025 = 0.175 and 0.2 around it) is buildable there
    assert got["valid"][3] and got["valid"][4]


def _num(v):
    try:
        return int(v)
    except ValueError:
        try:
            return float(v)
        except ValueError:
            return v


def test_two_parameter_sweep_gives_a_grid_with_a_validity_boundary(client, form):
    b = sweep_body(form, p1={"name": "swing_coefficient", "lo": 0.1, "hi": 0.3, "n": 6},
                   p2={"name": "roller_radius", "lo": 4, "hi": 8, "n": 5}, metrics=["undercut_margin"])
    r = client.post("/api/explore/sweep", json=b)
    assert r.status_code == 200, r.text
    v = np.array(r.json()["valid"])
    assert v.shape == (6, 5)
    assert v.any() and not v.all()  # the range straddles the undercut limit (large A and r undercut the ring)
    u = np.array(r.json()["metrics"]["undercut_margin"]["values"], float)
    # valid <=> neither profile undercut (undercut margin >= 0 mm): the sweep's own rule, on every buildable point
    assert np.array_equal(v, u >= 0.0)


@pytest.mark.parametrize("explore, field", [
    ({"p1": {"name": "gear_size", "lo": 0, "hi": 1, "n": 3}}, "explore.p1.name"),
    ({"p1": {"name": "rod_length", "lo": 12, "hi": 10, "n": 3}}, "explore.p1.hi"),
    ({"p1": {"name": "rod_length", "lo": "x", "hi": 10, "n": 3}}, "explore.p1.lo"),
    ({"p1": {"name": "rod_length", "lo": 10, "hi": 14, "n": 1}}, "explore.p1.n"),
    ({"p1": {"name": "rod_length", "lo": 10, "hi": 14, "n": 5}, "p2": {"name": "rod_length", "lo": 1, "hi": 2, "n": 2}},
     "explore.p2.name"),
    ({"metrics": ["speed"]}, "explore.metrics"),
    ({"p1": {"name": "rod_length", "lo": 10, "hi": 14, "n": 100}, "metrics": ["te_p99"]}, "explore.p1.n"),  # ~30 s
])
def test_sweep_bad_input_is_422_naming_the_control(client, form, explore, field):
    r = client.post("/api/explore/sweep", json=sweep_body(form, **explore))
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
    assert r.json()["message"].startswith(field)


def test_sweep_refuses_a_grid_beyond_the_time_budget_with_the_largest_that_fits(client, form):
    b = sweep_body(form, p1={"name": "swing_coefficient", "lo": 0.1, "hi": 0.3, "n": 40},
                   p2={"name": "roller_radius", "lo": 4, "hi": 8, "n": 40}, metrics=["outer_diameter"])
    r = client.post("/api/explore/sweep", json=b)
    assert r.status_code == 422 and r.json()["field"] == "explore.p2.n"
    assert "1600 grid points" in r.json()["message"] and "swingdrive sweep" in r.json()["message"]


def test_unknown_body_key_is_still_refused(client, form):
    r = client.post("/api/explore/sweep", json={**sweep_body(form), "explorer": {}})
    assert r.status_code == 422 and r.json()["field"] == "explorer"


def test_tiny_optimize_returns_a_non_dominated_front_that_re_evaluates(client, form):
    r = client.post("/api/explore/optimize", json={**form, "explore": {"population": "8", "generations": "2", "seed": "3"}})
    assert r.status_code == 200, r.text
    f = r.json()
    objs, senses = f["objectives"], f["senses"]
    assert f["designs"] and f["evaluations"] >= 8
    req = paper_requirement()
    F = []
    for d in f["designs"]:
        params = {**d["design"], "face_width": d["load"]["face_width"]}
        ev = evaluate(params, req, objs)
        assert ev.feasible
        for o in objs:  # deterministic objectives (fixed Monte Carlo seed): the same numbers, to round-off
            assert ev.objectives[o] == pytest.approx(d["objectives"][o], rel=1e-12, abs=1e-12)
        F.append([d["objectives"][o] * (1 if senses[o] == "min" else -1) for o in objs])
    assert len(non_dominated(np.array(F))) == len(F)  # mutually non-dominated (the indices of every row)
    assert set(f["paper"]["objectives"]) == set(objs)
    # same seed, same front
    r2 = client.post("/api/explore/optimize", json={**form, "explore": {"population": "8", "generations": "2", "seed": "3"}})
    assert r2.json()["designs"] == f["designs"]


@pytest.mark.parametrize("explore, field", [
    ({"population": 3}, "explore.population"),
    ({"population": 40, "generations": 30}, "explore.generations"),  # 1200 evaluations > the page's 600
    ({"generations": 0}, "explore.generations"),
    ({"seed": -1}, "explore.seed"),
    ({"objectives": "outer_diameter,colour"}, "explore.objectives"),
    ({"objectives": "outer_diameter"}, "explore.objectives"),  # a front needs two objectives
])
def test_optimize_bad_input_is_422_naming_the_control(client, form, explore, field):
    r = client.post("/api/explore/optimize", json={**form, "explore": explore})
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
