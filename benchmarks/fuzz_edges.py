"""Fuzzing at the edges (issue 14): mutated configs, output paths, web bodies, rig files, CLI options.

Each class runs seeded random cases against the public entry points and counts what happened:
``accepted`` (a result), ``refused`` (a one-line user error: SwingdriveError, exit 2/3, HTTP 4xx)
and ``crash`` (anything else: a traceback, a 5xx, a modified input, a hang beyond the time
limit). A crash is printed with its case so it can be replayed. Usage::

    python benchmarks/fuzz_edges.py [--quick] [--seed N] [--cases N]

The figures are counts, not timings; ``--quick`` runs a few cases per class (for the test suite).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import random
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from swingdrive.exceptions import SwingdriveError  # noqa: E402

BASE_CONFIG = """[design]
ring_teeth = 12
waves = 2
distribution_radius = 48.0
rod_length = 12.0
base_radius = 40.0
roller_radius = 6.0
swing_coefficient = 0.18

[errors]
wg_eccentricity = {magnitude = 0.006, phase_deg = 60}
rod_length = [0.006, 0, 0, 0, 0, 0, 0, 0, 0, 0]
ring_profile = {form = 0.006, radial = 0.0, pitch = 0.0}

[tolerances]
wg_eccentricity = {tolerance = 0.006, cost = 1.0}
rod_length = {tolerance = 0.006, distribution = "normal"}
wg_profile = {constant = {tolerance = 0.004}, harmonics = [{order = 2, tolerance = 0.003}]}
"""
JUNK = ["", "[", "]", "{", "}", "=", '"', "'", "\x00", "\n", "[[", "1e999", "-1e999", "nan", "inf", "-0", "0",
        "9" * 25, "1e20", "-1", "true", "[]", "{}", "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[", "\n[design]\n",
        "\n[errors]\n", "\n[rig]\n", "\n[desing]\n", "table = '/etc/passwd'", "ring_teeth = 100002", "waves = 0",
        "x" * 5000, "\u00e9", "\ufeff", "\r\n", "# comment", "= = =", "a.b.c = 1"]
NUMBERS = ["0", "-1", "1e-300", "1e300", "1e20", "9223372036854775807", "0.5", "12", "13", "2", "1000", "1001",
           "nan", "inf", "-0.0", "3.0", "1e-3", "100002"]


CASE_WATCHDOG_S = 120  # a case still running after this is a hang: its stack is printed to stderr


def classify(counts, findings, name, fn, case):
    import faulthandler

    faulthandler.dump_traceback_later(CASE_WATCHDOG_S, exit=False)
    try:
        fn()
        counts["accepted"] += 1
    except SwingdriveError:
        counts["refused"] += 1
    except SystemExit as exc:
        counts["refused" if exc.code in (0, 2, 3) else "crash"] += 1
    except Exception as exc:  # noqa: BLE001 (a finding)
        counts["crash"] += 1
        findings.append((name, f"{type(exc).__name__}: {str(exc)[:160]}", repr(case)[:200],
                         traceback.format_exc().splitlines()[-3:]))
    finally:
        faulthandler.cancel_dump_traceback_later()


def mutate(text: str, rng: random.Random) -> str:
    for _ in range(rng.randint(1, 3)):
        k = rng.randrange(len(text) + 1)
        op = rng.random()
        if op < 0.5:
            text = text[:k] + rng.choice(JUNK) + text[k:]
        elif op < 0.75:
            text = text[:k] + text[k + rng.randint(1, 20):]
        else:  # replace a number with another
            import re

            nums = list(re.finditer(r"-?\d+(\.\d+)?", text))
            if nums:
                m = rng.choice(nums)
                text = text[:m.start()] + rng.choice(NUMBERS) + text[m.end():]
    return text


# --- classes --------------------------------------------------------------------------------------

def fuzz_configs(n, rng, work):
    from swingdrive.config import errors_from_table, load_config
    from swingdrive.kinematics import design_summary

    counts, findings = Counter(), []
    for i in range(n):
        text = mutate(BASE_CONFIG, rng)
        p = work / f"c{i % 50}.toml"
        p.write_bytes(text.encode("utf-8", "surrogatepass"))

        def run():
            cfg = load_config(p)
            design_summary(cfg.design)
            errors_from_table(cfg.errors, cfg.design, base_dir=work)

        classify(counts, findings, "config", run, text)
    return counts, findings


def _sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest() if Path(p).is_file() else None


def fuzz_paths(n, rng, work):
    """Output options given awkward paths, some resolving to the command's inputs."""
    from swingdrive.cli.main import main

    counts, findings = Counter(), []
    cfg = work / "in.toml"
    cfg.write_text("[design]\n[errors]\nwg_eccentricity = {magnitude = 0.006}\n")
    (work / "sub").mkdir(exist_ok=True)
    with contextlib.suppress(FileExistsError):
        (work / "link.csv").symlink_to(cfg)
    with contextlib.suppress(FileExistsError):
        os.link(cfg, work / "hard.csv")
    pieces = [str(cfg), str(work / "link.csv"), str(work / "hard.csv"), str(work / "sub"), str(work / "sub") + "/",
              str(work / "nodir" / "x.csv"), "", " ", str(work / ("a" * 300 + ".csv")), str(work / "ok.csv"),
              str(work / "ok.png"), str(work / "ok.svg"), "/dev/full", "/dev/null", str(work / "x.png/"),
              str(work / "sub" / ".." / "in.toml"), str(work / "é.csv"), "-", str(work / "ok.dxf")]
    commands = [["te", str(cfg), "--step-deg", "10", "--csv"], ["te", str(cfg), "--step-deg", "10", "--plot"],
                ["profile", str(cfg), "--out"], ["tolerance", str(cfg), "--samples", "20", "--quiet", "--csv"],
                ["verify", str(cfg), "--step-deg", "30", "--plot"], ["draw", str(cfg), "--out"],
                ["paper", "--models", "linear", "--step-deg", "5", "--out"], ["design", str(cfg), "--json"]]
    before = _sha(cfg)
    for _ in range(n):
        argv = list(rng.choice(commands))
        if argv[-1].startswith("--"):
            argv.append(rng.choice(pieces))
        err = io.StringIO()

        def run():
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                code = main(argv)
            text = err.getvalue()
            if "Traceback" in text or (code not in (0,) and not text.startswith("swingdrive: error: ")):
                raise AssertionError(f"exit {code}: {text[:200]}")
            if _sha(cfg) != before:
                raise AssertionError("the input config was modified")
            if code != 0:
                raise SystemExit(2)

        classify(counts, findings, "path", run, argv)
        if _sha(cfg) != before:  # restore, so one finding does not hide the next
            cfg.write_text("[design]\n[errors]\nwg_eccentricity = {magnitude = 0.006}\n")
            before = _sha(cfg)
    return counts, findings


def _random_json(rng, depth=0):
    r = rng.random()
    if depth > 3 or r < 0.35:
        return rng.choice([None, True, 0, -1, 1e20, 1.5, "12", "x", "", "1e999", "nan", [], {}, "/etc/passwd",
                           2**63, -2**63, "a" * 2000, "table-0123456789ab", {"csv": "0,0\n1,1"}])
    if r < 0.6:
        return [_random_json(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    keys = ["design", "errors", "tolerances", "options", "rig_id", "ring_teeth", "waves", "roller_radius", "wg_profile",
            "table", "magnitude", "phase_deg", "samples", "step_deg", "model", "combine", "frames", "member", "x",
            "wg_eccentricity", "rod_length", "harmonics", "order", "amplitude", "tooth", "seed", "desing"]
    return {rng.choice(keys): _random_json(rng, depth + 1) for _ in range(rng.randint(0, 4))}


def fuzz_web(n, rng, work):
    from fastapi.testclient import TestClient

    from swingdrive.web.app import create_app

    counts, findings = Counter(), []
    paths = ["/api/design", "/api/te", "/api/drawing", "/api/report", "/api/study", "/api/profile.csv", "/api/rig",
             "/api/table"]
    with TestClient(create_app(), raise_server_exceptions=False) as client:
        for _ in range(n):
            path = rng.choice(paths)
            body = _random_json(rng)
            if isinstance(body, dict) and rng.random() < 0.6:
                body.setdefault("design", {})
                body["options"] = {"step_deg": 10, "samples": 20, "frames": 2, **(body.get("options") if isinstance(body.get("options"), dict) else {})}
            case = (path, body)

            def run():
                if path in ("/api/rig", "/api/table"):
                    name = rng.choice(["r.csv", "a" * 300 + ".csv", "a\x00b.csv", "../x.csv", "", "t.parquet", "x.csv.gz"])
                    data = rng.choice([b"", b"time_s,input_deg,output_deg\n0,0,0\n1,1,0.1\n", os.urandom(200),
                                       b"0,0\n90,1\n180,0\n270,-1\n", b"\x1f\x8b\x08\x00junk"])
                    r = client.post(path, files={"file": (name, data)}, data={"config": json.dumps(body)[:5000]})
                elif rng.random() < 0.1:
                    r = client.post(path, content=json.dumps(body)[: rng.randint(0, 40)].encode(),
                                    headers={"content-type": rng.choice(["application/json", "multipart/form-data"])})
                else:
                    r = client.post(path, content=json.dumps(body), headers={"content-type": "application/json"})
                if r.status_code >= 500:
                    raise AssertionError(f"HTTP {r.status_code}: {r.text[:200]}")
                if r.status_code >= 400:
                    j = r.json()
                    if set(j) != {"field", "message"}:
                        raise AssertionError(f"error body {j}")
                    if "root:" in j["message"] or "swingdrive-web-" in j["message"]:
                        raise AssertionError(f"leak: {j['message'][:200]}")
                    raise SystemExit(2)

            classify(counts, findings, "web", run, case)
        for job in list(client.app.state.jobs.values()):
            job.cancel()
    return counts, findings


def fuzz_rig(n, rng, work):
    from swingdrive.cli.main import main
    from swingdrive.design import Design
    from swingdrive.rig.analysis import analyze_file

    counts, findings = Counter(), []
    rec = work / "base.csv"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        main(["rig", "simulate", "--orders", "12:40", "--out", str(rec), "--duration-s", "0.3"])
    lines = rec.read_text().splitlines()
    design = Design()
    for i in range(n):
        ls = list(lines)
        for _ in range(rng.randint(1, 3)):
            op = rng.random()
            k = rng.randrange(1, len(ls))
            if op < 0.25:
                cells = ls[k].split(",")
                cells[rng.randrange(len(cells))] = rng.choice(NUMBERS + ["", "x", "1e18", "-1e18", "NaN", '""'])
                ls[k] = ",".join(cells)
            elif op < 0.4:
                ls = ls[:k]
            elif op < 0.5:
                ls.insert(k, ls[k])
            elif op < 0.6:
                ls[0] = rng.choice(['"time_s","input_deg","input_deg"', '"","input_deg","output_deg"', "a,b,c", "", '"time_s"'])
            elif op < 0.7:
                ls[k], ls[k - 1] = ls[k - 1], ls[k]
            elif op < 0.8:
                ls.insert(k, ",,,")
            else:
                ls[k] = ls[k] + ",1"
        data = ("\n".join(ls) + "\n").encode()
        kind = rng.random()
        if kind < 0.3:
            import gzip

            data = gzip.compress(data)
            data = data[: rng.randint(10, len(data))] if rng.random() < 0.5 else data
            p = work / f"r{i % 20}.csv.gz"
        else:
            if kind < 0.4:
                b = bytearray(data)
                for _ in range(5):
                    b[rng.randrange(len(b))] = rng.randrange(256)
                data = bytes(b)
            p = work / f"r{i % 20}.csv"
        p.write_bytes(data)
        classify(counts, findings, "rig", lambda: analyze_file(p, design, progress=False), f"{p.name}: {ls[:3]}...")
    return counts, findings


def fuzz_options(n, rng, work):
    """Numeric CLI options given awkward values (no traceback, no hang)."""
    from swingdrive.cli.main import main

    counts, findings = Counter(), []
    specs = [["te", "--step-deg"], ["te", "--wg-angle"], ["te", "--tooth"], ["kinematics", "--wg-angle"],
             ["kinematics", "--tooth"], ["tolerance", "--quiet", "--samples"], ["tolerance", "--quiet", "--samples", "20", "--seed"],
             ["tolerance", "--quiet", "--samples", "20", "--orders"], ["tolerance", "--quiet", "--samples", "20", "--scheduler"],
             ["tolerance", "--quiet", "--samples", "20", "--step-deg"], ["verify", "--step-deg"], ["profile", "--out", str(work / "p.csv"), "--chord-tol"],
             ["draw", "--out", str(work / "d.png"), "--dpi"], ["report", "--out", str(work / "r.html"), "--samples"],
             ["sensitivity", "--method", "oat", "--step-deg"], ["paper", "--out", str(work / "paper"), "--models"],
             ["serve", "--port"], ["serve", "--host"]]
    values = NUMBERS + ["", ",", "1,2,x", "a", "-", "1e-9", "5e7", "0x10", " 1 ", "1,,2", "tcp://", "local:1",
                        "99999", "127.0.0.2", "0.0.0.0", "paper,,", "360", "1e9"]
    for _ in range(n):
        spec = rng.choice(specs)
        value = rng.choice(values)
        if spec[-1] == "--step-deg" and value in ("1e-300", "1e-9", "1e-3", "0.5"):
            value = "1e-9"  # a fine grid must be refused by its size, not run
        if spec[-1] == "--samples" and spec[0] in ("tolerance", "report") and value in ("1e20", "9223372036854775807", "1e300", "5e7", "1e9", "100002", "1000", "1001"):
            value = "5e11"  # above MAX_SAMPLES (1e10): must be refused; a 5e9 run is allowed (half a day)
        if spec[0] == "serve" and value.isdigit() and 1 <= int(value) <= 65535 and value not in ("0",):
            value = "0"  # never start the server from the fuzzer
        if spec[-1] == "--host":
            spec = spec + [value, "--port", "0"]
            argv = spec
        else:
            argv = spec + [value]
        err = io.StringIO()

        def run():
            t0 = time.monotonic()
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                code = main(argv)
            text = err.getvalue()
            if "Traceback" in text or (code != 0 and not text.startswith("swingdrive: error: ")):
                raise AssertionError(f"exit {code}: {text[:200]}")
            if time.monotonic() - t0 > 60:
                raise AssertionError("took more than 60 s")
            if code != 0:
                raise SystemExit(2)

        classify(counts, findings, "option", run, argv)
    return counts, findings


CLASSES = {"configs": fuzz_configs, "paths": fuzz_paths, "web": fuzz_web, "rig": fuzz_rig, "options": fuzz_options}
DEFAULT_CASES = {"configs": 2000, "paths": 300, "web": 600, "rig": 400, "options": 300}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few cases per class")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", type=int, default=None, help="cases per class (default: per class, see DEFAULT_CASES)")
    ap.add_argument("--only", default=None, help="comma-separated classes")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    total_crash = 0
    names = args.only.split(",") if args.only else list(CLASSES)
    with tempfile.TemporaryDirectory(prefix="swingdrive-fuzz-") as tmp:
        for name in names:
            n = 5 if args.quick else (args.cases or DEFAULT_CASES[name])
            rng = random.Random(f"{args.seed}-{name}")
            work = Path(tmp) / name
            work.mkdir()
            t0 = time.perf_counter()
            here = os.getcwd()
            os.chdir(work)  # relative outputs (`--out -`, a default report.html) land in the temporary folder
            try:
                counts, findings = CLASSES[name](n, rng, work)
            finally:
                os.chdir(here)
            dt = time.perf_counter() - t0
            print(f"fuzz {name}: {n} cases in {dt:.1f} s: accepted {counts['accepted']}, refused {counts['refused']}, "
                  f"crash {counts['crash']}", flush=True)
            kinds = Counter(f[1].split(":")[0] + ": " + f[1].split(":", 1)[-1][:60] for f in findings)
            for kind, c in kinds.most_common(10):
                example = next(f for f in findings if (f[1].split(":")[0] + ": " + f[1].split(":", 1)[-1][:60]) == kind)
                print(f"  finding x{c}: {kind}\n    case: {example[2]}\n    at: {' | '.join(example[3])}")
            total_crash += counts["crash"]
    print(f"fuzz total crashes: {total_crash}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
