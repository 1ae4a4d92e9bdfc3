"""The page's own endpoints (web/routes_ui.py) without a browser: each result is the library's,
identities hold on what the page is sent, and mistakes come back as 422 naming the field."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

pytest.importorskip("fastapi", reason="the web app needs fastapi")
pytest.importorskip("httpx", reason="FastAPI's TestClient needs httpx")


from swingdrive.config import loads_config
from swingdrive.design import Design

ARCSEC = 180 / math.pi * 3600


def body(defaults, errors=None, **options):
    o = {"model": "linear", "combine": "loaded", "tooth": "0"}
    o.update(options)
    return {"design": {k: str(v) for k, v in defaults["design"].items()},
            "errors": defaults["errors"] if errors is None else errors, "tolerances": defaults["tolerances"], "options": o}


def test_plotly_js_is_the_wheel_s_file(client):
    from swingdrive.web.routes_ui import plotly_js_path

    r = client.get("/vendor/plotly.min.js")
    assert r.status_code == 200 and "javascript" in r.headers["content-type"]
    assert r.content == plotly_js_path().read_bytes()


def test_view_table_is_the_library_s(client, defaults):
    from swingdrive.config import errors_from_table
    from swingdrive.te import transmission_error

    v = client.post("/api/view", json=body(defaults)).json()
    d = Design()
    res = transmission_error(d, errors_from_table(defaults["errors"], d), model="linear", combine="loaded", step_deg=1.0)
    row = v["te"]["table"][-1]
    assert row["name"] == "combined"
    te = res.te[res.valid] * ARCSEC
    # the same curve: the mean and the peak-to-peak to round-off (1e-9 of ~200 arcsec)
    assert row["mean_arcsec"] == pytest.approx(te.mean(), rel=1e-9)
    assert row["peak_to_peak_arcsec"] == pytest.approx(np.ptp(te), rel=1e-9)
    assert row["rms_arcsec"] == pytest.approx(np.sqrt(np.mean(te**2)), rel=1e-9)
    assert [c["label"] for c in v["te"]["curves"]] == [r["label"] for r in v["te"]["table"]]  # legend names = table names
    assert [c["status"] for c in v["checks"]].count("fail") == 0


def test_spectrum_obeys_parseval(client, defaults):
    v = client.post("/api/view", json=body(defaults)).json()
    sp = v["te"]["spectrum"]
    comb = next(c for c in v["te"]["curves"] if c["name"] == "combined")
    y = np.array(comb["y"], dtype=float)
    amp = np.array(sp["amplitude_arcsec"])
    n = y.size
    assert len(sp["orders"]) == n // 2 - 1  # every order below Nyquist
    # Parseval: mean square = mean^2 + sum_k A_k^2 / 2 + (Nyquist term)^2; y is rounded to 1e-5 arcsec
    # on ~200 arcsec, so the two sides agree to ~1e-7 relative
    nyquist = np.mean(y * (-1.0) ** np.arange(n))
    lhs = np.mean(y**2)
    rhs = np.mean(y) ** 2 + np.sum(amp**2) / 2 + nyquist**2
    assert rhs == pytest.approx(lhs, rel=1e-6)
    assert 1 <= sp["max_significant_order"] <= sp["orders"][-1]


def test_below_resolution_is_zero_and_the_true_value_is_that_small(client, defaults):
    from swingdrive.config import errors_from_table
    from swingdrive.te import transmission_error
    from swingdrive.web.routes_ui import RESOLUTION_ARCSEC

    err = {"rod_length": 1e-12}  # a femtometre: ~4e-9 arcsec of TE, far below what the model resolves
    v = client.post("/api/view", json=body(defaults, errors=err, combine="single")).json()  # kinematic: no wind-up
    row = v["te"]["table"][0]
    assert row["peak_to_peak_arcsec"] == 0.0 and row["max_abs_arcsec"] == 0.0
    assert v["te"]["curves"][0]["below_resolution"] is True
    d = Design()
    res = transmission_error(d, errors_from_table(err, d), model="linear", combine="single", step_deg=1.0)
    assert 0 < res.max_abs() * ARCSEC < RESOLUTION_ARCSEC  # the library's value: tiny, not zero, shown as 0


def test_zero_errors_give_no_curves(client, defaults):
    v = client.post("/api/view", json=body(defaults, errors={})).json()
    assert v["te"]["curves"] == [] and "no transmission error" in v["te"]["message"]


def test_first_order_check_grows_as_the_square_of_the_error(client, defaults):
    assert client.post("/api/first-order", json=body(defaults, model="exact")).json()["first_order"] is None
    assert client.post("/api/first-order", json=body(defaults, errors={})).json()["first_order"] is None
    diffs = []
    for size in (0.0005, 0.001):  # one tooth: the kinematic TE alone (the loaded drive adds its elastic equilibrium)
        b = body(defaults, errors={"wg_profile": size}, combine="single")
        r = client.post("/api/first-order", json=b).json()["first_order"]
        diffs.append(r["max_difference_arcsec"])
        assert r["size_mm"] == pytest.approx(size) and not r["warn"]
    # linear drops the terms of order size^2 (MODEL.md sect. 6): doubling a small error quadruples the
    # difference from exact; 5 % allows for the cubic terms (the ratio is 4.04 here)
    assert diffs[1] / diffs[0] == pytest.approx(4.0, rel=0.05)
    big = client.post("/api/first-order", json=body(defaults, errors={"wg_profile": 5})).json()["first_order"]
    assert big["warn"] and "exact" in big["message"]  # 12 % of r0 (issue 13): out of range, said so


def test_config_toml_round_trip(client, defaults):
    b = body(defaults, errors={"rod_length": [str(0.001 * k) for k in range(1, 11)],
                               "wg_profile": {"constant": "0.001", "harmonics": [{"order": "2", "amplitude": "0.002", "phase_deg": "30"}]}})
    r = client.post("/api/config.toml", json=b)
    assert r.status_code == 200 and 'filename="swingdrive.toml"' in r.headers["content-disposition"]
    cfg = loads_config(r.text)
    assert cfg.design == Design()
    assert cfg.errors["rod_length"] == pytest.approx([0.001 * k for k in range(1, 11)])
    assert cfg.errors["wg_profile"]["harmonics"] == [{"order": 2, "amplitude": 0.002, "phase_deg": 30}]
    back = client.post("/api/config/load", files={"file": ("a.toml", r.content)}).json()
    assert back["errors"] == cfg.errors and back["design"] == Design().to_dict()


def test_config_mistakes_name_the_field(client, defaults):
    b = body(defaults, errors={"rod_length": ["0.001", "0.002"]})  # 2 values for 10 rods
    r = client.post("/api/config.toml", json=b)
    assert r.status_code == 422 and r.json()["field"].startswith("errors.rod_length")
    r = client.post("/api/config/load", files={"file": ("bad.toml", b"[design\nx=1")})
    assert r.status_code == 422 and "bad.toml" in r.json()["message"] and "TOML" in r.json()["message"]
    r = client.post("/api/config/load", files={"file": ("k.toml", b"[design]\nrollr_radius = 6\n")})
    assert r.status_code == 422 and "roller_radius" in r.json()["message"]  # did you mean


def _run(client, b):
    import time

    job = client.post("/api/study/full", json=b).json()
    for _ in range(600):
        s = client.get(f"/api/study/{job['id']}").json()
        if s["state"] != "running":
            return s
        time.sleep(0.05)
    raise AssertionError("study did not finish")


def test_full_study_yield_is_the_library_s(client, defaults):
    from swingdrive.analysis.tolerance import monte_carlo
    from swingdrive.config import tolerances_from_table

    b = body(defaults, samples="800", seed="3", spec="40", confidence="90", study_combine="loaded")
    s = _run(client, b)
    assert s["state"] == "done"
    r = s["result"]
    d = Design()
    ref = monte_carlo(d, tolerances_from_table(defaults["tolerances"], d), samples=800, seed=3)
    p2p = ref.peak_to_peak * ARCSEC
    assert r["yield"] == pytest.approx(np.mean(p2p <= 40.0), abs=1e-12)  # the same assemblies, the same count
    lo, hi = r["yield_ci"]
    assert lo <= r["yield"] <= hi and r["confidence"] == 0.9
    for row in r["table"]:
        assert row["p95_ci"][0] <= row["p95"] <= row["p95_ci"][1]


def test_report_reports_the_study_shown_without_rerunning_it(client, defaults, monkeypatch):
    import swingdrive.analysis.tolerance as tol

    b = body(defaults, samples="300", seed="11")
    s = _run(client, b)

    def no_rerun(*a, **k):
        raise AssertionError("the report reran the Monte Carlo")

    monkeypatch.setattr(tol, "monte_carlo", no_rerun)
    r = client.post(f"/api/study/{s['id']}/report", json=b)
    assert r.status_code == 200, r.text[:300]
    assert "300 assemblies, seed 11" in r.text


def test_study_report_needs_a_finished_study(client, defaults):
    r = client.post("/api/study/nope/report", json=body(defaults))
    assert r.status_code == 422 and "study" in r.json()["message"]


def test_study_rejects_single_and_bad_spec(client, defaults):
    r = client.post("/api/study/full", json=body(defaults, study_combine="single"))
    assert r.status_code == 422 and r.json()["field"] == "options.study_combine"
    r = client.post("/api/study/full", json=body(defaults, spec="-3"))
    assert r.status_code == 422 and r.json()["field"] == "options.spec"


def test_rig_messages_name_the_page_controls(client, defaults, tmp_path):
    import json

    csv = b"t,in,out\n0,0,0\n0.001,1,0.1\n0.002,2,0.2\n"
    r = client.post("/api/rig/mapped", files={"file": ("r.csv", csv)}, data={"config": json.dumps(body(defaults)), "mapping": "{}"})
    assert r.status_code == 422 and r.json()["field"] == "rig.mapping"
    msg = r.json()["message"]
    assert "missing column" in msg and not re.search(r"--[a-z]", msg) and "box" in msg


def test_paper_figures_carry_the_stated_values(client, defaults):
    r = client.post("/api/paper", json=body(defaults)).json()
    stated = {f["group"]: f["stated_max_arcsec"] for f in r["figures"]}
    assert stated["rod_length"] == pytest.approx(0.037 * 3600) and stated["wg_eccentricity"] == pytest.approx(0.018 * 3600)
    from swingdrive.te.study import paper_study

    # the curves are the library's paper study (docs/model.md: its magnitudes do not reproduce the
    # stated ones, which is why the page draws the stated values on the figures)
    ref = {row["error"]: row for row in paper_study(Design(), models=("paper", "linear"), step_deg=1.0).rows}
    for f in r["figures"]:
        for c in f["curves"]:
            peak = max(abs(y) for y in c["y"] if y is not None)
            assert peak == pytest.approx(ref[f["group"]][f"{c['name']}_max_abs_deg"] * 3600, rel=1e-6, abs=1e-5)


def test_loaded_drive_endpoint(client, defaults):
    if not client.get("/api/features").json()["load"]:
        pytest.skip("swingdrive.load not installed")
    b = body(defaults, errors={})
    b["load"] = {"torque": "20", "rated_torque": "40", "allowable_pressure": "1800"}
    r = client.post("/api/load", json=b)
    assert r.status_code == 200, r.text[:300]
    j = r.json()
    assert j["allowable_pressure_MPa"] == 1800.0 and j["load_torque_Nm"] == 20.0
    f = np.array(j["cycle"]["force_ring_N"])
    assert f.shape[1] == j["teeth"] == 10 and (f >= 0).all()  # contacts push, never pull (MODEL.md sect. 9)
    t = np.array([p["torque_Nm"] for p in j["curve"]])
    assert t.min() == pytest.approx(-40) and t.max() == pytest.approx(40)
    b["load"] = {"face_width": "-1"}
    r = client.post("/api/load", json=b)
    assert r.status_code == 422 and "face_width" in r.json()["message"]
