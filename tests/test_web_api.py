"""The web app's JSON API without a browser (FastAPI TestClient): results are the library's,
user mistakes come back as 422 {field, message}, and the server keeps serving after any of them."""

from __future__ import annotations

import io
import math
import re
import time

import numpy as np
import pytest

from swingdrive.design import Design

ARCSEC = 180 / math.pi * 3600
# the `client` (TestClient; fastapi and httpx are in the test extra: a missing one is a failure) and
# `defaults` fixtures: tests/conftest.py


def form_body(defaults, **design):
    """What the page sends: every field as typed text."""
    d = {k: str(v) for k, v in defaults["design"].items()}
    d.update({k: str(v) for k, v in design.items()})
    return {"design": d, "errors": defaults["errors"], "options": {"model": "linear", "combine": "loaded", "tooth": "0", "step_deg": "2"}}


def assert_serving(client, defaults):
    r = client.post("/api/design", json=form_body(defaults))
    assert r.status_code == 200 and r.json()["summary"]["movable_teeth"] == 10


def test_page_and_static_files(client):
    r = client.get("/")
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    assert '<script src="/static/app.js">' in r.text and 'name="design.roller_radius"' in r.text
    assert client.get("/static/app.js").status_code == 200
    assert client.get("/static/style.css").status_code == 200


def test_defaults_are_the_paper_drive(defaults):
    assert defaults["design"] == Design().to_dict()
    assert defaults["errors"]["rod_length"] == 0.006  # Wei 2020, sect. 5
    assert defaults["features"] == {"study": True, "rig": True}


def test_design_summary_is_the_library_s(client, defaults):
    from swingdrive.kinematics import design_summary

    s = client.post("/api/design", json=form_body(defaults, swing_coefficient="0.2")).json()["summary"]
    ref = design_summary(Design(swing_coefficient=0.2))
    assert s["ring_undercut_margin_mm"] == pytest.approx(ref["ring_undercut_margin_mm"], rel=1e-12)
    assert s["beta_max_deg"] == pytest.approx(ref["beta_max_deg"], rel=1e-12)


def test_te_curves_are_the_library_s(client, defaults):
    from swingdrive.config import errors_from_table
    from swingdrive.te import transmission_error

    body = form_body(defaults)
    r = client.post("/api/te", json=body).json()
    names = [c["name"] for c in r["curves"]]
    assert names == ["wg_profile", "wg_eccentricity", "rod_eccentricity", "rod_length", "ring_eccentricity", "ring_profile", "combined"]
    d = Design()
    err = errors_from_table(defaults["errors"], d)
    ref = transmission_error(d, err, model="linear", combine="loaded", step_deg=2.0)
    comb = r["curves"][-1]
    y = np.array([np.nan if v is None else v for v in comb["y"]])
    assert len(y) == ref.te.size
    assert np.array_equal(np.isnan(y), ~ref.valid)  # masked points are null, never numbers
    np.testing.assert_allclose(y[ref.valid], ref.te[ref.valid] * ARCSEC, atol=1e-5)  # rounded to 1e-5 arcsec
    np.testing.assert_allclose(comb["x"], np.degrees(ref.ring_angle), atol=1e-4)
    row = r["table"][-1]
    assert row["name"] == "combined" and row["max_abs_arcsec"] == pytest.approx(ref.max_abs() * ARCSEC, rel=1e-12)


def test_a_parameter_change_changes_the_te(client, defaults):
    a = client.post("/api/te", json=form_body(defaults)).json()["table"][-1]["peak_to_peak_arcsec"]
    b = client.post("/api/te", json=form_body(defaults, swing_coefficient="0.15")).json()["table"][-1]["peak_to_peak_arcsec"]
    assert a != pytest.approx(b, rel=1e-3)


def test_no_errors_means_no_te(client, defaults):
    body = form_body(defaults)
    body["errors"] = {}
    r = client.post("/api/te", json=body).json()
    assert r["curves"] == [] and "every error is zero" in r["message"]


def test_drawing_frames_are_the_mesh_state(client, defaults):
    from swingdrive.kinematics import mesh_state

    r = client.post("/api/drawing", json={**form_body(defaults), "options": {"frames": "36"}}).json()
    f = r["frames"]
    assert np.shape(f["O1"]) == (36, 10, 2) and np.shape(f["lift"]) == (36, 10)
    phi = np.radians(f["wg_angle_deg"])
    st = mesh_state(Design(), phi)
    np.testing.assert_allclose(f["O1"], st.O1, atol=5e-4)  # rounded to 1 um for the screen
    np.testing.assert_allclose(f["N"], st.N, atol=5e-4)
    assert f["lift"] == st.lift.tolist()
    np.testing.assert_allclose(f["ring_angle_deg"], np.asarray(f["wg_angle_deg"]) / 6.0)  # ratio i = 6, same sense


BAD_INPUTS = [
    ({"design": {"roller_radius": "abc"}}, "design.roller_radius", r"roller_radius='abc': must be a number"),
    ({"design": {"roller_radius": ""}}, "design.roller_radius", r"roller_radius='': must be a number"),
    ({"design": {"roller_radius": "30"}}, "design.roller_radius", r"the roller would not fit"),
    ({"design": {"ring_teeth": "2"}}, "design.ring_teeth", r"ring_teeth=2: must exceed waves=2"),
    ({"design": {"ring_teeth": "12.5"}}, "design.ring_teeth", r"must be an integer tooth count"),
    ({"design": {"motion_law": "sine"}}, "design.motion_law", r"motion_law='sine': unknown"),
    ({"design": {"swing_coefficient": "-0.1"}}, "design.swing_coefficient", r"must be a positive finite number"),
    ({"design": {"bogus": "1"}}, "design", r"\[design\]: unknown key 'bogus'"),
    ({"errors": {"wg_eccentricity": {"magnitude": "-1"}}}, "errors.wg_eccentricity.magnitude", r"must not be negative"),
    ({"errors": {"rod_length": "x"}}, "errors.rod_length", r"must be a number"),
    ({"errors": {"rod_lenght": "0.1"}}, "errors", r"did you mean 'rod_length'"),
    ({"options": {"model": "quadratic"}}, "options.model", r"model='quadratic': choose one of paper, linear, exact"),
    ({"options": {"tooth": "10"}}, "options.tooth", r"tooth=10: must be an integer in \[0, 9\]"),
    ({"options": {"step_deg": "0"}}, "options.step_deg", r"step_deg=0: must be a number from"),
    ({"design": "not a table"}, "design", r"\[design\]: must be a table"),
]


@pytest.mark.parametrize("patch, field, message", BAD_INPUTS)
def test_bad_input_is_a_field_message_and_the_server_keeps_serving(client, defaults, patch, field, message):
    body = form_body(defaults)
    for section, value in patch.items():
        if isinstance(value, dict) and isinstance(body.get(section), dict):
            body[section] = {**body[section], **value}
        else:
            body[section] = value
    if "tooth" in patch.get("options", {}):
        body["options"]["combine"] = "single"
    r = client.post("/api/te", json=body)
    assert r.status_code == 422
    j = r.json()
    assert j["field"] == field
    assert re.search(message, j["message"]), j["message"]
    assert "Traceback" not in r.text
    assert_serving(client, defaults)


@pytest.mark.parametrize("content", [b"{not json", b"[1, 2]", b""])
def test_malformed_bodies(client, defaults, content):
    r = client.post("/api/te", content=content, headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json()["message"].startswith("request")
    assert_serving(client, defaults)


def test_an_internal_error_is_a_500_message_and_the_server_keeps_serving(client, defaults, monkeypatch):
    import swingdrive.kinematics

    def broken(design):
        raise RuntimeError("simulated bug")

    monkeypatch.setattr(swingdrive.kinematics, "design_summary", broken)
    r = client.post("/api/design", json=form_body(defaults))
    assert r.status_code == 500 and r.json() == {"field": None, "message": "internal error: RuntimeError: simulated bug"}
    monkeypatch.undo()
    assert_serving(client, defaults)


def test_profile_downloads(client, defaults, tmp_path):
    import ezdxf

    from swingdrive.io.export import export_profiles

    r = client.post("/api/profile.dxf", json=form_body(defaults))
    assert r.status_code == 200 and 'filename="swingdrive_profiles.dxf"' in r.headers["content-disposition"]
    path = tmp_path / "p.dxf"
    path.write_bytes(r.content)
    doc = ezdxf.readfile(path)
    polys = {e.dxf.layer: e for e in doc.modelspace().query("LWPOLYLINE")}
    ref = export_profiles(Design(), tmp_path / "ref.dxf")
    assert set(polys) == {"WG", "RING"}
    assert all(p.closed for p in polys.values())
    assert len(polys["WG"]) == ref["members"]["wg"]["vertices"] and len(polys["RING"]) == ref["members"]["ring"]["vertices"]
    r = client.post("/api/profile.csv", json={**form_body(defaults), "options": {"member": "ring"}})
    lines = r.text.splitlines()
    assert lines[0] == "member,x_mm,y_mm" and all(line.startswith("ring,") for line in lines[1:])
    assert len(lines) - 1 == ref["members"]["ring"]["vertices"]


def test_undercut_profile_download_is_refused_with_a_message(client, defaults):
    r = client.post("/api/profile.dxf", json=form_body(defaults, swing_coefficient="0.26"))
    assert r.status_code == 422
    assert r.json()["field"] == "design.swing_coefficient" and "undercut" in r.json()["message"]
    assert_serving(client, defaults)


def _wait(client, job_id, timeout=20.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        s = client.get(f"/api/study/{job_id}").json()
        if s["state"] != "running":
            return s
        time.sleep(0.05)
    raise AssertionError("study did not finish")


def test_study_equals_the_library_monte_carlo(client, defaults):
    from swingdrive.analysis.tolerance import monte_carlo
    from swingdrive.config import tolerances_from_table

    tol = {"rod_length": {"tolerance": "0.006"}, "ring_eccentricity": {"tolerance": "0.01"}}
    r = client.post("/api/study", json={**form_body(defaults), "tolerances": tol, "options": {"samples": "3000", "seed": "7"}})
    assert r.status_code == 200
    s = _wait(client, r.json()["id"])
    assert s["state"] == "done" and s["done"] == s["total"] == 3000
    ref = monte_carlo(Design(), tolerances_from_table({"rod_length": {"tolerance": 0.006}, "ring_eccentricity": {"tolerance": 0.01}}, Design()),
                      samples=3000, seed=7)
    summ = ref.summary()["peak_to_peak_deg"]
    # chunked evaluation draws the same assemblies as the library's single call (per-block random streams)
    assert s["result"]["p95_arcsec"] == pytest.approx(summ["p95"] * 3600, rel=1e-12)
    assert s["result"]["table"][0]["mean"] == pytest.approx(summ["mean"] * 3600, rel=1e-12)
    assert sum(s["result"]["histogram"]["counts"]) == 3000


def test_study_progress_and_cancel(client, defaults):
    r = client.post("/api/study", json={**form_body(defaults), "options": {"samples": "2000000"}})
    job = r.json()["id"]
    seen = []
    for _ in range(200):
        s = client.get(f"/api/study/{job}").json()
        seen.append(s["done"])
        if s["done"] > 0:
            break
        time.sleep(0.02)
    assert seen == sorted(seen)  # progress only grows
    c = client.post(f"/api/study/{job}/cancel").json()
    assert c["state"] == "cancelled"
    assert 0 < c["done"] < 2_000_000 and "cancelled after" in c["message"]
    assert_serving(client, defaults)


def test_study_mistakes(client, defaults):
    bad_tol = {**form_body(defaults), "tolerances": {"rod_length": {"tolerance": "-1"}}}
    r = client.post("/api/study", json=bad_tol)
    assert r.status_code == 422 and r.json()["field"].startswith("tolerances.rod_length")
    r = client.post("/api/study", json={**form_body(defaults), "options": {"samples": "0"}})
    assert r.status_code == 422 and r.json()["field"] == "options.samples"
    r = client.post("/api/study", json={**form_body(defaults), "options": {"samples": "5000", "model": "exact"}})
    assert r.status_code == 422 and "samples=5000" in r.json()["message"]  # the exact model is limited to small studies
    r = client.get("/api/study/nonexistent")
    assert r.status_code == 422 and "no such study" in r.json()["message"]
    assert_serving(client, defaults)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from swingdrive.rig.synth import VirtualRig, write_recording
    from swingdrive.rig.virtual import simulate_config
    from swingdrive.te import paper_errors

    d = Design()
    path = tmp_path_factory.mktemp("rig") / "run1.csv"
    return write_recording(path, simulate_config(d, paper_errors(d), VirtualRig(duration_s=1.0, sample_rate_hz=5000), model="linear"))


def test_rig_upload_and_report(client, defaults, recording):
    import json

    from swingdrive.rig.analysis import analyze_file

    cfg = json.dumps(form_body(defaults))
    with open(recording, "rb") as fh:
        r = client.post("/api/rig", files={"file": ("run1.csv", fh, "text/csv")}, data={"config": cfg})
    assert r.status_code == 200, r.text
    j = r.json()
    ref = analyze_file(recording, Design())
    assert j["summary"]["source"] == "run1.csv"
    assert j["summary"]["te_peak_to_peak_arcsec"] == pytest.approx(ref.te_peak_to_peak_deg * 3600, rel=1e-12)
    assert [c["name"] for c in j["curves"]] == ["rig", "model"]
    from swingdrive.config import errors_from_table
    from swingdrive.rig.compare import compare_with_model

    cmp = compare_with_model(ref, Design(), errors_from_table(defaults["errors"], Design()), model="linear", combine="loaded")
    assert j["comparison"]["max_diff_arcsec"] == pytest.approx(cmp.max_diff_deg * 3600, rel=1e-9)
    assert j["comparison"]["correlation"] == pytest.approx(cmp.correlation, rel=1e-9)
    rep = client.post("/api/report", json={**form_body(defaults), "rig_id": j["id"]})
    assert rep.status_code == 200 and '<section id="rig">' in rep.text and '<section id="te">' in rep.text
    assert "recording run1.csv." in rep.text  # the user's file name, not the server's temporary path


@pytest.mark.parametrize("name, content, message", [
    ("notes.txt", b"hello", r"a recording is a \.csv, \.csv\.gz or \.parquet file"),
    ("empty.csv", b"", r"empty\.csv"),
    ("cols.csv", b"a,b\n1,2\n3,4\n", r"missing column|time_s"),
])
def test_bad_recordings_are_messages(client, defaults, name, content, message):
    import json

    r = client.post("/api/rig", files={"file": (name, io.BytesIO(content), "text/csv")}, data={"config": json.dumps(form_body(defaults))})
    assert r.status_code == 422
    j = r.json()
    assert j["field"] == "rig.file" and re.search(message, j["message"]), j["message"]
    assert "swingdrive-web-" not in j["message"]  # the server's temporary path is not shown
    assert_serving(client, defaults)


def test_report_download(client, defaults):
    r = client.post("/api/report", json=form_body(defaults))
    assert r.status_code == 200 and 'filename="swingdrive_report.html"' in r.headers["content-disposition"]
    assert r.text.startswith("<!DOCTYPE html>") and '<section id="drawing">' in r.text
    r = client.post("/api/report", json={**form_body(defaults), "rig_id": "nope"})
    assert r.status_code == 422 and "no such uploaded recording" in r.json()["message"]
