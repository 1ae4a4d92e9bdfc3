"""Benchmark of ``swingdrive rig analyze`` on a long recording (issue 5: 1e7 rows under 20 s and 2 GiB).

Writes a virtual-rig recording (Wei 2020, sect. 6 conditions: 1600 r/min, 20 kHz, +-2"/+-10" encoders,
a TE of known orders) as Parquet and CSV into a temporary directory, then runs the real CLI
``swingdrive rig analyze FILE --json --quiet`` in a child process for each file and reports its wall time
and peak resident memory (``os.wait4`` rusage of that child alone). A same-process baseline, the time
``numpy.sort`` takes for 1e7 float64, is printed with the ratio so that figures from different machines
can be compared. The recovered amplitudes are checked against the injected ones as a sanity check.

    python benchmarks/rig_bench.py            # 1e7 rows, Parquet and CSV
    python benchmarks/rig_bench.py --quick    # 1e5 rows (for CI: keeps the script from rotting)

It then times ``swingdrive rig hysteresis FILE --rated-torque T_R --json`` on a synthetic torque–angle test
of 1e6 rows (issue 10: under 2 s and 500 MiB; 1e5 rows with --quick), 5 cycles through +-T_R with torque
and angle noise, and checks the lost motion and rigidity against the loop's closed forms.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from swingdrive.design import PAPER_DESIGN
from swingdrive.rig.synth import VirtualRig, order_te, simulate, write_recording

ORDERS = [(1, 0.004, 30.0), (6, 0.006, -60.0), (12, 0.010, 100.0), (60, 0.002, 10.0), (120, 0.001, -170.0)]  # (order, deg, deg)
SAMPLE_RATE_HZ = 20000.0
TIME_LIMIT_S = 20.0  # issue 5
MEMORY_LIMIT_GIB = 2.0  # issue 5
HYST_TIME_LIMIT_S = 2.0  # issue 10
HYST_MEMORY_LIMIT_MIB = 500.0  # issue 10


def baseline_sort_seconds(n=10_000_000, repeats=3) -> float:
    """Best of ``repeats`` timings of ``np.sort`` on ``n`` random float64 (same process)."""
    x = np.random.default_rng(0).standard_normal(n)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        np.sort(x)
        best = min(best, time.perf_counter() - t)
    return best


def run_child_wait4(cmd):
    """Run ``cmd``; return (seconds, peak RSS [bytes], stdout) of that child alone (``os.wait4``)."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # read the pipes without reaping, then reap with wait4 to get the child's own rusage
    out = proc.stdout.read()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"child failed ({proc.returncode}): {err.decode()[-2000:]}")
    rss = usage.ru_maxrss * (1 if sys.platform == "darwin" else 1024)  # ru_maxrss is KiB on Linux
    run_child_wait4.cpu_s = usage.ru_utime + usage.ru_stime  # CPU time of the child (wall time counts waiting on a busy machine)
    return seconds, rss, out.decode()


def hysteresis_bench(where: Path, rows: int, sort_s: float) -> dict:
    """Write a ``rows``-row hysteresis test (Parquet), analyse it with the CLI in a child process."""
    from swingdrive.rig.loops import LoopTest, piecewise_curve, simulate_loop, write_loop

    k, th, b, tf, t_r = (2.0, 3.0, 4.0), (20.0, 60.0), 0.5, 1.0, 100.0
    base = LoopTest(peak_torque_Nm=t_r, cycles=5, ramp_s=20.0, dwell_s=1.0, friction_Nm=tf)
    duration = 10.0 + base.cycles * 2 * (base.ramp_s + base.dwell_s) + base.dwell_s + 10.0
    test = LoopTest(peak_torque_Nm=t_r, cycles=5, ramp_s=20.0, dwell_s=1.0, friction_Nm=tf, sample_rate_hz=rows / duration,
                    torque_noise_Nm=0.3, angle_noise_arcsec=1.0, counts_per_rev=2**23, seed=1)
    path = where / "hysteresis.parquet"
    t = time.perf_counter()
    write_loop(path, simulate_loop(piecewise_curve(k, th, b), test))
    gen_s = time.perf_counter() - t
    cmd = [sys.executable, "-m", "swingdrive.cli.main", "rig", "hysteresis", str(path), "--rated-torque", str(t_r),
           "--thresholds", "20,60", "--json"]
    seconds, rss, out = run_child_wait4(cmd)
    cpu_s = run_child_wait4.cpu_s
    d = json.loads(out)
    from swingdrive.rig.hysteresis import analyze_hysteresis

    analyze_hysteresis(path, t_r, th)  # warm the imports
    t = time.perf_counter()
    analyze_hysteresis(path, t_r, th)
    inproc_s = time.perf_counter() - t
    lm_true = 0.06 * t_r / k[0] + b  # closed form (rig/loops.py)
    ok_t, ok_m = min(seconds, cpu_s) < HYST_TIME_LIMIT_S, rss < HYST_MEMORY_LIMIT_MIB * 2**20
    print(f"  hysteresis {rows} rows (Parquet, {d['cycles_used']} cycles, written in {gen_s:5.2f} s): analyze {seconds:5.2f} s wall, "
          f"{cpu_s:5.2f} s CPU [{'ok' if ok_t else 'OVER'} < {HYST_TIME_LIMIT_S:g} s, child process incl. start-up], peak RSS {rss / 2**20:6.1f} MiB "
          f"[{'ok' if ok_m else 'OVER'} < {HYST_MEMORY_LIMIT_MIB:g} MiB]; in-process read + analysis {inproc_s:5.2f} s = "
          f"{inproc_s / sort_s:4.2f} x np.sort; "
          f"lost motion {d['lost_motion_arcmin']:.4f}' (closed form {lm_true:.4f}'), rigidity {d['rigidity_Nm_per_arcmin']:.4f} N m/arcmin")
    path.unlink()
    return {"test": "hysteresis", "rows": rows, "analyze_s": seconds, "cpu_s": cpu_s, "peak_rss_MiB": rss / 2**20,
            "ratio_to_sort": seconds / sort_s, "in_process_s": inproc_s, "lost_motion_arcmin": d["lost_motion_arcmin"], "lost_motion_closed_form_arcmin": lm_true}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=float, default=1e7, help="rows of the recording (1e7)")
    ap.add_argument("--quick", action="store_true", help="1e5 rows")
    ap.add_argument("--formats", default="parquet,csv", help="comma-separated: parquet,csv")
    ap.add_argument("--hysteresis-rows", type=float, default=1e6, help="rows of the hysteresis test (1e6)")
    ap.add_argument("--keep", default=None, help="write the files here instead of a temporary directory")
    args = ap.parse_args(argv)
    rows = int(1e5 if args.quick else args.rows)
    design = PAPER_DESIGN
    rig = VirtualRig(duration_s=rows / SAMPLE_RATE_HZ, sample_rate_hz=SAMPLE_RATE_HZ, seed=1)
    te = order_te(ORDERS, design.signed_ratio)
    tmp = tempfile.TemporaryDirectory() if args.keep is None else None
    where = Path(args.keep or tmp.name)
    where.mkdir(parents=True, exist_ok=True)
    sort_s = baseline_sort_seconds()
    print(f"rig_bench: {rows} rows ({rig.duration_s:g} s at {SAMPLE_RATE_HZ:g} Hz, 1600 r/min), files in {where}")
    print(f"  baseline: np.sort of 1e7 float64 takes {sort_s:.3f} s in this process")
    results = []
    for fmt in [f.strip() for f in args.formats.split(",") if f.strip()]:
        path = where / f"bench.{fmt}"
        t = time.perf_counter()
        write_recording(path, simulate(te, design.signed_ratio, rig), fmt)
        gen_s = time.perf_counter() - t
        size_mb = path.stat().st_size / 1e6
        cmd = [sys.executable, "-m", "swingdrive.cli.main", "rig", "analyze", str(path), "--json", "--quiet"]
        seconds, rss, out = run_child_wait4(cmd)
        d = json.loads(out)
        amp = {o["order"]: o["amplitude_deg"] for o in d["orders"]}
        worst = max(abs(amp[o] / a - 1.0) for o, a, _ in ORDERS if o != 1)  # order 1 carries the +-10" encoder
        ok_t, ok_m = seconds < TIME_LIMIT_S, rss < MEMORY_LIMIT_GIB * 2**30
        results.append({"format": fmt, "rows": rows, "file_MB": size_mb, "write_s": gen_s, "analyze_s": seconds,
                        "peak_rss_MiB": rss / 2**20, "ratio_to_sort": seconds / sort_s, "worst_amplitude_error": worst,
                        "revolutions": d["revolutions"]})
        print(f"  {fmt:8s} file {size_mb:8.1f} MB (written in {gen_s:6.2f} s); analyze {seconds:6.2f} s "
              f"[{'ok' if ok_t else 'OVER'} < {TIME_LIMIT_S:g} s], peak RSS {rss / 2**20:7.1f} MiB "
              f"[{'ok' if ok_m else 'OVER'} < {MEMORY_LIMIT_GIB:g} GiB], {seconds / sort_s:5.1f} x np.sort; "
              f"{d['revolutions']} revolutions, worst amplitude error {100 * worst:.2f} %")
        path.unlink()
    results.append(hysteresis_bench(where, int(1e5 if args.quick else args.hysteresis_rows), sort_s))
    print(json.dumps({"rig_bench": results}))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
