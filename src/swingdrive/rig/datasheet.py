"""The drive's datasheet: each figure as predicted by the loaded-drive model, as measured, and against a spec.

A reducer maker's datasheet states a few figures (GB/T 35089, GB/T 40731; the makers' catalogues): the
ratio, rated torque and torque capacity, transmission accuracy over one output revolution, lost motion,
hysteresis loss, torsional rigidity (or K1–K3), backlash. :func:`datasheet_table` puts them in one table:

* **predicted**: :func:`swingdrive.load.datasheet` (MODEL.md sect. 9) for lost motion, rigidity, backlash,
  rated torque and capacity; the transmission accuracy and the lost motion in motion from the loaded
  deviation ``dtheta(phi, +-T)`` over a ring revolution at the working load ``[load] torque`` (the test
  runs against a load that resists the motion both ways); K1–K3 as the secants of the model's curve
  (mean over the WG positions) over the thresholds' ranges; the hysteresis loss of the frictionless model
  is its backlash (MODEL.md sect. 9: no hysteresis beyond it);
* **measured**: :func:`swingdrive.rig.hysteresis.analyze_hysteresis` (hysteresis test) and
  :func:`swingdrive.rig.bidirectional.analyze_bidirectional` (TE test; a one-way recording gives the
  transmission accuracy from the synchronous average of ``rig analyze``);
* **spec** (a TOML table, e.g. ``lost_motion_arcmin = 1.0`` or ``rigidity_Nm_per_arcmin = {min = 60}``):
  a bare number is a limit in the figure's own sense (at most for play and error, at least for stiffness
  and torque; the ratio must match within 0.1 %); each of predicted and measured gets pass or FAIL.

The table is data (:class:`DatasheetTable`, ``to_dict``); :func:`write_datasheet_html` and
:func:`write_datasheet_pdf` (ReportLab) lay it out; the report and the web app can show the same rows.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swingdrive import __version__
from swingdrive.exceptions import ConfigError

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass

RATIO_SPEC_TOLERANCE = 1e-3  # a ratio matches its spec within 0.1 % (a measured ratio carries the TE's drift)
TE_STEP_DEG = 0.5  # WG step of the predicted loaded deviation over a ring revolution (~70 points per WG lobe pass)
RAD_PER_ARCMIN = math.pi / 10800.0
from swingdrive.constants import RAD_PER_ARCSEC  # noqa: E402

# key, label, unit, sense of a bare spec number ("max": at most, "min": at least, "eq": equal)
ROWS = (
    ("ratio", "ratio i", "-", "eq"),
    ("rated_torque_Nm", "rated torque T_R", "N m", "min"),
    ("torque_capacity_Nm", "torque capacity", "N m", "min"),
    ("transmission_accuracy_arcsec", "transmission accuracy", "arcsec", "max"),
    ("lost_motion_in_motion_arcsec", "lost motion in motion (TE test)", "arcsec", "max"),
    ("te_repeatability_arcsec", "TE repeatability", "arcsec", "max"),
    ("lost_motion_arcmin", "lost motion (+-3 % T_R)", "arcmin", "max"),
    ("hysteresis_loss_arcmin", "hysteresis loss", "arcmin", "max"),
    ("rigidity_Nm_per_arcmin", "torsional rigidity (50-100 % T_R)", "N m/arcmin", "min"),
    ("k1_Nm_per_arcmin", "K1 (0..T1)", "N m/arcmin", "min"),
    ("k2_Nm_per_arcmin", "K2 (T1..T2)", "N m/arcmin", "min"),
    ("k3_Nm_per_arcmin", "K3 (T2..T_R)", "N m/arcmin", "min"),
    ("backlash_arcmin", "backlash", "arcmin", "max"),
    ("hysteresis_repeatability_arcmin", "hysteresis repeatability", "arcmin", "max"),
)
ROW_KEYS = tuple(r[0] for r in ROWS)


@dataclass
class DatasheetRow:
    """One figure of the datasheet."""

    key: str
    label: str
    unit: str
    predicted: float | None = None
    measured: float | None = None
    spec_min: float | None = None
    spec_max: float | None = None
    note: str = ""

    def _judge(self, v):
        if v is None or (self.spec_min is None and self.spec_max is None):
            return None
        if self.key == "ratio" and self.spec_min is not None and self.spec_min == self.spec_max:
            return abs(v / self.spec_min - 1.0) <= RATIO_SPEC_TOLERANCE
        ok = True
        if self.spec_min is not None:
            ok &= v >= self.spec_min
        if self.spec_max is not None:
            ok &= v <= self.spec_max
        return bool(ok)

    @property
    def predicted_pass(self):
        """The predicted value against the spec: True, False, or None (no value or no spec)."""
        return self._judge(self.predicted)

    @property
    def measured_pass(self):
        """The measured value against the spec: True, False, or None (no value or no spec)."""
        return self._judge(self.measured)

    @property
    def spec_text(self) -> str:
        """The spec as text (``<= x``, ``>= x``, ``= x``, ``lo .. hi``), or ``""`` without one."""
        if self.spec_min is None and self.spec_max is None:
            return ""
        if self.spec_min is not None and self.spec_min == self.spec_max:
            return f"= {self.spec_min:.6g}" + (" (0.1 %)" if self.key == "ratio" else "")
        if self.spec_max is None:
            return f">= {self.spec_min:.6g}"
        if self.spec_min is None:
            return f"<= {self.spec_max:.6g}"
        return f"{self.spec_min:.6g} .. {self.spec_max:.6g}"

    def to_dict(self) -> dict:
        """The figure, its values in its unit, the spec and the verdicts as JSON values."""
        return {"key": self.key, "label": self.label, "unit": self.unit, "predicted": self.predicted,
                "measured": self.measured, "spec": self.spec_text or None, "spec_min": self.spec_min,
                "spec_max": self.spec_max, "predicted_pass": self.predicted_pass, "measured_pass": self.measured_pass,
                "note": self.note}


@dataclass
class DatasheetTable:
    """The datasheet: rows, the conditions, and the results they came from (for figures)."""

    rows: list
    conditions: dict
    notes: list = field(default_factory=list)
    predicted: object = None  # swingdrive.load.Datasheet
    hysteresis: object = None  # HysteresisResult
    bidirectional: object = None  # BidirectionalResult or RigAnalysis

    def row(self, key: str) -> DatasheetRow:
        """The row of figure ``key`` (one of :data:`ROW_KEYS`)."""
        return next(r for r in self.rows if r.key == key)

    @property
    def passed(self):
        """True/False when a spec was given (every judged value passes), else None."""
        judged = [p for r in self.rows for p in (r.predicted_pass, r.measured_pass) if p is not None]
        return None if not judged else all(judged)

    def to_dict(self) -> dict:
        """The conditions, the rows and the verdict as JSON values."""
        return {"conditions": self.conditions, "rows": [r.to_dict() for r in self.rows], "passed": self.passed,
                "notes": list(self.notes)}


def spec_from_document(data: dict, where: str = "spec") -> dict:
    """A spec document (TOML, read by :func:`swingdrive.config.core.read_toml_file`; keys at the top or in a
    ``[spec]`` table) -> ``{key: (min, max)}`` (:func:`parse_spec`); ``where`` names it in messages."""
    return parse_spec(data.get("spec", data) if isinstance(data.get("spec"), dict) else data, where)


def parse_spec(table: dict, where: str = "spec") -> dict:
    """``{key: number | {min=, max=}}`` -> ``{key: (min, max)}``; unknown keys and bad values are errors."""
    senses = {k: s for k, _, _, s in ROWS}
    out = {}
    for key, value in table.items():
        if key not in senses:
            raise ConfigError(f"{where}: unknown key {key!r}; valid keys: {', '.join(ROW_KEYS)}")

        def num(v, what, key=key):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"{where}: {key}{what}={v!r}: must be a finite number >= 0 (in the key's unit)")
            return float(v)

        if isinstance(value, dict):
            bad = set(value) - {"min", "max"}
            if bad or not value:
                raise ConfigError(f"{where}: {key} = {value!r}: give a number, or a table with min and/or max")
            lo = num(value["min"], ".min") if "min" in value else None
            hi = num(value["max"], ".max") if "max" in value else None
            if lo is not None and hi is not None and lo > hi:
                raise ConfigError(f"{where}: {key}: min={lo:g} is above max={hi:g}")
        else:
            v = num(value, "")
            lo, hi = {"max": (None, v), "min": (v, None), "eq": (v, v)}[senses[key]]
        out[key] = (lo, hi)
    return out


def predicted_bidirectional(design, load, errors=None, model: str = "exact", torque=None, step_deg: float = TE_STEP_DEG) -> dict:
    """Transmission accuracy and lost motion in motion of the model under a running load ``torque`` [N m].

    Forward the drive transmits ``+T`` (the load resists), backward ``-T``: the output deviates by
    ``dtheta(phi, +-T)``; the accuracy of a direction is its peak-to-peak over a ring revolution [arcsec].
    """
    from swingdrive.load import solve_load
    from swingdrive.te.api import ring_revolution

    t = float(load.torque if torque is None else torque)
    sol = solve_load(design, load, ring_revolution(design, step_deg), [t, -t], errors, model)
    d_f, d_b = sol.dtheta[:, 0] / RAD_PER_ARCSEC, sol.dtheta[:, 1] / RAD_PER_ARCSEC
    return {"load_torque_Nm": t, "accuracy_forward_arcsec": float(np.ptp(d_f)), "accuracy_backward_arcsec": float(np.ptp(d_b)),
            "transmission_accuracy_arcsec": float(max(np.ptp(d_f), np.ptp(d_b))),
            "lost_motion_in_motion_arcsec": float(np.mean(d_b - d_f))}


def predicted_k(design, load, errors, model, rated_torque, thresholds, wg_angle=None) -> tuple:
    """K1, K2, K3 [N m/arcmin] of the model: secants of the curve (mean over the WG positions ``wg_angle``
    [rad], default the datasheet's) over ``0..T1``, ``T1..T2``, ``T2..T_R``, from the centre of the
    zero-torque interval, both halves averaged."""
    from swingdrive.load import datasheet_positions, solve_load
    from swingdrive.load.solver import tooth_set, zero_torque_interval

    phi = datasheet_positions(design) if wg_angle is None else np.atleast_1d(np.asarray(wg_angle, float))
    t1, t2 = thresholds
    levels = np.array([t1, t2, rated_torque])
    sol = solve_load(design, load, phi, np.concatenate([levels, -levels]), errors, model)
    wind = -sol.dtheta.mean(axis=0) / RAD_PER_ARCMIN  # wind-up, mean over positions [arcmin]
    lo, hi = zero_torque_interval(tooth_set(design, load, phi, errors, model))
    zero = np.where(hi > lo, 0.5 * (lo + hi), solve_load(design, load, phi, [0.0], errors, model).dtheta[:, 0])
    c = float(-zero.mean() / RAD_PER_ARCMIN)
    pos, neg = np.concatenate(([c], wind[:3])), np.concatenate(([c], wind[3:]))
    edges = np.array([0.0, t1, t2, rated_torque])
    return tuple(0.5 * ((edges[j + 1] - edges[j]) / (pos[j + 1] - pos[j]) + (edges[j + 1] - edges[j]) / (neg[j] - neg[j + 1]))
                 for j in range(3))


def datasheet_table(design=None, load=None, errors=None, *, model: str = "exact", hysteresis=None, bidirectional=None,
                    spec: dict | None = None, thresholds_Nm=None, rated_torque_Nm: float | None = None, predict: bool = True,
                    source: str = "") -> DatasheetTable:
    """The datasheet table of a drive: predicted, measured (when given), against a spec (when given).

    Parameters
    ----------
    design : Design, optional
        Default: the paper's drive.
    load : LoadSpec, optional
        The ``[load]`` table (default values when None).
    errors : ErrorSet, optional
        Component errors of the prediction.
    model : {"exact", "linear", "paper"}
        Model of each tooth's kinematic TE.
    hysteresis : HysteresisResult, optional
        A measured hysteresis test.
    bidirectional : BidirectionalResult or RigAnalysis, optional
        A measured TE test (a one-way :class:`~swingdrive.rig.analysis.RigAnalysis` gives the
        transmission accuracy only).
    spec : dict, optional
        ``{key: (min, max)}`` (:func:`parse_spec`, :func:`spec_from_document`).
    thresholds_Nm : (T1, T2), optional
        For K1–K3 (default: those of the hysteresis test, if any).
    rated_torque_Nm : float, optional
        ``T_R`` of the prediction [N m]; default ``load.rated_torque``, else the torque capacity (pass the
        ``T_R`` the hysteresis test ran to, so that both columns are read at the same torques).
    predict : bool
        Compute the predicted column (False: measured figures only).
    source : str
        Where the drive came from (config path), for the conditions.

    Returns
    -------
    DatasheetTable
    """
    from swingdrive.design import PAPER_DESIGN

    design = design or PAPER_DESIGN
    if load is None:
        from swingdrive.load import LoadSpec

        load = LoadSpec()
    if rated_torque_Nm is not None:
        from dataclasses import replace

        load = replace(load, rated_torque=float(rated_torque_Nm))
    rows = {k: DatasheetRow(k, label, unit) for k, label, unit, _ in ROWS}
    notes = []
    th = thresholds_Nm or (hysteresis.thresholds_Nm if hysteresis is not None else None)
    cond = {"config": source or "built-in paper drive (Wei 2020, sect. 5)", "model": model, "contact_law": load.contact_law,
            "load_torque_Nm": float(load.torque), "thresholds_Nm": list(th) if th else None,
            "software": f"swingdrive {__version__}", "date": _dt.date.today().isoformat()}
    rows["ratio"].predicted = float(design.ratio)
    ds = None
    if predict:
        ds = _predicted_rows(rows, design, load, errors, model, th, rated_torque_Nm is not None, notes)
        cond["rated_torque_Nm"] = ds.rated_torque_Nm
    else:
        notes.append("predicted figures not computed (measured only)")
    if hysteresis is not None:
        _hysteresis_rows(rows, hysteresis, ds, notes)
        cond["hysteresis_test"] = hysteresis.source
    if bidirectional is not None:
        _bidirectional_rows(rows, bidirectional, notes)
        cond["te_test"] = bidirectional.source
    for key, (lo, hi) in (spec or {}).items():
        rows[key].spec_min, rows[key].spec_max = lo, hi
    keep = [r for r in rows.values() if r.predicted is not None or r.measured is not None or r.spec_min is not None or r.spec_max is not None]
    return DatasheetTable(keep, cond, notes, ds, hysteresis, bidirectional)


def _predicted_rows(rows: dict, design, load, errors, model: str, th, rated_given: bool, notes: list):
    """Fill the predicted column (:func:`swingdrive.load.datasheet`, :func:`predicted_bidirectional`,
    :func:`predicted_k` when thresholds ``th`` [N m] are given); returns the model's ``Datasheet``."""
    from swingdrive.load import datasheet

    ds = datasheet(design, load, errors, model, te_wg_angle=np.zeros(1))
    t_r = ds.rated_torque_Nm
    rows["rated_torque_Nm"].predicted = t_r
    if rated_given:
        rows["rated_torque_Nm"].note = "as given (the T_R of the hysteresis test)"
    elif ds.rated_torque_source == "rated_torque":
        rows["rated_torque_Nm"].note = "[load] rated_torque"
    else:
        rows["rated_torque_Nm"].note = "= torque capacity (no [load] rated_torque)"
    rows["torque_capacity_Nm"].predicted = ds.torque_capacity_Nm
    rows["torque_capacity_Nm"].note = f"max Hertz pressure {ds.allowable_pressure_MPa:g} MPa"
    rows["lost_motion_arcmin"].predicted = ds.lost_motion_arcmin
    rows["rigidity_Nm_per_arcmin"].predicted = ds.rigidity_Nm_per_arcmin
    rows["backlash_arcmin"].predicted = ds.backlash_arcmin
    rows["hysteresis_loss_arcmin"].predicted = ds.backlash_arcmin
    rows["hysteresis_loss_arcmin"].note = "predicted: frictionless model, = backlash"
    bi = predicted_bidirectional(design, load, errors, model)
    rows["transmission_accuracy_arcsec"].predicted = bi["transmission_accuracy_arcsec"]
    rows["transmission_accuracy_arcsec"].note = f"at the running load {bi['load_torque_Nm']:g} N m"
    rows["lost_motion_in_motion_arcsec"].predicted = bi["lost_motion_in_motion_arcsec"]
    if th:
        if not (0 < th[0] < th[1] < t_r):
            raise ConfigError(f"thresholds_Nm={th[0]:g},{th[1]:g}: need 0 < T1 < T2 < rated torque {t_r:.6g} N m")
        for key, k in zip(("k1_Nm_per_arcmin", "k2_Nm_per_arcmin", "k3_Nm_per_arcmin"),
                          predicted_k(design, load, errors, model, t_r, th)):
            rows[key].predicted = float(k)
    notes.extend(ds.warnings)
    notes.append(f"predicted lost motion: the largest over {ds.wg_angle.size} WG positions; rigidity: their mean")
    return ds


def _hysteresis_rows(rows: dict, h, ds, notes: list) -> None:
    """Fill the measured column from a :class:`~swingdrive.rig.hysteresis.HysteresisResult` ``h``."""
    rows["lost_motion_arcmin"].measured = h.lost_motion_arcmin
    rows["hysteresis_loss_arcmin"].measured = h.hysteresis_loss_arcmin
    rows["rigidity_Nm_per_arcmin"].measured = h.rigidity_Nm_per_arcmin
    rows["hysteresis_repeatability_arcmin"].measured = h.repeatability_arcmin
    rows["rated_torque_Nm"].measured = h.rated_torque_Nm
    if not rows["rated_torque_Nm"].note:
        rows["rated_torque_Nm"].note = "measured column: the T_R the test was run to"
    if h.k_Nm_per_arcmin:
        for key, k in zip(("k1_Nm_per_arcmin", "k2_Nm_per_arcmin", "k3_Nm_per_arcmin"), h.k_Nm_per_arcmin):
            rows[key].measured = k
    if ds is not None and abs(h.rated_torque_Nm / ds.rated_torque_Nm - 1) > 1e-6:
        notes.append(f"the hysteresis test ran to T_R = {h.rated_torque_Nm:g} N m, the prediction uses {ds.rated_torque_Nm:.6g} N m: "
                     f"lost motion and rigidity are read at different torques")
    rows["backlash_arcmin"].note = "a loaded loop does not separate backlash from friction: not measured"


def _bidirectional_rows(rows: dict, b, notes: list) -> None:
    """Fill the measured column from a TE test: a bidirectional result, or a one-way rig analysis."""
    if hasattr(b, "transmission_accuracy_arcsec"):
        rows["transmission_accuracy_arcsec"].measured = b.transmission_accuracy_arcsec
        rows["lost_motion_in_motion_arcsec"].measured = b.lost_motion_in_motion_arcsec
        rows["te_repeatability_arcsec"].measured = b.repeatability_arcsec
        rows["ratio"].measured = abs(b.measured_ratio)
    else:  # a one-way rig analysis
        rows["transmission_accuracy_arcsec"].measured = b.te_peak_to_peak_deg * 3600.0
        rows["ratio"].measured = abs(b.measured_ratio)
        notes.append("the TE recording turns one way: transmission accuracy from its synchronous average; no lost motion in motion")


# --- layout -----------------------------------------------------------------------------------------
def _num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.4g}"


def _status(p) -> str:
    return "" if p is None else ("pass" if p else "FAIL")


def table_rows(t: DatasheetTable) -> list:
    """The table as text cells: figure, unit, predicted, measured, spec, predicted vs spec, measured vs spec, note."""
    return [[r.label, r.unit, _num(r.predicted), _num(r.measured), r.spec_text, _status(r.predicted_pass),
             _status(r.measured_pass), r.note] for r in t.rows]


HEADERS = ["figure", "unit", "predicted", "measured", "spec", "predicted vs spec", "measured vs spec", "note"]


def datasheet_figures(t: DatasheetTable) -> list:
    """(caption, matplotlib Figure) of the datasheet: the torque–angle curve (predicted, and the measured
    loop), the hysteresis loop with its figures, the bidirectional TE test."""
    from swingdrive.rig.plot import pyplot

    plt = pyplot()
    figs = []
    if t.predicted is not None or t.hysteresis is not None:
        fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
        if t.hysteresis is not None:
            h = t.hysteresis
            ax.plot(h.loop_torque_Nm, h.loop_angle_arcmin, ".", ms=0.6, color="tab:blue", alpha=0.4, rasterized=True)
            ax.plot([], [], "o", ms=3, color="tab:blue", label="measured loop")
        if t.predicted is not None:
            ax.plot(t.predicted.curve_torque_Nm, t.predicted.curve_angle_arcmin, "-", color="tab:red", lw=1.5,
                    label=f"predicted ({t.conditions['model']} model, {t.conditions['contact_law']} contact, mean over positions)")
        ax.set_xlabel("torque [N m]")
        ax.set_ylabel("angle [arcmin]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title("torque-angle curve")
        figs.append(("Torque-angle curve: predicted and measured", fig))
    if t.hysteresis is not None:
        from swingdrive.rig.plot_tests import plot_hysteresis

        figs.append(("Hysteresis test: each figure marked where it was read", plot_hysteresis(t.hysteresis)))
    if t.bidirectional is not None and hasattr(t.bidirectional, "transmission_accuracy_arcsec"):
        from swingdrive.rig.plot_tests import plot_bidirectional

        figs.append(("Bidirectional TE test", plot_bidirectional(t.bidirectional)))
    return figs


def _png(fig, dpi=110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


CSS = """body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #ccc;padding:4px 8px;text-align:left}
th{background:#f0f0f0}td.num{text-align:right;font-variant-numeric:tabular-nums}td.pass{color:#176e17;font-weight:600}
td.FAIL{color:#b00;font-weight:700}figure{margin:1.5em 0}img{max-width:100%}figcaption{color:#555;font-size:0.9em}
.note{color:#555;font-size:0.9em}.verdict{font-size:1.1em;font-weight:700}"""


def write_datasheet_html(t: DatasheetTable, path) -> Path:
    """A self-contained HTML page of the datasheet (figures embedded as PNG data URIs)."""
    import matplotlib.pyplot as plt

    e = lambda x: html.escape(str(x), quote=True)  # noqa: E731
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Datasheet</title><style>{CSS}</style></head><body>",
           "<h1>Drive datasheet</h1>", "<table>"]
    for k, v in t.conditions.items():
        if v is not None:
            out.append(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>")
    out.append("</table>")
    if t.passed is not None:
        out.append(f"<p class='verdict'>Against the spec: {'all figures pass' if t.passed else 'at least one figure FAILS'}</p>")
    out.append("<table><thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in HEADERS) + "</tr></thead><tbody>")
    for row in table_rows(t):
        cells = []
        for j, c in enumerate(row):
            cls = "num" if j in (2, 3) else (c if c in ("pass", "FAIL") else "")
            cells.append(f"<td class='{cls}'>{e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    for n in t.notes:
        out.append(f"<p class='note'>{e(n)}</p>")
    for caption, fig in datasheet_figures(t):
        uri = "data:image/png;base64," + base64.b64encode(_png(fig)).decode()
        plt.close(fig)
        out.append(f"<figure><img alt='{e(caption)}' src='{uri}'><figcaption>{e(caption)}</figcaption></figure>")
    out.append("<p class='note'>Definitions: MODEL.md sect. 9 and docs/rig.md (lost motion between the loop's mid-points at "
               "+-3 % T_R; hysteresis loss the loop's width at zero torque; rigidity the secant of the mid-line from 50 to "
               "100 % T_R; transmission accuracy the largest positive plus the largest negative deviation over one output "
               "revolution).</p></body></html>")
    p = Path(path)
    p.write_text("\n".join(out), encoding="utf-8")
    return p


def write_datasheet_pdf(t: DatasheetTable, path) -> int:
    """The datasheet as a PDF (ReportLab): the conditions, the table, the figures. Returns the page count."""
    import matplotlib.pyplot as plt
    from reportlab.lib import colors
    from reportlab.lib.pagesizes import A4, landscape
    from reportlab.lib.styles import getSampleStyleSheet
    from reportlab.lib.units import mm
    from reportlab.platypus import Image, PageBreak, Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle

    styles = getSampleStyleSheet()
    small = styles["BodyText"].clone("small", fontSize=7.5, leading=9)
    pages = {"n": 0}

    def count(canvas, doc):
        pages["n"] = doc.page
        canvas.setFont("Helvetica", 7)
        canvas.drawRightString(doc.pagesize[0] - 12 * mm, 8 * mm, f"swingdrive datasheet - page {doc.page}")

    doc = SimpleDocTemplate(str(path), pagesize=landscape(A4), leftMargin=12 * mm, rightMargin=12 * mm, topMargin=12 * mm,
                            bottomMargin=14 * mm, title="Drive datasheet", author=f"swingdrive {__version__}")
    e = lambda x: html.escape(str(x))  # noqa: E731
    story = [Paragraph("Drive datasheet", styles["Title"])]
    story.append(Paragraph("; ".join(f"<b>{e(k)}</b>: {e(v)}" for k, v in t.conditions.items() if v is not None), small))
    if t.passed is not None:
        story.append(Paragraph(f"<b>Against the spec: {'all figures pass' if t.passed else 'at least one figure FAILS'}</b>",
                               styles["BodyText"]))
    story.append(Spacer(1, 4 * mm))
    data = [[Paragraph(f"<b>{e(h)}</b>", small) for h in HEADERS]] + [[Paragraph(e(c), small) if j in (0, 7) else c for j, c in enumerate(row)] for row in table_rows(t)]
    tbl = Table(data, repeatRows=1, colWidths=[55 * mm, 22 * mm, 22 * mm, 22 * mm, 25 * mm, 22 * mm, 22 * mm, 83 * mm])
    style = [("GRID", (0, 0), (-1, -1), 0.4, colors.grey), ("BACKGROUND", (0, 0), (-1, 0), colors.Color(0.92, 0.92, 0.92)),
             ("FONTSIZE", (0, 0), (-1, -1), 7.5), ("VALIGN", (0, 0), (-1, -1), "TOP"), ("ALIGN", (2, 1), (3, -1), "RIGHT")]
    for i, row in enumerate(table_rows(t), start=1):
        for j in (5, 6):
            if row[j] == "FAIL":
                style.append(("TEXTCOLOR", (j, i), (j, i), colors.red))
            elif row[j] == "pass":
                style.append(("TEXTCOLOR", (j, i), (j, i), colors.darkgreen))
    tbl.setStyle(TableStyle(style))
    story.append(tbl)
    for n in t.notes:
        story.append(Paragraph(e(n), small))
    for caption, fig in datasheet_figures(t):
        w, h = fig.get_size_inches()
        png = _png(fig, dpi=130)
        plt.close(fig)
        width = 250 * mm
        height = min(width * h / w, 165 * mm)
        story += [PageBreak(), Paragraph(e(caption), styles["Heading3"]), Image(io.BytesIO(png), width=height * w / h, height=height)]
    doc.build(story, onFirstPage=count, onLaterPages=count)
    return pages["n"]
