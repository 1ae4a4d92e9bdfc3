"""One self-contained HTML report of a drive (and optionally a PDF of the same content).

What an engineer sends a colleague: the design and its checks, a picture of the drive, the
profiles, the transmission error of each component error and of all together (three models
overlaid), the tolerance study and the sensitivity indices when the config has ``[tolerances]``,
and the comparison with a rig recording when one is given. Every figure is a PNG embedded as a
``data:`` URI and the style sheet is inline, so the file opens anywhere, offline, and can be
mailed as it is. The PDF (matplotlib ``PdfPages``, no external tool) holds a text page of the
tables and one page per figure.

Nothing here computes the model: sections call the library (see :mod:`swingdrive.report.data`),
and a section whose library part is not installed is replaced by a note saying so.
"""

from __future__ import annotations

import datetime as _dt
import html
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swingdrive import __version__
from swingdrive.exceptions import ConfigError
from swingdrive.report import data as D
from swingdrive.report import figures as F
from swingdrive.report import sections_opt as OPT

ARCSEC = 3600.0


@dataclass
class Section:
    """A part of the report: an anchor id, a title, HTML body, the figures (for the PDF) and text lines."""

    id: str
    title: str
    body: str = ""
    figures: list = field(default_factory=list)  # (caption, matplotlib Figure)
    lines: list = field(default_factory=list)  # plain-text summary for the PDF
    note: str | None = None  # set when the section is omitted


@dataclass
class ReportOptions:
    """Choices of a report. ``model``/``combine`` are those of :func:`swingdrive.te.transmission_error`."""

    model: str = "linear"
    combine: str = "loaded"
    tooth: int = 0
    step_deg: float = D.DEFAULT_STEP_DEG
    wg_angle_deg: float = 0.0
    samples: int | None = None  # Monte-Carlo assemblies (None: the library default)
    seed: int | None = None
    paper_errors_if_empty: bool = True  # no [errors] -> the paper's study conditions (False: an ideal drive)
    study: object | None = None  # a ToleranceResult already computed (the web page's study): reported as it is, no rerun


# --- small HTML helpers -----------------------------------------------------------------------------

def esc(x) -> str:
    return html.escape(str(x), quote=True)


def fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return "inf" if math.isinf(v) else ("nan" if math.isnan(v) else f"{v:.6g}")
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


def table(rows, headers=None, cls="") -> str:
    out = [f'<table class="{esc(cls)}">']
    if headers:
        out.append("<thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in headers) + "</tr></thead>")
    out.append("<tbody>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{esc(fmt(c))}</td>" for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def figure_html(fig, caption: str) -> str:
    return f'<figure><img alt="{esc(caption)}" src="{F.png_data_uri(fig)}"><figcaption>{esc(caption)}</figcaption></figure>'


def note_html(text: str) -> str:
    return f'<p class="note">{esc(text)}</p>'


def _lines_of(rows, headers) -> list[str]:
    rows = [[fmt(c) for c in r] for r in rows]
    allrows = [list(headers)] + rows
    widths = [max(len(str(r[i])) for r in allrows) for i in range(len(headers))]
    return ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in allrows]


# --- sections -------------------------------------------------------------------------------------

SUMMARY_UNITS = {
    "distribution_radius": "mm", "rod_length": "mm", "base_radius": "mm", "roller_radius": "mm",
    "swing_coefficient": "rad",
}


def section_design(cfg) -> Section:
    from swingdrive.kinematics import design_summary

    s = design_summary(cfg.design)
    warnings = list(s.get("warnings", []))
    rows = [[k, v, SUMMARY_UNITS.get(k, "mm" if k.endswith("_mm") else "deg" if k.endswith("_deg") else
                                      "rad" if k.endswith("_rad") else "")]
            for k, v in s.items() if k != "warnings"]
    checks = [
        ["ring profile undercut", "yes" if s["ring_undercut"] else "no", f"margin {s['ring_undercut_margin_mm']:.4g} mm"],
        ["wave generator profile undercut", "yes" if s["wg_undercut"] else "no", f"margin {s['wg_undercut_margin_mm']:.4g} mm"],
        ["swing coefficient below the undercut limit", "yes" if s["swing_coefficient_margin_rad"] > 0 else "no",
         f"limit {fmt(s['undercut_limit_swing_coefficient_rad'])} rad"],
        ["best ring transmission angle", f"{s['ring_max_transmission_angle_deg']:.3g} deg", "90 deg - min ring pressure angle"],
    ]
    body = "<h3>Checks</h3>" + table(checks, ["check", "result", "detail"], "checks")
    if warnings:
        body += "".join(f'<p class="warning">warning: {esc(w)}</p>' for w in warnings)
    else:
        body += '<p class="ok">No warnings: both profiles are free of undercut.</p>'
    body += "<h3>Dimensions and derived quantities</h3>" + table(rows, ["quantity", "value", "unit"])
    src = str(cfg.path) if cfg.path else "built-in paper drive (Wei 2020, sect. 5)"
    body = f"<p>Configuration: <code>{esc(src)}</code></p>" + body
    lines = [f"config: {src}"] + _lines_of(checks, ["check", "result", "detail"]) + [""] + \
        [f"warning: {w}" for w in warnings] + _lines_of(rows, ["quantity", "value", "unit"])
    return Section("design", "Design summary and checks", body, lines=lines)


def section_drawing(cfg, opts: ReportOptions) -> Section:
    sec = Section("drawing", "Drawing of the drive")
    fig = F.drive_figure(cfg.design, math.radians(opts.wg_angle_deg))
    cap = f"The assembled drive at WG angle {opts.wg_angle_deg:g} deg (rollers in lift drive the ring)."
    sec.body = figure_html(fig, cap)
    sec.figures.append((cap, fig))
    return sec


def section_profiles(cfg) -> Section:
    sec = Section("profiles", "Profiles of the wave generator and the ring")
    fig = F.profiles_figure(cfg.design)
    cap = "Pitch curves and actual profiles in the body frames of the members."
    sec.body = figure_html(fig, cap)
    sec.figures.append((cap, fig))
    return sec


def section_te(cfg, errors, from_file: bool, opts: ReportOptions) -> Section:
    sec = Section("te", "Transmission error")
    design = cfg.design
    kw = dict(combine=opts.combine, tooth=opts.tooth, step_deg=opts.step_deg)
    origin = "errors of the config's [errors] table" if from_file else \
        "no [errors] in the config: the paper's study conditions (every error 0.006 mm, phase 60 deg, Wei 2020 sect. 5)"
    groups = D.te_by_group(design, errors, model=opts.model, **kw)
    if not groups:
        sec.body = note_html("Every error of [errors] is zero: the transmission error is identically zero.")
        sec.lines = ["all errors zero: TE = 0"]
        return sec
    models = D.te_models(design, errors, **kw)
    what = f"combine = {opts.combine}" + (f", tooth {opts.tooth}" if opts.combine == "single" else "")
    fig1 = F.te_groups_figure(groups, f"TE per error and combined, model {opts.model}, {what}")
    fig2 = F.te_models_figure(models, f"Combined TE under the three models, {what}")
    rows = [[r["name"], r["max_abs_arcsec"], r["peak_to_peak_arcsec"], r["valid_fraction"]] for r in D.te_table(groups)]
    mrows = [[r["name"], r["max_abs_arcsec"], r["peak_to_peak_arcsec"], r["valid_fraction"]] for r in D.te_table(models)]
    heads = ["error", "max |TE| [arcsec]", "peak-to-peak [arcsec]", "valid fraction"]
    sec.body = (
        f"<p>Source of the errors: {esc(origin)}. TE is positive when the output leads; points where the "
        f"model is not valid (dwell points) are gaps. One ring revolution, WG step {opts.step_deg:g} deg.</p>"
        + table(rows, heads) + figure_html(fig1, "TE of each error alone and of all together.")
        + "<h3>Model comparison</h3>" + table(mrows, ["model"] + heads[1:])
        + figure_html(fig2, "Combined TE: paper (eqs 25-27 as printed), linear (signed first order), exact (Newton).")
    )
    sec.figures += [("TE per error", fig1), ("TE per model", fig2)]
    sec.lines = [f"errors: {origin}", f"model {opts.model}, {what}"] + _lines_of(rows, heads) + [""] + _lines_of(mrows, ["model"] + heads[1:])
    return sec


def _omitted(id_, title, note) -> Section:
    return Section(id_, title, note_html(note), lines=[note], note=note)


def collect_sections(cfg, recording=None, opts: ReportOptions | None = None) -> list[Section]:
    """Every section of the report, in order; omitted sections carry a :attr:`Section.note`."""
    opts = opts or ReportOptions()
    errors, from_file = D.config_errors(cfg, fallback=opts.paper_errors_if_empty)
    sections = [section_design(cfg), section_drawing(cfg, opts), section_profiles(cfg), section_te(cfg, errors, from_file, opts)]
    if cfg.tolerances:
        sections += OPT.tolerance_sections(cfg, opts)
    else:
        sections.append(_omitted("tolerance", "Tolerance study", "No [tolerances] table in the config: tolerance study and sensitivity omitted."))
    if recording is not None:
        sections.append(OPT.rig_section(cfg, errors, recording, opts))
    return sections


# --- output -----------------------------------------------------------------------------------------

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1000px;padding:1em 2em;color:#222;line-height:1.4}
h1{border-bottom:2px solid #1f77b4;padding-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:left}
th{background:#f0f4f8}tbody tr:nth-child(even){background:#fafafa}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:.85em;color:#555}
.note{background:#fff8e1;border-left:4px solid #f0b400;padding:.4em .8em}
.warning{background:#fdecea;border-left:4px solid #d62728;padding:.4em .8em}
.ok{color:#2a7a2a}nav ul{columns:2}code{background:#f4f4f4;padding:0 .2em}
"""


def render_html(sections: list[Section], title: str) -> str:
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    toc = "".join(f'<li><a href="#{esc(s.id)}">{esc(s.title)}</a>{" (omitted)" if s.note else ""}</li>' for s in sections)
    body = "".join(f'<section id="{esc(s.id)}"><h2>{esc(s.title)}</h2>{s.body}</section>' for s in sections)
    return (
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
        f"<h1>{esc(title)}</h1><p>swingdrive {esc(__version__)}, {esc(now)}. Model: Wei, Jin, Yi 2020, "
        "<i>Research on the transmission error of swing-rod movable teeth transmission system</i>.</p>"
        f"<nav><ul>{toc}</ul></nav>{body}</body></html>\n"
    )


def write_pdf(sections: list[Section], path: Path, title: str) -> int:
    """Text pages of the tables and one page per figure; returns the number of pages."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    pages = 0
    lines = []
    for s in sections:
        lines += ["", f"== {s.title} =="] + [str(x) for x in s.lines]
    per_page = 55  # monospace lines that fit an A4 text page at 8 pt
    with PdfPages(path) as pdf:
        for k in range(0, max(len(lines), 1), per_page):
            fig = F.text_page(title if k == 0 else f"{title} (cont.)", lines[k:k + per_page])
            pdf.savefig(fig)
            plt.close(fig)
            pages += 1
        for s in sections:
            for caption, fig in s.figures:
                fig.suptitle(f"{s.title}: {caption}", fontsize=9, y=1.0)
                pdf.savefig(fig, bbox_inches="tight")
                pages += 1
        info = pdf.infodict()
        info["Title"] = title
        info["Creator"] = f"swingdrive {__version__}"
    return pages


def build_report(config=None, out="report.html", recording=None, pdf: bool = False, *,
                 options: ReportOptions | None = None, title: str | None = None) -> dict:
    """Write the HTML report of a drive (and a PDF next to it with ``pdf=True``).

    Parameters
    ----------
    config : Config, str, Path or None
        The drive (``None``: the paper's drive).
    out : str or Path
        HTML file to write; the PDF gets the same name with ``.pdf``.
    recording : str or Path, optional
        A rig recording (CSV, CSV.gz or Parquet, see :mod:`swingdrive.rig.io`) to compare with.
    pdf : bool
        Also write the PDF.
    options : ReportOptions, optional

    Returns
    -------
    dict
        ``html`` (path), ``pdf`` (path or None), ``pdf_pages``, ``sections`` (ids) and ``omitted``
        (notes of the sections that could not be produced).

    Raises
    ------
    ConfigError
        The output folder does not exist or the file cannot be written.
    """
    import matplotlib.pyplot as plt

    cfg = D.as_config(config)
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"--out={str(out)!r}: is a directory, expected an .html file path")
    if not out.parent.exists():
        raise ConfigError(f"--out={str(out)!r}: the folder {str(out.parent)!r} does not exist")
    if recording is not None and not Path(recording).is_file():
        raise ConfigError(f"--recording={str(recording)!r}: no such file")
    title = title or f"swingdrive report: {cfg.path.name if cfg.path else 'paper drive'}"
    sections = collect_sections(cfg, recording, options)
    try:
        out.write_text(render_html(sections, title), encoding="utf-8")
        pdf_path, pages = None, 0
        if pdf:
            pdf_path = out.with_suffix(".pdf")
            pages = write_pdf(sections, pdf_path, title)
    except OSError as exc:
        raise ConfigError(f"--out={str(out)!r}: cannot write the file ({exc.strerror or exc})") from None
    finally:
        for s in sections:
            for _, fig in s.figures:
                plt.close(fig)
    return {
        "html": str(out),
        "pdf": None if pdf_path is None else str(pdf_path),
        "pdf_pages": pages,
        "sections": [s.id for s in sections],
        "omitted": [s.note for s in sections if s.note],
    }
