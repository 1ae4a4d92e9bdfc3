"""CLI: ``tolerance`` (Monte Carlo of TE over built drives), ``sensitivity`` (OAT, Sobol), ``allocate``."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from swingdrive.cli.common import (
    add_config_argument,
    bounded_number,
    load_config_warned,
    out_path,
    plot_path,
    print_json,
    print_table,
)
from swingdrive.constants import COMBINES, DRIVE_COMBINES, FIRST_ORDER_MODELS, MC_STEP_DEG, MODELS, RAD_PER_ARCSEC
from swingdrive.exceptions import ConfigError


def _spec_rad(value, name="--spec-arcsec"):
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name}={value:g}: the peak-to-peak TE budget must be a positive number of arc-seconds")
    return value * RAD_PER_ARCSEC


def _orders(text):
    if text is None:
        return None
    if text.strip().lower() == "none":
        return ()
    rule = "must be comma-separated positive integers (orders per ring revolution), or none"
    try:
        orders = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigError(f"--orders={text!r}: {rule}") from None
    if not orders:  # '' or ',': nothing typed, which is not the same as asking for none
        raise ConfigError(f"--orders={text!r}: {rule}")
    return orders


def _count(text):
    """An integer count, also in scientific notation (``5e7``)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value) or not value.is_integer():
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (e.g. 20000 or 5e7)")
    return int(value)


def _progress(args):
    return not args.quiet and sys.stderr.isatty()


def _save(fig, path):
    from swingdrive.plot import save_figure

    save_figure(fig, path, dpi=120, where="--plot", tight=False, close=True, formats=None)


def cmd_tolerance(args) -> int:
    """``swingdrive tolerance``: Monte Carlo of the TE [arcsec] of drives built to the ``[tolerances]``.

    With ``--loaded`` also lost motion and backlash [arcmin], preload [N]. Exit 0; 2 on bad input.
    """
    from swingdrive.analysis.tolerance import monte_carlo

    cfg = load_config_warned(args.config)
    spec = cfg.tolerance_spec()
    spec_rad = _spec_rad(args.spec_arcsec)
    csv_path = out_path(args.csv, "--csv") if args.csv else None
    png_path = plot_path(args.plot)
    if args.exact_check and args.model == "exact":
        raise ConfigError("--exact-check: compares a first-order model with the exact one; use --model linear or paper")
    res = monte_carlo(cfg.design, spec, samples=args.samples, seed=args.seed, model=args.model, combine=args.combine,
                      step_deg=args.step_deg, orders=_orders(args.orders), progress=_progress(args),
                      scheduler=args.scheduler, exact_check=args.exact_check, spec_rad=spec_rad, csv=csv_path,
                      store_limit=args.store_limit)
    summary = res.summary(spec_rad)
    loaded = _loaded_run(args, cfg, spec)
    if loaded is not None:
        summary["loaded"] = loaded.to_dict()
    if png_path:
        from swingdrive.plot.tolerance_plots import plot_tolerance_distribution

        _save(plot_tolerance_distribution(res, spec_rad), png_path)
    if args.json:
        if "exact_check" in summary:
            ex = dict(summary["exact_check"])
            ex.pop("exact_peak_to_peak_rad"), ex.pop("fast_peak_to_peak_rad")
            summary["exact_check"] = ex
        print_json(summary)
        return 0
    print(f"tolerance Monte Carlo: {res.samples} assemblies, model {res.model}, combine {res.combine}, seed {res.seed}")
    rows = []
    for key, label in (("peak_to_peak_deg", "peak-to-peak"), ("max_abs_deg", "max |TE|"), ("rms_deg", "RMS")):
        s = summary[key]
        rows.append([label] + [f"{s[k] * 3600:.3f}" for k in ("mean", "std", "p50", "p95", "p99")]
                    + [f"[{s['p99_ci'][0] * 3600:.3f}, {s['p99_ci'][1] * 3600:.3f}]"])
    for o, s in summary["orders_deg"].items():
        rows.append([f"order {o} ampl."] + [f"{s[k] * 3600:.3f}" for k in ("mean", "std", "p50", "p95", "p99")]
                    + [f"[{s['p99_ci'][0] * 3600:.3f}, {s['p99_ci'][1] * 3600:.3f}]"])
    print_table(rows, ["TE [arcsec]", "mean", "std", "p50", "p95", "p99", "p99 95% CI"])
    if res.streamed:
        res_as = summary["peak_to_peak_deg"]["percentile_resolution"] * 3600
        print(f"streamed ({res.samples} > store limit {res.info['store_limit']}): mean, std and yield exact, "
              f"percentiles from a histogram, to {res_as:.2g}\" (peak-to-peak)")
    if "jam_fraction" in summary:
        print(f"assemblies that jam somewhere (rigid): {100 * summary['jam_fraction']:.2f} %")
    if spec_rad is not None:
        lo, hi = summary["yield_ci"]
        print(f"yield P(peak-to-peak <= {args.spec_arcsec:g}\"): {100 * summary['yield']:.2f} % "
              f"(95 % CI {100 * lo:.2f} .. {100 * hi:.2f} %)")
    if "exact_check" in summary:
        ex = summary["exact_check"]
        print(f"exact model on the first {ex['samples']} assemblies: peak-to-peak differs by at most "
              f"{ex['max_abs_diff_peak_to_peak_deg'] * 3600:.4f}\" ({100 * ex['max_rel_diff_peak_to_peak']:.3f} %)")
    if loaded is not None:
        _print_loaded(loaded)
    for f, what in ((csv_path, "per-assembly metrics"), (png_path, "plot")):
        if f:
            print(f"{what} written to {f}")
    return 0


def _loaded_run(args, cfg, spec):
    """``--loaded`` / ``--spec-lost-motion-arcmin``: the loaded drive's figures per assembly (issue 9)."""
    if not (getattr(args, "loaded", False) or getattr(args, "spec_lost_motion_arcmin", None) is not None):
        return None
    from swingdrive.analysis.load_tolerance import load_monte_carlo

    samples = args.loaded_samples if args.loaded_samples is not None else args.samples
    model = args.model if args.model in ("linear", "paper") else "linear"
    done = (lambda k: print(f"\rloaded drive: {k}/{samples} assemblies", end="", file=sys.stderr)) if _progress(args) else None
    out = load_monte_carlo(cfg.design, spec, samples=samples, seed=args.seed, load=cfg.load, model=model,
                           spec_lost_motion_arcmin=args.spec_lost_motion_arcmin, progress=done)
    if done:
        print(file=sys.stderr)
    return out


def _print_loaded(r):
    d = r.to_dict()
    print(f"\nloaded drive ([load] torque {r.load_torque_Nm:g} N·m, rated {r.rated_torque_Nm:.4g} N·m, {r.positions} "
          f"positions, {r.samples} assemblies, gaps from the {r.model} model):")
    rows = []
    for key, label in (("lost_motion_arcmin", "lost motion [arcmin]"), ("backlash_arcmin", "backlash [arcmin]"),
                       ("preload_N", "preload [N]"), ("loaded_te_p2p_arcsec", "loaded TE p-p [arcsec]"),
                       ("loaded_te_mean_arcsec", "loaded TE mean [arcsec]")):
        st = d[key]
        rows.append([label] + [f"{st[k]:.4g}" for k in ("mean", "std", "p50", "p95", "p99", "max")])
    print_table(rows, ["figure", "mean", "std", "p50", "p95", "p99", "max"])
    print(f"assemblies whose loaded set of teeth differs from the error-free drive (loaded TE solved exactly): "
          f"{r.exact_resolves} of {r.samples}")
    if r.lost_motion_yield is not None:
        print(f"yield P(lost motion <= {r.spec_lost_motion_arcmin:g} arcmin): {100 * r.lost_motion_yield:.2f} %")


def cmd_sensitivity(args) -> int:
    """``swingdrive sensitivity``: one-at-a-time ranking (TE [deg]) or Sobol indices of the error groups.

    Exit 0; 2 on bad input.
    """
    cfg = load_config_warned(args.config)
    png_path = plot_path(args.plot)
    if args.method == "oat":
        from swingdrive.analysis.sensitivity import one_at_a_time

        errors = None
        if cfg.errors:
            errors = cfg.error_set()
        res = one_at_a_time(cfg.design, errors, model=args.model or "paper", combine=args.combine or "single",
                            step_deg=args.step_deg)
        if png_path:
            from swingdrive.plot.tolerance_plots import plot_oat

            _save(plot_oat(res), png_path)
        if args.json:
            print_json(res.to_dict())
            return 0
        print(f"one error type at a time ({'[errors] of the config' if errors else 'the paper conditions, 0.006 mm, pi/3'}), "
              f"model {res.model}, combine {res.combine}")
        print_table([[k + 1, g, f"{math.degrees(m):.5f}", f"{math.degrees(p):.5f}"]
                     for k, (g, m, p) in enumerate(zip(res.groups, res.max_abs, res.peak_to_peak))],
                    ["rank", "error group", "max |TE| [deg]", "peak-to-peak [deg]"])
    else:
        from swingdrive.analysis.sensitivity import sobol_indices

        model = args.model or "linear"
        if model == "exact":
            raise ConfigError("--model exact: Sobol indices need a first-order model (linear or paper)")
        combine = args.combine or "loaded"
        if combine == "single":
            raise ConfigError("--combine single: Sobol indices are over a whole drive; use loaded or rigid")
        res = sobol_indices(cfg.design, cfg.tolerance_spec(), samples=args.samples, seed=args.seed, model=model,
                            combine=combine, metric=args.metric, step_deg=args.step_deg, load=cfg.load)
        if png_path:
            from swingdrive.plot.tolerance_plots import plot_sobol

            _save(plot_sobol(res), png_path)
        if args.json:
            print_json(res.to_dict())
            return 0
        print(f"Sobol indices of TE {res.metric} over the error groups: N = {res.samples} ({res.evaluations} runs), "
              f"model {res.model}, combine {res.combine}, {int(res.confidence * 100)} % intervals")
        order = np.argsort(-res.ST)
        from swingdrive.resolution import index, index_note

        print_table([[res.groups[k], f"{index(res.S1[k]):.3f} +- {res.S1_conf[k]:.3f}", f"{index(res.ST[k]):.3f} +- {res.ST_conf[k]:.3f}"]
                     for k in order], ["error group", "S1 (first order)", "ST (total order)"])
        print(index_note())
    if png_path:
        print(f"plot written to {png_path}")
    return 0


def cmd_allocate(args) -> int:
    """``swingdrive allocate``: cheapest tolerances meeting a TE [arcsec] or lost-motion [arcmin] budget.

    Exit 0 if the allocation meets the budget at the yield, 1 if not; 2 on bad input.
    """
    from swingdrive.analysis.allocation import allocate

    lost = args.spec_lost_motion_arcmin is not None
    if lost == (args.spec_arcsec is not None):
        raise ConfigError("--spec-arcsec / --spec-lost-motion-arcmin: give exactly one budget (peak-to-peak TE "
                          "[arcsec] or lost motion [arcmin])")
    if lost and args.model not in FIRST_ORDER_MODELS:
        raise ConfigError(f"--model {args.model}: the lost-motion allocation takes a first-order gap model "
                          f"({', '.join(FIRST_ORDER_MODELS)})")
    cfg = load_config_warned(args.config)
    if lost:
        res = allocate(cfg.design, cfg.tolerance_spec(), metric="lost_motion",
                       spec_lost_motion_arcmin=args.spec_lost_motion_arcmin, yield_target=args.yield_,
                       samples=args.samples, verify_samples=args.verify_samples, seed=args.seed, model=args.model,
                       bounds_factor=args.bounds_factor, load=cfg.load, positions=args.positions)
        what, budget = "lost motion", f"{args.spec_lost_motion_arcmin:g} arcmin"
    else:
        res = allocate(cfg.design, cfg.tolerance_spec(), spec_rad=_spec_rad(args.spec_arcsec), yield_target=args.yield_,
                       samples=args.samples, verify_samples=args.verify_samples, seed=args.seed, model=args.model,
                       combine=args.combine, step_deg=args.step_deg, bounds_factor=args.bounds_factor)
        what, budget = "peak-to-peak", f"{args.spec_arcsec:g}\""
    if args.json:
        print_json(res.to_dict())
        return 0 if res.success else 1
    print(f"tolerance allocation: {what} <= {budget} for {100 * args.yield_:g} % of drives, cost sum c_k / t_k")
    print_table([[g, f"{res.initial_tolerances[g] * 1000:.2f}", f"{t * 1000:.2f}", f"{res.costs[g]:g}"]
                 for g, t in res.tolerances.items()], ["error group", "start [um]", "allocated [um]", "cost factor"])
    lo, hi = res.verified_ci
    print(f"cost {res.cost:.4g} (start {res.initial_cost:.4g}); yield on the optimisation sample "
          f"{100 * res.predicted_yield:.2f} %, verified on {res.verify_samples} fresh assemblies "
          f"{100 * res.verified_yield:.2f} % (95 % CI {100 * lo:.2f} .. {100 * hi:.2f} %)")
    print(f"calibrated for a yield of {100 * res.design_yield:.2f} % (target + {100 * res.margin:.2f} % margin, so that "
          f"the verification meets the target with 97.5 % confidence)")
    print(res.message)
    if res.at_upper_bound:
        print(f"at the loosest allowed tolerance ({args.bounds_factor:g} x start): {', '.join(res.at_upper_bound)}; "
              f"the {what} of the {'loaded' if lost else args.combine} drive barely depends on them under the {args.model} model, "
              f"so set them from other needs (load sharing, backlash, assembly)")
    return 0 if res.success else 1


def _common(p, *, samples, model_default="linear", combine_default="loaded", models=MODELS,
            combines=DRIVE_COMBINES):
    add_config_argument(p)
    p.add_argument("--samples", type=_count, default=samples, help=f"assemblies, e.g. 20000 or 5e7 (default {samples})")
    p.add_argument("--seed", type=int, default=0, help="seed of the random streams (default 0)")
    p.add_argument("--model", choices=models, default=model_default)
    p.add_argument("--combine", choices=combines, default=combine_default)
    p.add_argument("--step-deg", type=float, default=MC_STEP_DEG, help=f"WG step [deg] over one ring revolution (default {MC_STEP_DEG:g})")
    p.add_argument("--json", action="store_true", help="print JSON")


def register(subparsers) -> None:
    """Add the ``tolerance``, ``sensitivity`` and ``allocate`` commands to ``subparsers``."""
    from swingdrive.analysis.defaults import DEFAULT_OPT_SAMPLES, DEFAULT_SAMPLES, DEFAULT_SOBOL_SAMPLES, DEFAULT_VERIFY_SAMPLES

    p = subparsers.add_parser("tolerance", help="Monte Carlo of TE over drives built to the [tolerances]")
    _common(p, samples=DEFAULT_SAMPLES)
    p.add_argument("--store-limit", type=_count, default=None, metavar="N",
                   help="keep per-assembly values up to N assemblies, stream the statistics above "
                        "(default: 256 MiB of values, ~5e6 assemblies)")
    p.add_argument("--spec-arcsec", type=float, default=None, help="peak-to-peak budget [arcsec]: report the yield")
    p.add_argument("--loaded", action="store_true",
                   help="also per assembly: lost motion, backlash, preload, loaded TE at [load] torque (docs/load.md)")
    p.add_argument("--spec-lost-motion-arcmin", type=bounded_number("--spec-lost-motion-arcmin", unit="arcmin", minimum=0.0,
                   min_inclusive=False), default=None, help="lost-motion budget [arcmin]: report its yield (implies --loaded)")
    p.add_argument("--loaded-samples", type=_count, default=None, help="assemblies of the loaded run (default --samples)")
    p.add_argument("--orders", default=None, help="orders per ring revolution to report, e.g. 1,12, or none (default 1,Zk)")
    p.add_argument("--csv", default=None, metavar="FILE", help="write per-assembly metrics")
    p.add_argument("--plot", default=None, metavar="FILE", help="histogram and CDF of peak-to-peak (PNG)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask.distributed scheduler address")
    p.add_argument("--exact-check", type=int, default=0, metavar="K",
                   help="re-evaluate the first K assemblies with the exact model and report the difference")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_tolerance)

    p = subparsers.add_parser("sensitivity", help="which error matters: one-at-a-time ranking or Sobol indices")
    add_config_argument(p)
    p.add_argument("--method", choices=("oat", "sobol"), default="sobol")
    p.add_argument("--samples", type=int, default=DEFAULT_SOBOL_SAMPLES, help="Sobol base samples, a power of 2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--model", choices=MODELS, default=None,
                   help="default: paper for oat (the paper's curves), linear for sobol")
    p.add_argument("--combine", choices=COMBINES, default=None,
                   help="default: single for oat, loaded for sobol")
    p.add_argument("--metric", choices=("peak_to_peak", "max_abs", "rms", "mean", "lost_motion"), default="peak_to_peak",
                   help="per-assembly metric; lost_motion: the loaded drive's, under [load] (docs/load.md)")
    p.add_argument("--step-deg", type=float, default=MC_STEP_DEG, help=f"WG step [deg] (default {MC_STEP_DEG:g})")
    p.add_argument("--plot", default=None, metavar="FILE", help="bar chart (PNG)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_sensitivity)

    p = subparsers.add_parser("allocate", help="cheapest tolerances meeting a TE budget at a yield")
    _common(p, samples=DEFAULT_OPT_SAMPLES, models=FIRST_ORDER_MODELS)
    p.add_argument("--spec-arcsec", type=float, default=None, help="peak-to-peak TE budget [arcsec]")
    p.add_argument("--spec-lost-motion-arcmin", type=bounded_number("--spec-lost-motion-arcmin", unit="arcmin", minimum=0.0,
                   min_inclusive=False), default=None,
                   help="lost-motion budget [arcmin] of the loaded drive under [load] (instead of --spec-arcsec; docs/load.md)")
    p.add_argument("--positions", type=bounded_number("--positions", integer=True, minimum=2), default=72,
                   help="WG positions of the lost motion (default 72)")
    p.add_argument("--yield", dest="yield_", type=float, required=True, help="required fraction of drives, in (0, 1)")
    p.add_argument("--verify-samples", type=int, default=DEFAULT_VERIFY_SAMPLES)
    p.add_argument("--bounds-factor", type=float, default=10.0,
                   help="each tolerance within [t0/F, t0*F] of the config's value (default 10)")
    p.set_defaults(func=cmd_allocate)
