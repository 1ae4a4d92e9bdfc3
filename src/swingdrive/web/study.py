"""The web app's tolerance studies: a Monte Carlo in a background thread, its options and its JSON.

A :class:`StudyJob` runs :func:`~swingdrive.analysis.tolerance.monte_carlo` in a thread; the
library's progress callback reports every chunk, so that the page can poll the progress
(``GET /api/study/{id}``) and cancel between chunks. :class:`FullStudyJob` is the page's full
study: the budget [arcsec], the yield and its interval, percentile intervals, and the result
object kept for the sensitivity, the allocation and the report of the study on screen. The
endpoints are in :mod:`swingdrive.web.routes_study`.
"""

from __future__ import annotations

import threading
import time
import uuid

import numpy as np

from swingdrive.analysis.tolerance import Cancelled as StudyCancelled  # the library's stop signal for a progress callback
from swingdrive.constants import ARCSEC_PER_RAD
from swingdrive.exceptions import ConfigError, SwingdriveError
from swingdrive.web.common import (
    HISTOGRAM_BINS,
    MAX_EXACT_SAMPLES,
    MAX_STUDY_SAMPLES,
    RESOLUTION_ARCSEC,
    below_resolution,
    choice,
    float_option,
    int_option,
    options_of,
)
from swingdrive.web.validate import release_freed_memory


class StudyJob:
    """A tolerance study running in a background thread; progress in assemblies, cancel between chunks.

    Parameters
    ----------
    cfg : Config
        The drive and its ``[tolerances]``.
    opts : dict
        ``model``, ``combine``, ``samples``, ``seed`` (and for :class:`FullStudyJob` ``spec_arcsec``,
        ``confidence``).
    """

    def __init__(self, cfg, opts: dict):
        self.id = uuid.uuid4().hex[:12]
        self.cfg = cfg
        self.opts = opts
        self.total = opts["samples"]
        self.done = 0
        self.state = "running"
        self.message = ""
        self.result = None
        self.started = time.monotonic()
        self.elapsed = 0.0
        self.cancel_event = threading.Event()
        self.thread = threading.Thread(target=self._run, name=f"study-{self.id}", daemon=True)

    def start(self):
        """Start the study in its background thread and return the job (``StudyJob(...).start()``)."""
        self.thread.start()
        return self

    def cancel(self):
        """Ask the study to stop: the next progress callback (after the current chunk) ends it as ``cancelled``."""
        self.cancel_event.set()

    def status(self) -> dict:
        """The job's state for ``GET /api/study/{id}``, as plain values.

        Returns
        -------
        dict
            ``id``; ``state`` (``running``, ``done``, ``cancelled`` or ``error``); ``done`` and ``total``
            assemblies and their ratio ``progress`` [-]; ``message`` (why it stopped, else empty);
            ``elapsed_s`` [s], running time so far or of the whole run; ``result``, the study's JSON once done
            (else None).
        """
        return {
            "id": self.id, "state": self.state, "done": self.done, "total": self.total,
            "progress": self.done / self.total if self.total else 0.0, "message": self.message,
            "elapsed_s": (time.monotonic() - self.started) if self.state == "running" else self.elapsed,
            "result": self.result,
        }

    def _tick(self, done, total=None):
        self.done = min(done, self.total)  # a second histogram pass of a streamed run counts to 2 x samples
        if self.cancel_event.is_set():
            raise StudyCancelled()

    def _compute(self) -> dict:
        """The study and its result for the page (JSON-able); a subclass may run another study."""
        res = run_study(self.cfg, self.opts, self._tick)
        return study_json(res, self.opts)

    def _run(self):
        try:
            self.result = self._compute()
            self.state = "done"
        except StudyCancelled:
            self.state = "cancelled"
            self.message = f"cancelled after {self.done} of {self.total} assemblies"
        except SwingdriveError as exc:
            self.state = "error"
            self.message = str(exc)
        except Exception as exc:  # a bug: report it on the page, keep serving
            self.state = "error"
            self.message = f"internal error: {type(exc).__name__}: {exc}"
        finally:
            self.elapsed = time.monotonic() - self.started
            release_freed_memory()  # the study's chunk arrays: back to the OS, not kept by the allocator


class FullStudyJob(StudyJob):
    """The page's full study: a :class:`StudyJob` that keeps the result object and counts the yield."""

    raw = None  # the ToleranceResult once done (the sensitivity, allocation and report of the page use it)

    def _compute(self):  # run, states, cancel and errors: StudyJob._run
        from swingdrive.analysis import tolerance as tol

        spec = self.cfg.tolerance_spec()
        o = self.opts
        res = tol.monte_carlo(self.cfg.design, spec, samples=o["samples"], seed=o["seed"], model=o["model"],
                              combine=o["combine"], callback=self._tick,
                              spec_rad=o["spec_arcsec"] / ARCSEC_PER_RAD if o["spec_arcsec"] else None)
        self.raw = res
        return full_study_json(res, o)


def run_study(cfg, opts, tick):
    """:func:`~swingdrive.analysis.tolerance.monte_carlo` with ``tick(done, total)`` as its progress callback.

    The library calls it after every chunk (every assembly of the exact model); cancelling makes
    ``tick`` raise :class:`StudyCancelled`, which stops the run within about one chunk.
    """
    from swingdrive.analysis import tolerance as tol

    spec = cfg.tolerance_spec()
    return tol.monte_carlo(cfg.design, spec, samples=opts["samples"], seed=opts["seed"], model=opts["model"],
                           combine=opts["combine"], callback=tick)


def study_json(res, opts) -> dict:
    """Statistics of a study for the page: the metrics' mean, std and percentiles [arcsec], a histogram."""
    summ = res.summary()
    p2p = np.asarray(res.peak_to_peak) * ARCSEC_PER_RAD
    counts, edges = np.histogram(p2p, bins=HISTOGRAM_BINS)
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        rows.append({"metric": name, **{k: s[k] * 3600.0 for k in ("mean", "std", "p50", "p95", "p99")}})
    return {
        "samples": res.samples, "seed": res.seed, "model": res.model, "combine": res.combine,
        "table": rows, "histogram": {"counts": counts, "edges": edges},
        "jam_fraction": summ.get("jam_fraction"),
        "p95_arcsec": summ["peak_to_peak_deg"]["p95"] * 3600.0, "p99_arcsec": summ["peak_to_peak_deg"]["p99"] * 3600.0,
    }


def _study_combine(value):
    if value not in ("loaded", "rigid"):
        raise ConfigError(f"options.study_combine={value!r}: a study simulates whole drives; choose loaded "
                          "(all driving teeth) or rigid (most advanced tooth), not a single tooth")
    return value


def study_options(body) -> dict:
    """The full study's options: model, ``study_combine``, samples, seed, confidence [0-1], ``spec_arcsec`` or None."""
    opts = options_of(body)
    model = choice("model", opts.get("model", "linear"), ("paper", "linear", "exact"))
    o = {
        "model": model,
        "combine": _study_combine(opts.get("study_combine", "loaded")),
        "samples": int_option(opts, "samples", 2000, 1, MAX_EXACT_SAMPLES if model == "exact" else MAX_STUDY_SAMPLES),
        "seed": int_option(opts, "seed", 0, 0, 2**63 - 1),
        "confidence": float_option(opts, "confidence", 95.0, 50.0, 99.9, "%") / 100.0,
    }
    spec = opts.get("spec", "")
    o["spec_arcsec"] = None if spec in ("", None) else float_option(opts, "spec", 0.0, 1e-9, 1e7, "arcsec")
    return o


def full_study_json(res, opts) -> dict:
    """Statistics of a :class:`ToleranceResult` for the page: table with percentile intervals, yield."""
    conf = opts["confidence"]
    spec_rad = opts["spec_arcsec"] / ARCSEC_PER_RAD if opts["spec_arcsec"] else None
    summ = res.summary(spec_rad=spec_rad, confidence=conf)
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        row = {"metric": name}
        for k in ("mean", "std", "p50", "p95", "p99"):
            row[k] = float(below_resolution(s[k] * 3600.0))
            ci = s.get(f"{k}_ci")
            if ci is not None:
                row[f"{k}_ci"] = [float(below_resolution(v * 3600.0)) for v in ci]
        rows.append(row)
    counts, edges = res.histogram("peak_to_peak", bins=HISTOGRAM_BINS)
    out = {
        "samples": res.samples, "seed": res.seed, "model": res.model, "combine": res.combine, "confidence": conf,
        "table": rows, "histogram": {"counts": counts, "edges": np.asarray(edges) * ARCSEC_PER_RAD},
        "jam_fraction": summ.get("jam_fraction"),
        "p95_arcsec": summ["peak_to_peak_deg"]["p95"] * 3600.0, "p99_arcsec": summ["peak_to_peak_deg"]["p99"] * 3600.0,
        "spec_arcsec": opts["spec_arcsec"], "yield": summ.get("yield"), "yield_ci": summ.get("yield_ci"),
        "resolution_arcsec": RESOLUTION_ARCSEC,
    }
    return out
