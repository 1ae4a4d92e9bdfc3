"""The report of a drive: one self-contained HTML file and an A4 PDF laid out as a document.

What a supplier sends a customer: a title block (project, part, revision, author, date), a results
summary first (each requirement, its limit, the value found, pass / warn / fail), then the design
and its checks, drawings of the drive and its profiles, the transmission error of each component
error and of all together under the three models, the paper's figures recomputed with the paper's
stated values drawn on them, the loaded drive when the library has it, the tolerance study and the
sensitivity indices when the config has ``[tolerances]``, the comparison with a rig recording when
one is given, and an appendix of the raw quantities (the library's own keys, full precision).

The content is built once as a list of :class:`Section` objects made of plain blocks
(:class:`Para`, :class:`Table`, :class:`Figure`; the content model is :mod:`swingdrive.report.blocks`,
which the ``sections_*`` modules import too). The HTML is rendered from a Jinja2 template
(``templates/report.html.j2``, every figure a PNG ``data:`` URI, the style sheet inline, so the file
opens anywhere offline); the PDF is laid out by ReportLab (:mod:`swingdrive.report.pdf`): A4 pages,
headers, footers and page numbers, each figure kept with its caption and each table with its title.

Numbers in the body have four significant figures (:func:`swingdrive.report.names.num`), TE is in
arc-seconds and values below the model's resolution are shown as 0 (stated once, in the TE
section; :mod:`swingdrive.resolution`). Nothing here computes the model: sections call the library.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swingdrive import __version__
from swingdrive.constants import ARCSEC_PER_DEG
from swingdrive.exceptions import ConfigError
from swingdrive.report import data as D
from swingdrive.report import figures as F
from swingdrive.report import sections_opt as OPT
from swingdrive.report.blocks import (
    STATUS_WORDS,
    Figure,
    Para,
    Requirement,
    Section,
    Table,
    check_value,
    figure,
    omitted,
    pretty,
)
from swingdrive.report.meta import ReportMeta, report_meta_from_table
from swingdrive.report.names import (
    COMBINE_NAMES,
    DERIVED_KEYS,
    DIMENSION_KEYS,
    GROUP_NAMES,
    MODEL_NAMES,
    design_row,
    num,
)
from swingdrive.resolution import te_arcsec, te_note


@dataclass
class ReportOptions:
    """Choices of a report. ``model``/``combine`` are those of :func:`swingdrive.te.transmission_error`.

    ``meta`` is the title block and the requirements (:class:`~swingdrive.report.meta.ReportMeta`);
    ``None`` takes the config's ``[report]`` table.
    """

    model: str = "linear"
    combine: str = "loaded"
    tooth: int = 0
    step_deg: float = D.DEFAULT_STEP_DEG
    wg_angle_deg: float = 0.0
    samples: int | None = None  # Monte-Carlo assemblies (None: the library default)
    seed: int | None = None
    paper_errors_if_empty: bool = True  # no [errors] -> the paper's study conditions (False: an ideal drive)
    paper_section: bool = True  # the paper's figures recomputed with its stated values
    meta: ReportMeta | None = None
    study: object | None = None  # a ToleranceResult already computed (the web page's study): reported as it is, no rerun
    front: str | Path | None = None  # a `swingdrive optimize --out` folder: the "Design exploration" section


# --- sections -------------------------------------------------------------------------------------


def section_design(cfg, req: list) -> Section:
    """The design section: dimensions and derived quantities (lengths [mm], angles [deg]) and the design checks.

    Parameters
    ----------
    cfg : Config
        The configuration; its ``design`` is summarised and checked (:func:`swingdrive.checks.design_checks`).
    req : list of Requirement
        The results summary; one row per design check is appended (limit, value, status).

    Returns
    -------
    Section
        ``"design"``: the configuration's source, the dimension and derived-quantity tables, the
        table of checks and the design's warnings.
    """
    from swingdrive.checks import design_checks
    from swingdrive.kinematics import design_summary

    s = design_summary(cfg.design)
    checks = design_checks(cfg.design)
    for c in checks:
        req.append(Requirement(f"Design: {c.name}", pretty(c.limit), check_value(c), c.status))
    src = str(cfg.path) if cfg.path else "built-in paper drive (Wei 2020, sect. 5)"
    blocks = [Para(f"Configuration: {src}. Lengths in mm, angles in degrees unless stated.")]
    blocks.append(Table("Dimensions", ["quantity", "symbol", "value"], [design_row(k, s[k]) for k in DIMENSION_KEYS],
                        widths=[5, 2, 2]))
    blocks.append(Table("Derived quantities", ["quantity", "symbol", "value"], [design_row(k, s[k]) for k in DERIVED_KEYS],
                        widths=[5, 2, 2]))
    rows = [[c.name, pretty(c.limit), check_value(c), STATUS_WORDS[c.status], pretty(c.message)] for c in checks]
    blocks.append(Table("Design checks (docs/design_checks.md states and justifies each limit)",
                        ["check", "limit", "value", "status", "finding"], rows, status_col=3, widths=[3, 3.2, 1.4, 1, 4.4]))
    for w in s.get("warnings", []):
        blocks.append(Para(f"Warning: {w}", "warning"))
    return Section("design", "Design and design checks", blocks)


def section_geometry(cfg, opts: ReportOptions) -> Section:
    """The drawings: the assembled drive at ``opts.wg_angle_deg`` [deg] and the WG and ring profiles.

    Parameters
    ----------
    cfg : Config
        The configuration whose ``design`` is drawn.
    opts : ReportOptions
        ``wg_angle_deg`` [deg] is the WG angle of the drawing of the assembled drive.

    Returns
    -------
    Section
        ``"drawing"`` with the two figures and their captions.
    """
    fig1 = F.drive_figure(cfg.design, math.radians(opts.wg_angle_deg))
    d = cfg.design
    cap1 = (f"The assembled drive at WG angle {opts.wg_angle_deg:g}° (Zk = {d.ring_teeth}, Zh = {d.waves}, "
            f"Zb = {d.movable_teeth}, i = {num(d.ratio)}, A = {num(d.swing_coefficient)} rad, {d.motion_law} law). "
            f"Rollers in lift drive the ring.")
    fig2 = F.profiles_figure(d)
    cap2 = "Pitch curves (roller centre, dashed) and actual profiles (solid) of the wave generator and the ring, in their body frames."
    return Section("drawing", "Drawings of the drive and its profiles", [figure(fig1, cap1), figure(fig2, cap2)])


def _te_rows(results: dict, names: dict) -> list:
    rows = []
    for name, res in results.items():
        v = res.te[res.valid]
        mean = float(np.degrees(v.mean()) * ARCSEC_PER_DEG) if v.size else float("nan")
        rows.append([names.get(name, name), te_arcsec(mean), te_arcsec(np.degrees(res.peak_to_peak()) * ARCSEC_PER_DEG),
                     te_arcsec(np.degrees(res.max_abs()) * ARCSEC_PER_DEG), f"{100 * float(np.mean(res.valid)):.1f} %"])
    return rows


TE_HEADS = ["mean offset [arcsec]", "peak-to-peak [arcsec]", "max |TE| [arcsec]", "valid share"]


def section_te(cfg, errors, from_file: bool, opts: ReportOptions, req: list, meta: ReportMeta) -> tuple[Section, dict]:
    """The TE section: TE [arcsec] of each error group alone and all together, and under the three models.

    Parameters
    ----------
    cfg : Config
        The configuration whose ``design`` is computed.
    errors : ErrorSet
        The component errors [mm, rad] (:func:`swingdrive.report.data.config_errors`).
    from_file : bool
        True when ``errors`` come from the config's ``[errors]``, False for the paper's study
        conditions (stated in the section).
    opts : ReportOptions
        ``model``, ``combine``, ``tooth`` and ``step_deg`` [deg] of the computation.
    req : list of Requirement
        The results summary; the combined TE peak-to-peak [arcsec] is appended, against
        ``meta.te_peak_to_peak_limit_arcsec`` when given (else as information).
    meta : ReportMeta
        The report's requirements.

    Returns
    -------
    (Section, dict)
        The section ``"te"`` and ``{"groups": {group: TEResult}, "models": {model: TEResult}}`` for the
        appendix; the dict is empty (and no requirement appended) when every error is zero.
    """
    design = cfg.design
    kw = dict(combine=opts.combine, tooth=opts.tooth, step_deg=opts.step_deg)
    origin = ("the errors of the config's [errors] table" if from_file else
              "no [errors] in the config: the paper's study conditions (every error 0.006 mm, phase 60°, Wei 2020 sect. 5)")
    groups = D.te_by_group(design, errors, model=opts.model, **kw)
    sec = Section("te", "Transmission error")
    if not groups:
        sec.blocks = [Para("Every error of [errors] is zero: the transmission error is identically zero.")]
        return sec, {}
    models = D.te_models(design, errors, **kw)
    what = COMBINE_NAMES.get(opts.combine, opts.combine) + (f", tooth {opts.tooth}" if opts.combine == "single" else "")
    rows = _te_rows(groups, GROUP_NAMES)
    mrows = _te_rows(models, MODEL_NAMES)
    sec.blocks = [
        Para(f"Source of the errors: {origin}. TE = η − φ/i is positive when the output leads. Points where the "
             f"model is not valid (dwell points) are left out and drawn as gaps. One ring revolution, WG step "
             f"{opts.step_deg:g}°. The mean offset is reported apart from the peak-to-peak: an error that shifts the "
             f"output without ripple has a large mean and a small peak-to-peak. {te_note()}"),
        Table(f"TE of each error alone and of all together: model {MODEL_NAMES.get(opts.model, opts.model)}, {what}",
              ["error"] + TE_HEADS, rows, widths=[4, 2, 2, 2, 1.4]),
        figure(F.te_groups_figure(groups), f"TE of each error alone and of all together against the ring angle, "
                                            f"model {opts.model}, {what}. Each panel is scaled to its own curve."),
        Table(f"All errors together under the three models, {what}", ["model"] + TE_HEADS, mrows, widths=[4, 2, 2, 2, 1.4]),
        figure(F.te_models_figure(models), "All errors together: paper (eqs 25-27 as printed), linear (signed first "
                                            "order) and exact (contact solved by Newton). The axis spans the curves, not 0."),
    ]
    comb = groups["combined"]
    p2p = float(te_arcsec(np.degrees(comb.peak_to_peak()) * ARCSEC_PER_DEG))
    if meta.te_peak_to_peak_limit_arcsec is not None:
        lim = meta.te_peak_to_peak_limit_arcsec
        req.append(Requirement(f"TE peak-to-peak, all errors ({opts.model}, {opts.combine})", f"≤ {lim:g} arcsec",
                               f"{num(p2p)} arcsec", "pass" if p2p <= lim else "fail"))
    else:
        req.append(Requirement(f"TE peak-to-peak, all errors ({opts.model}, {opts.combine})", "no limit given ([report])",
                               f"{num(p2p)} arcsec", "info"))
    return sec, {"groups": groups, "models": models}


PAPER_STATED = {  # what Wei 2020, sect. 5 states about each panel of Wei 2020, Fig. 6a-g (MODEL.md sect. 8)
    "wg_profile": {},
    "wg_eccentricity": {"max_arcsec": 0.018 * ARCSEC_PER_DEG},
    "rod_eccentricity": {},
    "rod_length": {"max_arcsec": 0.037 * ARCSEC_PER_DEG},
    "ring_eccentricity": {},
    "ring_profile": {"peaks": 12},
    "combined": {"half_wg_rev": True},
}


def _g(x) -> str:
    """A ratio that is a whole number in the paper's statements (6, 12) prints as one; otherwise four figures."""
    return "-" if x is None else (str(int(x)) if float(x).is_integer() else num(x))


def section_paper(opts: ReportOptions) -> Section:
    """Wei 2020, Fig. 6a-g recomputed on the paper's drive, TE in arcsec, the paper's stated values drawn."""
    from swingdrive.design import PAPER_DESIGN
    from swingdrive.te.study import GROUP_LABELS, PAPER_CLAIMS, paper_study

    models = ("paper", "linear", "exact")
    st = paper_study(PAPER_DESIGN, models=models, combine="single", step_deg=opts.step_deg)
    by = {r["error"]: r for r in st.rows}
    sec = Section("paper", "Comparison with the paper (Wei 2020, sect. 5)")
    sec.blocks.append(Para(
        "The paper's drive (not necessarily the drive of this report) under the paper's conditions: each error type alone "
        "at 0.006 mm and phase 60°, then all together, one tooth followed over a ring revolution, as the paper draws its "
        "Fig. 6a-g. The paper states its values in degrees; they are drawn here in arc-seconds (1° = 3600″)."))
    rows = []
    for g in ("rod_length", "wg_eccentricity"):
        stated = PAPER_CLAIMS[f"max_{g}_deg"] * ARCSEC_PER_DEG
        rows.append([f"max |TE|, {GROUP_NAMES[g].lower()}", f"{num(stated)}″",
                     f"{num(by[g]['paper_max_abs_deg'] * ARCSEC_PER_DEG)}″", f"{num(by[g]['exact_max_abs_deg'] * ARCSEC_PER_DEG)}″"])
    rank = st.ranking
    rows.append(["largest influence", GROUP_NAMES[PAPER_CLAIMS["most_influential"]],
                 GROUP_NAMES[rank["paper"]["by_max_abs"][0]], GROUP_NAMES[rank["exact"]["by_max_abs"][0]]])
    rows.append(["eccentric errors, largest to least", ", ".join(GROUP_NAMES[g] for g in PAPER_CLAIMS["eccentric_ranking"]),
                 ", ".join(GROUP_NAMES[g] for g in rank["paper"]["eccentric"]),
                 ", ".join(GROUP_NAMES[g] for g in rank["exact"]["eccentric"])])
    fp, fe = st.facts["paper"], st.facts["exact"]
    rows.append(["period ratio, WG against ring eccentricity", str(PAPER_CLAIMS["period_ratio_wg_vs_ring_eccentric"]),
                 _g(fp["period_ratio_wg_vs_ring_eccentric"]), _g(fe["period_ratio_wg_vs_ring_eccentric"])])
    rows.append(["ring profile error: peaks per ring revolution", str(PAPER_CLAIMS["ring_profile_peaks_per_ring_rev"]),
                 str(fp["ring_profile_local_maxima_per_ring_rev"]), str(fe["ring_profile_local_maxima_per_ring_rev"])])
    rows.append(["all errors: repeats per ring revolution", str(PAPER_CLAIMS["combined_repeats_per_ring_rev"]),
                 str(fp["combined_repeats_per_ring_rev"]), str(fe["combined_repeats_per_ring_rev"])])
    sec.blocks.append(Table("What Wei 2020 states and what the models give (paper's drive, one tooth)",
                            ["quantity", "Wei 2020 states", "paper model", "exact model"], rows, widths=[4, 3, 2.5, 2.5]))
    for k, g in enumerate(GROUP_LABELS):
        fig = F.paper_figure(st.curves, g, models, PAPER_STATED.get(g, {}), PAPER_DESIGN.ratio)
        stated = PAPER_STATED.get(g, {})
        what = ("; the dash-dot lines are the paper's stated maximum" if "max_arcsec" in stated else
                "; triangles mark the local maxima against the paper's 12" if "peaks" in stated else
                "; dotted lines mark half WG revolutions" if stated.get("half_wg_rev") else "; the paper states no value for it")
        sec.blocks.append(figure(fig, f"Wei 2020 Fig. 6{'abcdefg'[k]} recomputed: {GROUP_NAMES[g].lower()}, tooth 0, "
                                       f"TE [arcsec]{what}."))
    return sec


def _raw(v) -> str:
    """Full-precision text of a raw value (numpy scalars as plain Python numbers)."""
    if isinstance(v, (list, tuple)):
        return ", ".join(_raw(x) for x in v)
    if isinstance(v, np.generic):
        v = v.item()
    return repr(v)


def section_appendix(cfg, summary_raw: dict, checks, te: dict) -> Section:
    """Raw quantities: the library's own keys and full-precision values."""
    import json

    sec = Section("appendix", "Appendix: raw quantities", appendix=True)
    sec.blocks.append(Para("The library's own names and values at full precision, for traceability and for tools that "
                           "read the report. The body of the report shows the same values rounded to four significant figures."))
    rows = [[k, _raw(v)] for k, v in summary_raw.items() if k != "warnings"]
    sec.blocks.append(Table("swingdrive.kinematics.design_summary", ["key", "value"], rows, widths=[4, 5], mono=True))
    rows = [[c.name, c.status, _raw(c.value), c.unit] for c in checks]
    sec.blocks.append(Table("swingdrive.checks.design_checks", ["name", "status", "value", "unit"], rows, widths=[5, 1.2, 3, 1], mono=True))
    if te:
        rows = []
        for kind, results in te.items():
            for name, res in results.items():
                rows.append([kind, name, repr(float(res.peak_to_peak())), repr(float(res.max_abs())), str(int(res.valid.sum())), str(res.te.size)])
        sec.blocks.append(Table("TE results [rad]", ["set", "name", "peak_to_peak", "max_abs", "valid", "points"], rows,
                                widths=[1.3, 2.2, 3, 3, 1, 1], mono=True))
    if cfg.path:
        try:
            text = Path(cfg.path).read_text(encoding="utf-8")
        except OSError:
            text = ""
        if text:
            sec.blocks.append(Table(f"Configuration file {Path(cfg.path).name}", ["line"], [[ln] for ln in text.splitlines()],
                                    widths=[1], mono=True))
    else:
        sec.blocks.append(Para("Configuration: none (the paper's drive). Design: " + json.dumps(cfg.design.to_dict())))
    return sec


def section_loaded(cfg, errors, opts: ReportOptions, req: list) -> Section | None:
    """The loaded drive (swingdrive.load) when the library has it; see :mod:`swingdrive.report.sections_opt`."""
    return OPT.loaded_section(cfg, errors, opts, req)


def summary_section(req: list, meta: ReportMeta) -> Section:
    """The results summary: the overall verdict and every requirement, performance first, then design rules.

    Parameters
    ----------
    req : list of Requirement
        The rows the other sections appended (each with its limit, value and status).
    meta : ReportMeta
        The report's title block and requirements; not read here (the limits are already in ``req``).

    Returns
    -------
    Section
        ``"summary"``: "FAIL" naming each failed requirement, else "PASS" (with the count of warnings),
        and the table of requirements.
    """
    req = sorted(req, key=lambda r: r.requirement.startswith("Design: "))  # performance first, then the design rules
    rows = [[r.requirement, r.limit, r.value, STATUS_WORDS[r.status]] for r in req]
    n_fail = sum(r.status == "fail" for r in req)
    n_warn = sum(r.status == "warn" for r in req)
    verdict = ("FAIL: " + ", ".join(r.requirement for r in req if r.status == "fail") if n_fail else
               f"PASS with {n_warn} warning{'s' if n_warn != 1 else ''}" if n_warn else "PASS: every requirement is met")
    return Section("summary", "Results summary", [
        Para(f"Overall: {verdict}.", "warning" if n_fail else "text"),
        Table("Requirements, limits and results", ["requirement", "limit", "value", "status"], rows, status_col=3,
              widths=[5, 4, 2, 1]),
    ])


def collect_sections(cfg, recording=None, opts: ReportOptions | None = None) -> list[Section]:
    """Every section of the report, in order (results summary first); omitted sections carry a :attr:`Section.note`."""
    from swingdrive.checks import design_checks
    from swingdrive.kinematics import design_summary

    opts = opts or ReportOptions()
    meta = (opts.meta or report_meta_from_table(getattr(cfg, "report", {}))).with_date()
    errors, from_file = D.config_errors(cfg, fallback=opts.paper_errors_if_empty)
    req: list[Requirement] = []
    sections = [section_design(cfg, req), section_geometry(cfg, opts)]
    te_sec, te = section_te(cfg, errors, from_file, opts, req, meta)
    sections.append(te_sec)
    if opts.paper_section:
        sections.append(section_paper(opts))
    loaded = section_loaded(cfg, errors, opts, req)
    if loaded is not None:
        sections.append(loaded)
    if cfg.tolerances:
        sections += OPT.tolerance_sections(cfg, opts, req, meta)
    else:
        sections.append(omitted("tolerance", "Tolerance study", "No [tolerances] table in the config: tolerance study and sensitivity omitted."))
    if recording is not None:
        sections.append(OPT.rig_section(cfg, errors, recording, opts, req))
    if opts.front is not None:
        from swingdrive.report.sections_explore import front_section

        sections.append(front_section(opts.front))
    sections.append(section_appendix(cfg, design_summary(cfg.design), design_checks(cfg.design), te))
    sections.insert(0, summary_section(req, meta))
    n = 0
    for s in sections:
        for b in s.blocks:
            if isinstance(b, Figure):
                n += 1
                b.number = n
    return sections


# --- output -----------------------------------------------------------------------------------------


def _env():
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("swingdrive.report", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), trim_blocks=True, lstrip_blocks=True)
    env.tests.update(para=lambda b: isinstance(b, Para), table=lambda b: isinstance(b, Table),
                     figure=lambda b: isinstance(b, Figure), numeric_text=_is_numeric_text)
    return env


def _is_numeric_text(text) -> bool:
    """A cell that is a number (optionally with a unit or %): right-aligned in the HTML tables."""
    head = str(text).split(" ")[0].replace("−", "-").rstrip("″°%")
    try:
        float(head)
    except ValueError:
        return False
    return True


def render_html(sections: list[Section], title: str, meta: ReportMeta | None = None) -> str:
    """The report as one HTML document (Jinja2 template ``report.html.j2``)."""
    meta = (meta or ReportMeta()).with_date()
    return _env().get_template("report.html.j2").render(
        title=title, meta=meta, sections=sections, version=__version__,
        generated=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
    )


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
    title : str, optional
        Document title (default: "Transmission-error report", with the part).

    Returns
    -------
    dict
        ``html`` (path), ``pdf`` (path or None), ``pdf_pages``, ``sections`` (ids), ``omitted``
        (notes of the sections that could not be produced), ``figures`` (count) and ``summary``
        (the results-summary rows).

    Raises
    ------
    ConfigError
        The output folder does not exist or the file cannot be written.
    """

    cfg = D.as_config(config)
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"out={str(out)!r}: is a directory, expected an .html file path")
    if not out.parent.exists():
        raise ConfigError(f"out={str(out)!r}: the folder {str(out.parent)!r} does not exist")
    if recording is not None and not Path(recording).is_file():
        raise ConfigError(f"recording={str(recording)!r}: no such file")
    options = options or ReportOptions()
    if options.front is not None:  # a bad folder fails before any work
        from swingdrive.report.sections_explore import read_front

        read_front(options.front)
    meta = (options.meta or report_meta_from_table(cfg.report)).with_date()
    options = ReportOptions(**{**options.__dict__, "meta": meta})
    title = title or "Transmission-error report"
    sections = collect_sections(cfg, recording, options)
    summary = next(s for s in sections if s.id == "summary").blocks[1].rows
    try:
        out.write_text(render_html(sections, title, meta), encoding="utf-8")
        pdf_path, pages = None, 0
        if pdf:
            from swingdrive.report.pdf import write_pdf

            pdf_path = out.with_suffix(".pdf")
            pages = write_pdf(sections, pdf_path, title, meta)
    except OSError as exc:
        raise ConfigError(f"out={str(out)!r}: cannot write the file ({exc.strerror or exc})") from None
    return {
        "html": str(out),
        "pdf": None if pdf_path is None else str(pdf_path),
        "pdf_pages": pages,
        "sections": [s.id for s in sections],
        "omitted": [s.note for s in sections if s.note],
        "figures": sum(len(s.figures) for s in sections),
        "summary": [dict(zip(("requirement", "limit", "value", "status"), r)) for r in summary],
    }
