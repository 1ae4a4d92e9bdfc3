"""A bounded load test of the web app (issue 14, item 16), against 127.0.0.1 only.

The app runs under uvicorn on a free loopback port. 20 clients send 10 requests each, a mix of
valid ones (design, TE, drawing) and user mistakes (bad values, unknown keys, server paths, broken
JSON and multipart), while a 2e6-assembly tolerance study is started and cancelled; two such rounds
follow a warm-up round. The test asserts behaviour, not speed: no 5xx, every error in the
``{"field", "message"}`` form, each study ends ``cancelled``, the server answers afterwards, and
the memory the app holds is back at its start level after the rounds: Python's own accounting
(tracemalloc, which numpy reports to) must not grow by more than
:data:`TRACED_GROWTH_LIMIT_MB`. A leak of one study's result arrays would be ~100 MB, of one round's
responses several MB. The figures (requests, status counts, wall time, latency percentiles, traced
memory, resident size) are printed; resident size is only printed, it also holds the allocator's
reusable free memory.
"""

from __future__ import annotations

import gc
import json
import os
import socket
import threading
import time
import tracemalloc
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

CLIENTS, REQUESTS = 20, 10  # 200 requests per round: enough to overlap every endpoint on a 2-core machine
HOST = "127.0.0.1"
ROUNDS = 2
# The app keeps the last 20 finished studies (a few kB each) and nothing per request: 2 MB is
# ~20x what it may hold legitimately and 1/50 of one leaked study's arrays.
TRACED_GROWTH_LIMIT_MB = 2.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS")


def _request(url, path, body=None, raw=None, ctype="application/json", method=None):
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    req = urllib.request.Request(url + path, data=data, method=method or ("POST" if data is not None else "GET"),
                                 headers={"content-type": ctype} if data is not None else {})
    t0 = time.perf_counter()
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            status, text = r.status, r.read()
    except urllib.error.HTTPError as e:
        status, text = e.code, e.read()
    return status, text, time.perf_counter() - t0


MIX = [  # (path, body or raw bytes, content type, expected status class)
    ("/api/design", {"design": {"ring_teeth": 12}}, None, 200),
    ("/api/te", {"design": {}, "errors": {"wg_eccentricity": {"magnitude": 0.006}}, "options": {"step_deg": 5}}, None, 200),
    ("/api/drawing", {"design": {}, "options": {"frames": 4}}, None, 200),
    ("/api/te", {"design": {"roller_radius": 30}}, None, 422),
    ("/api/te", {"desing": {}}, None, 422),
    ("/api/te", {"errors": {"wg_profile": {"table": "/etc/passwd"}}}, None, 422),
    ("/api/report", {"rig_id": ["x"]}, None, 422),
    ("/api/te", b"{not json", "application/json", 422),
    ("/api/rig", b"--xx\r\nbroken", "multipart/form-data; boundary=xx", 422),  # no file field
    ("/api/design", {"design": {"ring_teeth": 1e20}}, None, 422),
]


def _round(url, results):
    def client(k):
        for j in range(REQUESTS):
            path, body, ctype, expect = MIX[(k + j) % len(MIX)]
            if isinstance(body, bytes):
                status, text, dt = _request(url, path, raw=body, ctype=ctype)
            else:
                status, text, dt = _request(url, path, body)
            results.append((path, expect, status, text if status >= 400 else b"", dt))  # keep no large body

    threads = [threading.Thread(target=client, args=(k,)) for k in range(CLIENTS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)


@pytest.fixture(scope="module")
def server():
    import uvicorn

    from swingdrive.web.app import create_app

    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(create_app(), host=HOST, port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, name="load-test-server", daemon=True)
    thread.start()
    for _ in range(200):
        if srv.started:
            break
        time.sleep(0.05)
    else:
        pytest.fail("uvicorn did not start")
    yield f"http://{HOST}:{port}", thread
    srv.should_exit = True
    thread.join(timeout=10)


def _study_round(url):
    """One round: a long study started, 200 mixed requests while it runs, the study cancelled."""
    results = []
    t0 = time.perf_counter()
    study = json.loads(_request(url, "/api/study", {"design": {}, "tolerances": {},
                                                   "options": {"samples": 2_000_000, "model": "linear"}})[1])
    _round(url, results)
    cancel = _request(url, f"/api/study/{study['id']}/cancel", raw=b"", method="POST")
    return results, cancel, time.perf_counter() - t0


def _warm_up(url):
    """Each request of the mix once, and a study started and cancelled."""
    for path, body, ctype, _ in MIX:
        _request(url, path, raw=body, ctype=ctype) if isinstance(body, bytes) else _request(url, path, body)
    study = json.loads(_request(url, "/api/study", {"design": {}, "tolerances": {}, "options": {"samples": 2_000_000}})[1])
    time.sleep(0.5)
    _request(url, f"/api/study/{study['id']}/cancel", raw=b"", method="POST")


def test_the_app_under_load_serves_every_request_without_a_5xx_and_keeps_its_memory(server):
    url, thread = server
    _warm_up(url)  # imports (the study's modules), caches, thread pool
    gc.collect()
    tracemalloc.start()
    try:
        traced0 = tracemalloc.get_traced_memory()[0]
        rss = [_rss_mb(os.getpid())]
        results, cancels, walls = [], [], []
        for _ in range(ROUNDS):
            res, cancel, wall = _study_round(url)
            results += res
            cancels.append(cancel)
            walls.append(wall)
            rss.append(_rss_mb(os.getpid()))
        time.sleep(0.2)  # the last responses' buffers released by the server's threads
        gc.collect()
        traced1, traced_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    growth = (traced1 - traced0) / 2**20
    statuses = [s for _, _, s, _, _ in results]
    lat = np.array([dt for *_, dt in results]) * 1000
    print(f"\nload: {CLIENTS} clients x {REQUESTS} requests x {ROUNDS} rounds = {len(statuses)} requests, each round "
          f"with a 2e6-assembly study started and cancelled; wall per round {', '.join(f'{w:.2f}' for w in walls)} s; "
          f"latency p50 {np.percentile(lat, 50):.0f} ms, p95 {np.percentile(lat, 95):.0f} ms, max {lat.max():.0f} ms")
    print(f"load: status counts {dict(sorted({s: statuses.count(s) for s in set(statuses)}.items()))}")
    print(f"load: memory held (tracemalloc) {traced0 / 2**20:.2f} MB at the start, {traced1 / 2**20:.2f} MB after "
          f"(growth {growth:+.2f} MB, peak {traced_peak / 2**20:.1f} MB during the rounds)")
    print(f"load: resident size (this process) {rss[0]:.1f} MB after warm-up, after each round "
          f"{', '.join(f'{r:.1f}' for r in rss[1:])} MB")
    assert len(statuses) == ROUNDS * CLIENTS * REQUESTS
    assert all(s < 500 for s in statuses)
    for path, expect, status, text, _ in results:
        assert status == expect, (path, status, text[:200])
        if status >= 400:
            assert set(json.loads(text)) == {"field", "message"}
    for status, text, _ in cancels:
        assert status == 200 and json.loads(text)["state"] == "cancelled", text
    assert _request(url, "/api/version")[0] == 200  # still serving
    assert thread.is_alive()
    assert growth < TRACED_GROWTH_LIMIT_MB, (traced0, traced1)
