"""Tolerance Monte Carlo: parsing, sampling laws, closed forms, convergence, fast == direct, determinism."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from swingdrive.analysis import tolerance as T
from swingdrive.analysis.tolerance import (
    BLOCK,
    ToleranceSpec,
    direct_metrics,
    draw_assemblies,
    monte_carlo,
    quantile_ci,
    yield_estimate,
)
from swingdrive.cli.main import main
from swingdrive.config import tolerances_from_table
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError
from swingdrive.te import influence_matrix, parameter_names

D = Design()
ARCSEC = math.pi / 180 / 3600


def _names(spec: ToleranceSpec):
    return {it.name: it for it in spec.items}


# --- parsing ----------------------------------------------------------------------------------
def test_default_table_is_the_paper_condition():
    spec = tolerances_from_table(None, D)
    items = _names(spec)
    assert spec.groups == ("wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length", "ring_eccentricity",
                           "ring_profile")
    assert all(it.tolerance == 0.006 for it in spec.items)  # Wei 2020 sect. 5: 0.006 mm each
    assert items["rod_length"].law == "normal" and items["rod_length"].n_draws == D.movable_teeth
    assert items["rod_eccentricity"].law == "disc" and items["rod_eccentricity"].n_draws == D.movable_teeth
    assert items["ring_profile.radial"].n_draws == D.ring_teeth and items["ring_profile.pitch"].n_draws == D.ring_teeth
    # every parameter of the vector is toleranced once
    assert sorted(spec.draw_columns.tolist()) == list(range(len(parameter_names(D))))


def test_omitted_entry_is_exact_and_parts_keep_their_own_law():
    spec = tolerances_from_table({"ring_profile": {"pitch": {"tolerance": 0.01, "distribution": "uniform"},
                                                    "cost": 3.0}}, D)
    assert spec.groups == ("ring_profile",)
    assert [(it.name, it.law, it.tolerance) for it in spec.items] == [("ring_profile.pitch", "uniform", 0.01)]
    assert spec.costs == {"ring_profile": 3.0}
    scale = spec.scale()
    names = parameter_names(D)
    assert all((scale[k] == 0.01) == n.startswith("ring_pitch") for k, n in enumerate(names))


@pytest.mark.parametrize("table, match", [
    ({"rod_lenght": {"tolerance": 0.01}}, r"unknown key 'rod_lenght' \(did you mean 'rod_length'\?\)"),
    ({"rod_length": {"tolerance": -0.01}}, r"rod_length.tolerance=-0.01 mm: must not be negative"),
    ({"rod_length": {"tolerance": 0.01, "distribution": "gauss"}}, r"distribution='gauss': choose one of normal, uniform"),
    ({"rod_length": {}}, r"rod_length: missing 'tolerance'"),
    ({"wg_eccentricity": {"tolerance": 0.01, "distribution": "normal"}}, r"unknown key 'distribution'"),
    ({"rod_length": {"tolerance": 0.01, "cost": 0}}, r"rod_length.cost=0: must be positive"),
    ({"ring_profile": {"tolerance": 0.01, "form": {"tolerance": 0.01}}}, r"unknown key 'form'"),
    ({"ring_profile": {"cost": 2}}, r"give 'tolerance' or at least one of form, radial, pitch"),
    ({"wg_profile": {"harmonics": [{"order": 0, "tolerance": 0.01}]}}, r"order=0: must be a positive integer"),
    ({"rod_length": 0.01}, r"rod_length=0.01: must be a table"),
])
def test_bad_tolerance_tables_name_parameter_value_rule(table, match):
    with pytest.raises(ConfigError, match=match):
        tolerances_from_table(table, D)


# --- sampling laws (closed forms of the three laws) ------------------------------------------
def test_sampling_laws_match_their_definitions():
    spec = tolerances_from_table({
        "rod_length": {"tolerance": 0.006, "distribution": "normal"},
        "ring_profile": {"form": {"tolerance": 0.004, "distribution": "uniform"}},
        "wg_eccentricity": {"tolerance": 0.005},
    }, D)
    n = 40 * BLOCK
    z = draw_assemblies(spec, 7, 0, n) * spec.scale()
    names = parameter_names(D)
    rod = z[:, names.index("rod_length[3]")]
    form = z[:, names.index("ring_form")]
    ex, ey = z[:, names.index("wg_ecc_x")], z[:, names.index("wg_ecc_y")]
    # normal: sigma = t / 3; the sample std of n=10240 normals has relative SE 1/sqrt(2n) = 0.7 %: 4 SE
    assert np.std(rod) == pytest.approx(0.002, rel=4 / math.sqrt(2 * n))
    assert stats.kstest(rod / 0.002, "norm").pvalue > 1e-3  # shape, not just the std
    # uniform on [-t, t]: bounded, KS against U(-t, t)
    assert np.abs(form).max() <= 0.004
    assert stats.kstest(form, "uniform", args=(-0.004, 0.008)).pvalue > 1e-3
    # disc of radius t: radius <= t, P(r <= r0) = (r0/t)^2, direction uniform
    r = np.hypot(ex, ey)
    assert r.max() <= 0.005
    assert stats.kstest((r / 0.005) ** 2, "uniform").pvalue > 1e-3
    assert stats.kstest(np.mod(np.arctan2(ey, ex), 2 * np.pi) / (2 * np.pi), "uniform").pvalue > 1e-3
    # independent per rod: correlation of two rods within 4 SE (1/sqrt n) of zero
    assert abs(np.corrcoef(z[:, names.index("rod_length[0]")], rod)[0, 1]) < 4 / math.sqrt(n)


def test_inverse_cdf_draws_follow_the_same_laws():
    """The Sobol path maps uniforms by inverse CDFs; it must give the laws of the Monte Carlo."""
    spec = tolerances_from_table({"rod_length": {"tolerance": 0.006}, "ring_eccentricity": {"tolerance": 0.004},
                                  "ring_profile": {"form": {"tolerance": 0.003, "distribution": "uniform"}}}, D)
    names_u, _ = spec.uniform_layout()
    u = np.random.default_rng(3).random((20000, len(names_u)))
    z = spec.from_uniform(u) * spec.scale()
    a = draw_assemblies(spec, 3, 0, 20000) * spec.scale()
    names = parameter_names(D)
    for col in ("rod_length[2]", "ring_ecc_x", "ring_form"):
        k = names.index(col)
        # two samples of one law: two-sample KS does not reject at 0.1 %
        assert stats.ks_2samp(z[:, k], a[:, k]).pvalue > 1e-3, col


# --- closed forms and convergence ------------------------------------------------------------
PHI0 = np.radians([37.0])  # a mid-stroke WG angle where every driving tooth is valid


def _form_only(t=0.006):
    return tolerances_from_table({"ring_profile": {"form": {"tolerance": t, "distribution": "normal"}}}, D)


def test_one_normal_error_gives_std_sigma_times_coefficient():
    """TE at a fixed angle = c * e_delta with e_delta ~ N(0, (t/3)^2): std = sigma |c| exactly."""
    c = influence_matrix(D, PHI0, combine="loaded").coeffs[0, parameter_names(D).index("ring_form")]
    n = 50_000
    res = monte_carlo(D, _form_only(), samples=n, seed=11, wg_angle=PHI0)
    sigma_te = 0.002 * abs(c)
    # the mean metric on one angle is the TE there; sample std has relative SE 1/sqrt(2n) = 0.32 %: 4 SE
    assert np.std(res.mean, ddof=1) == pytest.approx(sigma_te, rel=4 / math.sqrt(2 * n))
    assert np.allclose(res.max_abs, np.abs(res.mean), rtol=1e-12, atol=0)  # one point: max|TE| = |TE|
    assert np.all(res.peak_to_peak == 0)  # one point has no spread


def test_monte_carlo_error_falls_as_one_over_sqrt_n():
    c = influence_matrix(D, PHI0, combine="loaded").coeffs[0, parameter_names(D).index("ring_form")]
    truth = 0.002 * abs(c)
    sizes = [1024, 4096, 16384, 65536]
    rmse = []
    for n in sizes:
        errs = [np.std(monte_carlo(D, _form_only(), samples=n, seed=s, wg_angle=PHI0).mean, ddof=1) - truth
                for s in range(24)]
        rmse.append(math.sqrt(np.mean(np.square(errs))))
    slope = np.polyfit(np.log(sizes), np.log(rmse), 1)[0]
    # 24 replicates give each RMSE to ~15 %, over a 64x range of N the slope to about +-0.1: 0.15 margin
    assert slope == pytest.approx(-0.5, abs=0.15)
    # and the size of the error is the theory's: SE of a normal std = sigma / sqrt(2N), within 40 % (24 reps)
    assert rmse[-1] == pytest.approx(truth / math.sqrt(2 * sizes[-1]), rel=0.4)


# --- fast path == direct model, assembly by assembly ---------------------------------------------
HARM = {"wg_profile": {"constant": {"tolerance": 0.004}, "harmonics": [{"order": 3, "tolerance": 0.003}]},
        "rod_length": {"tolerance": 0.006, "distribution": "uniform"}, "rod_eccentricity": {"tolerance": 0.006},
        "wg_eccentricity": {"tolerance": 0.006}, "ring_eccentricity": {"tolerance": 0.006},
        "ring_profile": {"tolerance": 0.006}}


@pytest.mark.parametrize("model", ["linear", "paper"])
@pytest.mark.parametrize("combine", ["loaded", "rigid"])
def test_fast_path_equals_direct_model_assembly_by_assembly(model, combine):
    spec = tolerances_from_table(HARM, D)
    assert spec.wg_orders == (3,)
    res = monte_carlo(D, spec, samples=300, seed=5, model=model, combine=combine, step_deg=2.0)
    z = draw_assemblies(spec, 5, 0, 300) * spec.scale()
    for i in (0, 1, 257, 299):  # both blocks, including the partial last one
        d = direct_metrics(D, spec, z[i], model=model, combine=combine, step_deg=2.0)
        scale = res.peak_to_peak[i]
        # the two paths sum the same products in another order: round-off only (1e-12 of the metric)
        for key in ("peak_to_peak", "max_abs", "rms", "mean"):
            assert getattr(res, key)[i] == pytest.approx(d[key], rel=1e-12, abs=1e-12 * scale), key
        assert np.allclose(res.order_amplitude[i], d["orders"], rtol=1e-9, atol=1e-12 * scale)
        if combine == "rigid":
            assert bool(res.jam[i]) == d["jam"]


def test_assemblies_do_not_depend_on_chunking_sample_count_or_threads():
    spec = tolerances_from_table(None, D)
    a = monte_carlo(D, spec, samples=1000, seed=3, step_deg=2.0)
    b = monte_carlo(D, spec, samples=1000, seed=3, step_deg=2.0, chunk_mib=0.01)  # one block per chunk
    c = monte_carlo(D, spec, samples=300, seed=3, step_deg=2.0)
    assert b.info["chunks"] > a.info["chunks"]
    assert np.array_equal(a.peak_to_peak, b.peak_to_peak)  # same blocks, same products: bitwise
    assert np.array_equal(a.peak_to_peak[:300], c.peak_to_peak)  # a partial last block is drawn whole
    from swingdrive.analysis.distributed import map_chunks

    ev = T.fast_evaluator(T.linear_te(D, step_deg=2.0), spec)
    bounds = [(s, min(s + BLOCK, 1000)) for s in range(0, 1000, BLOCK)]
    serial = {"peak_to_peak": np.concatenate([p["peak_to_peak"] for p in map_chunks(ev, spec, 3, bounds, workers=1)])}
    assert np.array_equal(serial["peak_to_peak"], a.peak_to_peak)  # threads == one after another
    d = monte_carlo(D, spec, samples=1000, seed=4, step_deg=2.0)
    assert not np.array_equal(a.peak_to_peak, d.peak_to_peak)  # and the seed does matter


# --- statistics ------------------------------------------------------------------------------------
def test_exact_bootstrap_interval_matches_resampling_bootstrap():
    x = np.random.default_rng(0).lognormal(size=199)
    rng = np.random.default_rng(1)
    boot = np.quantile(x[rng.integers(0, x.size, (20000, x.size))], 0.95, axis=1, method="inverted_cdf")
    lo, hi = quantile_ci(x, 0.95, 0.95)
    xs = np.sort(x)
    rank = lambda v: int(np.searchsorted(xs, v))  # noqa: E731
    # 20000 resamples put the 2.5/97.5 % points within one order statistic of the exact ones
    assert abs(rank(lo) - rank(np.quantile(boot, 0.025, method="inverted_cdf"))) <= 1
    assert abs(rank(hi) - rank(np.quantile(boot, 0.975, method="inverted_cdf"))) <= 1


def test_percentile_interval_covers_the_true_quantile():
    """Coverage: over 200 normal samples of 400, the 95 % interval of p95 holds the truth ~95 % of the time."""
    truth = stats.norm.ppf(0.95)
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(200):
        lo, hi = quantile_ci(rng.standard_normal(400), 0.95)
        hits += lo <= truth <= hi
    # binomial(200, 0.95) has SD 3.1 hits: 3 SD either side
    assert 180 <= hits <= 199


def test_yield_estimate_counts_and_wilson_interval():
    y = yield_estimate(np.array([1.0, 2.0, 3.0, 4.0]), 2.5)
    assert y["yield"] == 0.5
    # Wilson 95 % interval for 2 of 4 (textbook value 0.150 .. 0.850)
    assert y["ci"] == pytest.approx([0.1500, 0.8500], abs=5e-4)
    with pytest.raises(ConfigError, match=r"spec=0: the peak-to-peak TE budget must be positive"):
        yield_estimate(np.ones(3), 0.0)


@pytest.mark.parametrize("kw, match", [
    ({"samples": 0}, r"samples=0: must be an integer >= 1"),
    ({"samples": 2.5}, r"samples=2.5: must be an integer >= 1"),
    ({"seed": -1}, r"seed=-1: must be an integer >= 0"),
    ({"model": "exakt"}, r"model='exakt': choose one of paper, linear, exact"),
    ({"combine": "single"}, r"combine='single': choose one of rigid, loaded"),
    ({"orders": (0,)}, r"orders: 0 is not an integer in \[1, "),
    ({"chunk_mib": -1.0}, r"chunk_mib=-1.0: must be a positive number of MiB"),
    ({"step_deg": -1.0}, r"step_deg=-1.0: must be a positive number"),
])
def test_bad_monte_carlo_arguments(kw, match):
    with pytest.raises(ConfigError, match=match):
        monte_carlo(D, None, **{"samples": 10, **kw})


# --- exact model subsample ----------------------------------------------------------------------
def test_exact_model_agrees_with_fast_path_on_a_subsample():
    res = monte_carlo(D, None, samples=BLOCK, seed=2, step_deg=6.0, exact_check=3)
    ex = res.info["exact_check"]
    # second-order terms: relative size ~ tolerance / moment arm, 0.006 / 10 mm = 6e-4 at mid-stroke and
    # up to ~4e-3 at the dwell-mask edge (OT = 0.15 max OT ~ 1.5 mm), where the peaks of the TE sit.
    # Measured 3.0e-3 for this seeded draw (regression, not truth; 1.7e-2 is the largest over seeds
    # 2-4, where several errors add near a mask): 1 % is 3x the measured value
    assert ex["max_rel_diff_peak_to_peak"] < 0.01
    assert ex["samples"] == 3


# --- CLI -----------------------------------------------------------------------------------------
def test_cli_tolerance_json_and_files(tmp_path, capsys):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[tolerances]\nrod_length = {tolerance = 0.006}\nring_profile = {tolerance = 0.006}\n")
    csv_file, png = tmp_path / "a.csv", tmp_path / "h.png"
    rc = main(["tolerance", str(cfg), "--samples", "600", "--seed", "4", "--step-deg", "3", "--spec-arcsec", "40",
               "--json", "--csv", str(csv_file), "--plot", str(png)])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 600
    for key in ("peak_to_peak_deg", "max_abs_deg"):
        assert set(out[key]) >= {"mean", "std", "p50", "p95", "p99"}
        assert out[key]["p50"] <= out[key]["p95"] <= out[key]["p99"]
    assert 0.0 <= out["yield"] <= 1.0
    lines = csv_file.read_text().splitlines()
    assert len(lines) == 601 and lines[0].startswith("assembly,peak_to_peak_arcsec")
    p2p = np.array([float(r.split(",")[1]) for r in lines[1:]])
    assert np.mean(p2p <= 40.0) == pytest.approx(out["yield"], abs=1e-12)  # CSV and yield agree
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # same seed, same numbers (reproducible run)
    main(["tolerance", str(cfg), "--samples", "600", "--seed", "4", "--step-deg", "3", "--json"])
    again = json.loads(capsys.readouterr().out)
    assert again["peak_to_peak_deg"] == out["peak_to_peak_deg"]


@pytest.mark.parametrize("argv, match", [
    (["tolerance", "--samples", "0"], "samples=0: must be an integer >= 1"),
    (["tolerance", "--spec-arcsec", "-3"], "--spec-arcsec=-3: the peak-to-peak TE budget must be a positive"),
    (["tolerance", "--orders", "1,x"], "--orders='1,x': must be comma-separated positive integers"),
    (["tolerance", "--model", "nope"], "argument --model: invalid choice"),
    (["tolerance", "no_such.toml"], "config='no_such.toml': no such file"),
    (["tolerance", "--csv", "/no/such/dir/a.csv"], "--csv='/no/such/dir/a.csv': the folder"),
])
def test_cli_user_mistakes_exit_nonzero_with_one_line(argv, match, capsys):
    with pytest.raises(SystemExit) if "invalid choice" in match else _nullcontext():
        rc = main(argv)
        assert rc != 0
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


# --- streamed statistics (bounded memory at any sample count) -----------------------------------
SPEC60 = 60 * ARCSEC


@pytest.mark.parametrize("combine", ["loaded", "rigid"])
def test_streamed_run_agrees_with_the_stored_run(combine):
    kw = dict(samples=12_000, seed=5, step_deg=3.0 if combine == "loaded" else 6.0, combine=combine, spec_rad=SPEC60)
    stored = monte_carlo(D, None, **kw)
    streamed = monte_carlo(D, None, store_limit=1000, **kw)
    assert not stored.streamed and streamed.streamed and streamed.peak_to_peak is None
    a, b = stored.summary(), streamed.summary()
    assert b["streamed"] and "streamed" not in a
    for key in [f"{m}_deg" for m in T.METRICS] + [f"orders_{o}" for o in stored.orders]:
        sa, sb = (a[key], b[key]) if key.endswith("_deg") else (a["orders_deg"][key[7:]], b["orders_deg"][key[7:]])
        scale = max(abs(sa["mean"]), sa["std"]) or 1.0
        # Chan's block merge and NumPy's pairwise sum differ by round-off only: 1e-12 of the value
        assert sb["mean"] == pytest.approx(sa["mean"], rel=1e-12, abs=1e-12 * scale), key
        assert sb["std"] == pytest.approx(sa["std"], rel=1e-12, abs=1e-15), key
        assert (sb["min"], sb["max"]) == (sa["min"], sa["max"]), key  # exact: the same numbers
        w = sb["percentile_resolution"]
        # HIST_BINS bins over at most 3 pilot spans (pad of one span each side), a pilot span <= the full span
        assert 0 < w <= (1 + 2 * T.HIST_PAD) * (sa["max"] - sa["min"]) / T.HIST_BINS or sa["max"] == sa["min"]
        values = np.degrees(stored.metric(key[:-4]) if key.endswith("_deg") else
                            stored.order_amplitude[:, stored.orders.index(int(key[7:]))])
        for q, name in T.QUANTILES:
            # the histogram knows the order statistic x_(ceil qN) within one bin (its bin)
            assert abs(sb[name] - np.quantile(values, q, method="inverted_cdf")) <= w, (key, name)
            # the bootstrap interval's ends are order statistics too: each within one bin
            assert np.all(np.abs(np.subtract(sb[f"{name}_ci"], sa[f"{name}_ci"])) <= w), (key, name)
    assert (b["yield"], b["yield_ci"]) == (a["yield"], a["yield_ci"])  # counted exactly: equal
    if combine == "rigid":
        assert b["jam_fraction"] == a["jam_fraction"]
    assert streamed.info["histogram_passes"] == 1


def test_streamed_summary_is_identical_across_chunkings_and_threads(monkeypatch):
    kw = dict(samples=6000, seed=2, step_deg=4.0, spec_rad=SPEC60, store_limit=100)
    ref = monte_carlo(D, None, **kw).summary()
    small = monte_carlo(D, None, chunk_mib=0.02, **kw)  # one block per chunk
    assert small.info["chunks"] > 20
    assert small.summary() == ref  # bitwise: blocks merged in block order whatever the chunks
    from swingdrive.analysis import distributed

    monkeypatch.setattr(distributed, "in_process_workers", lambda: 1)  # chunks one after another
    assert monte_carlo(D, None, **kw).summary() == ref


def test_streamed_percentile_beyond_the_pilot_range_takes_an_exact_second_pass(monkeypatch):
    # HIST_PAD = -0.45: bins over the middle 10 % of the pilot's range only, so p95 and p99 overflow
    monkeypatch.setattr(T, "HIST_PAD", -0.45)
    seen = []
    kw = dict(samples=6000, seed=2, step_deg=4.0)
    res = monte_carlo(D, None, store_limit=100, callback=lambda d, t: seen.append((d, t)), **kw)
    assert res.info["histogram_passes"] == 2
    assert seen[-1] == (12_000, 12_000)  # progress counts both passes
    values = np.degrees(monte_carlo(D, None, **kw).peak_to_peak)
    s = res.summary()["peak_to_peak_deg"]
    assert s["percentile_resolution"] == pytest.approx((values.max() - values.min()) / T.HIST_BINS, rel=1e-6)
    for q, name in T.QUANTILES:  # the second pass spans [min, max]: every percentile within one bin
        assert abs(s[name] - np.quantile(values, q, method="inverted_cdf")) <= s["percentile_resolution"]


def test_streamed_result_refuses_what_it_did_not_keep(tmp_path):
    res = monte_carlo(D, None, samples=600, seed=1, step_deg=6.0, store_limit=300, spec_rad=SPEC60)
    with pytest.raises(ConfigError, match=r"metric='rms': the per-assembly values of this run were not kept "
                                          r"\(samples=600 > store_limit=300\); pass csv="):
        res.metric("rms")
    with pytest.raises(ConfigError, match=r"write_csv: the per-assembly values"):
        res.write_csv(tmp_path / "x.csv")
    with pytest.raises(ConfigError, match=r"spec=0.0001 rad: this streamed run counted its yield for "
                                          r"spec=0.000290888 rad only; pass spec_rad=0.0001 to monte_carlo"):
        res.yield_at(1e-4)
    counts, edges = res.histogram(bins=50)
    assert counts.sum() == 600 and counts.size <= 50 and edges.size == counts.size + 1  # nothing overflowed
    with pytest.raises(ConfigError, match=r"store_limit=0: must be an integer >= 1"):
        monte_carlo(D, None, samples=10, store_limit=0)


def test_csv_rows_are_streamed_in_assembly_order_in_both_modes(tmp_path):
    kw = dict(samples=1100, seed=3, step_deg=6.0, chunk_mib=0.02)  # 5 chunks, the last one partial
    stored = monte_carlo(D, None, csv=tmp_path / "a.csv", **kw)
    monte_carlo(D, None, csv=tmp_path / "b.csv", store_limit=500, **kw)
    stored.write_csv(tmp_path / "c.csv")
    a = (tmp_path / "a.csv").read_bytes()
    assert a == (tmp_path / "b.csv").read_bytes() == (tmp_path / "c.csv").read_bytes()
    rows = a.decode().splitlines()
    assert len(rows) == 1101 and [int(r.split(",")[0]) for r in rows[1:]] == list(range(1100))
    assert float(rows[258].split(",")[1]) == pytest.approx(stored.peak_to_peak[257] / ARCSEC, rel=1e-5)  # 6 digits


# --- progress callback and cancelling -------------------------------------------------------------
def test_callback_reports_every_chunk_and_the_total():
    seen = []
    res = monte_carlo(D, None, samples=1000, seed=1, step_deg=6.0, chunk_mib=0.02, callback=lambda d, t: seen.append((d, t)))
    assert len(seen) == res.info["chunks"] == 4
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and seen[-1] == (1000, 1000)
    assert {t for _, t in seen} == {1000}
    with pytest.raises(ConfigError, match=r"callback=3: must be callable as callback\(done, total\)"):
        monte_carlo(D, None, samples=10, callback=3)


@pytest.mark.parametrize("error", [T.Cancelled, KeyError])
def test_an_exception_from_the_callback_stops_the_run_promptly(monkeypatch, error):
    from swingdrive.analysis import distributed

    evaluated = []
    real = T.evaluate_chunk
    monkeypatch.setattr(T, "evaluate_chunk", lambda *a: (evaluated.append(a[3]), real(*a))[1])

    def stop(done, total):
        raise error("stop")

    with pytest.raises(error):
        monte_carlo(D, None, samples=200 * BLOCK, seed=1, step_deg=6.0, chunk_mib=0.02, callback=stop)
    # 200 chunks of one block; the stop comes after the first: only the chunks already in flight ran
    assert 1 <= len(evaluated) <= 1 + distributed.IN_FLIGHT_PER_WORKER * distributed.in_process_workers()


def test_exact_model_calls_back_per_assembly():
    seen = []
    monte_carlo(D, None, samples=2, seed=1, model="exact", step_deg=6.0, callback=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 2), (2, 2)]


def test_cli_streams_above_the_store_limit(tmp_path, capsys):
    rc = main(["tolerance", "--samples", "3e3", "--store-limit", "1e3", "--step-deg", "6", "--spec-arcsec", "60",
               "--json", "--plot", str(tmp_path / "p.png")])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["samples"] == 3000 and out["streamed"]
    assert out["peak_to_peak_deg"]["percentile_resolution"] > 0 and 0 < out["yield"] < 1
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
