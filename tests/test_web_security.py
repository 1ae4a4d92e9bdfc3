"""The web app treats every request as untrusted (issue 14, items 2-4): no server path is ever read
on a request's say, no file content comes back in a message, every failure answers 4xx
``{"field", "message"}`` (never a 500 for a user's body), and the server binds the loopback
interface unless told otherwise."""

from __future__ import annotations

import json
import string

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swingdrive.exceptions import ConfigError
from swingdrive.web.validate import safe_filename

# an order-2 deviation of the WG body (2 lobes): a loaded TE of ~1 arcsec peak-to-peak (an order-1 one cancels)
TABLE = "angle_deg,deviation_mm\n0,0\n45,0.001\n90,0\n135,-0.001\n180,0\n225,0.001\n270,0\n315,-0.001\n"


def error_body(r, status=422):
    assert r.status_code == status, r.text
    j = r.json()
    assert set(j) == {"field", "message"}, j
    assert "Traceback" not in r.text
    return j


def serving(client):
    assert client.get("/api/version").status_code == 200


# --- 2. no server path, no file content -------------------------------------------------------------

@pytest.mark.parametrize("table", ["/etc/passwd", "../../etc/passwd", "wg.csv", "table-000000000000x", 12, ["a"]])
def test_a_request_cannot_name_a_server_file(client, table):
    j = error_body(client.post("/api/te", json={"errors": {"wg_profile": {"table": table}}}))
    assert j["field"] == "errors.wg_profile.table"
    assert "root:" not in j["message"]  # nothing of /etc/passwd
    serving(client)


def test_an_unknown_upload_id_is_refused(client):
    j = error_body(client.post("/api/te", json={"errors": {"wg_profile": {"table": "table-0123456789ab"}}}))
    assert "no such uploaded table" in j["message"]


def test_a_table_upload_is_used_by_its_id(client):
    r = client.post("/api/table", files={"file": ("wg.csv", TABLE.encode())})
    assert r.status_code == 200, r.text
    tid = r.json()["id"]
    assert r.json()["rows"] == 8 and abs(r.json()["max_abs_deviation_mm"] - 0.001) < 1e-15
    by_id = client.post("/api/te", json={"errors": {"wg_profile": {"table": tid}}, "options": {"step_deg": 5}}).json()
    inline = client.post("/api/te", json={"errors": {"wg_profile": {"table": {"csv": TABLE}}},
                                          "options": {"step_deg": 5}}).json()
    # the same table by upload or inline gives the same curve, and a non-zero one (the table is read)
    assert by_id["curves"] and by_id["curves"][0]["y"] == inline["curves"][0]["y"]
    assert max(abs(v) for v in by_id["curves"][0]["y"] if v is not None) > 0


@pytest.mark.parametrize("path, options", [
    ("/api/view", {"step_deg": 5}), ("/api/first-order", {"step_deg": 5}), ("/api/load", {"step_deg": 10}),
    ("/api/report", {"step_deg": 10, "samples": 50}),
])
def test_every_endpoint_that_reads_the_form_takes_an_uploaded_table(client, path, options):
    # an upload id is the one way to give a measured profile (never a server path); every endpoint that
    # reads the form's [errors] must accept it, as /api/te does (the page's own endpoints refused it)
    tid = client.post("/api/table", files={"file": ("wg.csv", TABLE.encode())}).json()["id"]
    r = client.post(path, json={"errors": {"wg_profile": {"table": tid}}, "options": options})
    assert r.status_code == 200, r.text[:500]
    serving(client)


def test_messages_about_an_uploaded_file_quote_neither_its_content_nor_the_server_path(client):
    secret = "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n"
    for r in (client.post("/api/table", files={"file": ("passwd", secret.encode())}),
              client.post("/api/te", json={"errors": {"wg_profile": {"table": {"csv": secret}}}})):
        j = error_body(r)
        assert "root" not in j["message"] and "daemon" not in j["message"]
        assert "swingdrive-web-" not in j["message"] and "/tmp" not in j["message"]
        assert "line 1 is not two numbers" in j["message"] or "line 2 is not two numbers" in j["message"]


# --- 4. no 500 for a user's body; one error form ---------------------------------------------------

@pytest.mark.parametrize("path, body, field, needle", [
    ("/api/report", {"rig_id": ["x"]}, "rig_id", "no such uploaded recording"),
    ("/api/report", {"rig_id": {"a": 1}}, "rig_id", "no such uploaded recording"),
    ("/api/te", {"design": []}, "design", "[design]: must be a table"),
    ("/api/te", {"design": "x"}, "design", "[design]: must be a table"),
    ("/api/te", {"desing": {"ring_teeth": 12}}, "desing", "did you mean 'design'"),
    ("/api/te", {"options": [1]}, "options", "[options]: must be a table"),
    ("/api/design", {"design": {"ring_teeth": "1e20"}}, "design.ring_teeth", "at most 1000 teeth"),
    ("/api/design", {"design": {"motion_law": "x" * 100_000}}, "design.motion_law", "(100000 characters)"),
])
def test_bad_bodies_are_422_naming_the_field(client, path, body, field, needle):
    j = error_body(client.post(path, json=body))
    assert j["field"] == field and needle in j["message"], j
    assert len(j["message"]) < 500
    serving(client)


@pytest.mark.parametrize("name", ["a" * 300 + ".csv", "a\x00b.csv", "../../x.csv", "\x00", "..", "a/b/c.csv.gz"])
def test_hostile_upload_names_never_give_a_500(client, name):
    r = client.post("/api/rig", files={"file": (name, b"time_s,input_deg,output_deg\n0,0,0\n")})
    assert r.status_code in (400, 422), r.text
    j = r.json()
    assert set(j) == {"field", "message"} and "\x00" not in j["message"] and len(j["message"]) < 600
    serving(client)


@pytest.mark.parametrize("content, ctype", [
    (b"--xx\r\nbroken", "multipart/form-data; boundary=xx"),
    (b"garbage", "multipart/form-data"),
    (b"\xff\xfe\x00", "multipart/form-data; boundary=--"),
    (b"[" * 100_000, "application/json"),
    (b'{"design": ' * 5000 + b"1" + b"}" * 5000, "application/json"),
])
def test_broken_bodies_answer_the_error_form(client, content, ctype):
    for path in ("/api/rig", "/api/te"):
        r = client.post(path, content=content, headers={"content-type": ctype})
        assert 400 <= r.status_code < 500, (path, r.status_code, r.text[:200])
        assert set(r.json()) == {"field", "message"}
    serving(client)


def test_unknown_routes_and_methods_answer_the_error_form(client):
    error_body(client.get("/api/nothing"), 404)
    error_body(client.get("/api/te"), 405)


def test_an_oversized_body_is_refused_by_its_length(client):
    r = client.post("/api/te", content=b"{}", headers={"content-type": "application/json", "content-length": str(2**30)})
    assert error_body(r, 413)["message"].startswith("request: the body has 1073741824 bytes")


def test_safe_filename():
    assert safe_filename("../../etc/passwd") == "passwd"
    assert safe_filename("a\x00b.csv") == "ab.csv"
    long = safe_filename("x" * 300 + ".csv.gz")
    assert len(long) == 120 and long.endswith(".csv.gz")
    assert safe_filename("", "recording.csv") == "recording.csv"


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=False, allow_infinity=False),
              st.text(string.printable, max_size=12)),
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(string.ascii_lowercase + "_", max_size=18), c, max_size=5)),
    max_leaves=25)
keys = st.sampled_from(["design", "errors", "tolerances", "options", "rig_id", "desing", "rig"])
design_keys = st.sampled_from(["ring_teeth", "waves", "roller_radius", "base_radius", "swing_coefficient", "motion_law", "x"])
bodies = st.one_of(
    json_values,
    st.dictionaries(keys, json_values, max_size=4),
    st.fixed_dictionaries({"design": st.dictionaries(design_keys, json_values, max_size=3)}),
    st.fixed_dictionaries({"errors": st.dictionaries(st.sampled_from(["wg_eccentricity", "wg_profile", "rod_length"]),
                                                     json_values, max_size=2)}),
)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.sampled_from(["/api/design", "/api/te", "/api/drawing", "/api/report"]), bodies)
def test_fuzzed_bodies_never_give_a_500(client, path, body):
    # Property: any JSON body is answered 200 or 4xx {"field", "message"}, never a 5xx.
    if path == "/api/te":
        body = {**body, "options": {"step_deg": 10}} if isinstance(body, dict) and not isinstance(body.get("options"), dict) else body
    if path == "/api/report" and isinstance(body, dict):
        body = {**body, "options": {"samples": 10, "step_deg": 10}}
    if path == "/api/drawing" and isinstance(body, dict):
        body = {**body, "options": {"frames": 2}}
    r = client.post(path, content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code < 500, (body, r.text[:300])
    if r.status_code >= 400:
        assert set(r.json()) == {"field", "message"}


# --- 3. the server's address ------------------------------------------------------------------------

def test_serve_binds_loopback_unless_allowed(capsys):
    from swingdrive.cli.main import main
    from swingdrive.cli.report_cmds import serve_host

    assert serve_host("127.0.0.1", False) == "127.0.0.1"
    with pytest.raises(ConfigError, match=r"--host='0.0.0.0': the web app has no authentication; .* add --allow-remote"):
        serve_host("0.0.0.0", False)
    assert serve_host("0.0.0.0", True) == "0.0.0.0"
    assert main(["serve", "--host", "0.0.0.0"]) == 2
    assert "--allow-remote" in capsys.readouterr().err


def test_the_study_report_refuses_a_rig_id_that_is_not_an_uploaded_recording(client):
    # the study report checks rig_id after finding its study: a list or an object there must be a 422
    # like on /api/report, not a 500 (it was: a list is not hashable)
    import time

    r = client.post("/api/study/full", json={"options": {"samples": "64", "seed": "1"}})
    assert r.status_code == 200, r.text
    job = r.json()["id"]
    t0 = time.monotonic()
    while client.get(f"/api/study/{job}").json()["state"] == "running":
        assert time.monotonic() - t0 < 60, "study did not finish"
        time.sleep(0.05)
    for rig_id in (["x"], {"a": 1}, "no-such-id"):
        j = error_body(client.post(f"/api/study/{job}/report", json={"rig_id": rig_id}))
        assert j["field"] == "rig_id" and "no such uploaded recording" in j["message"], j
    serving(client)
