"""Reports: one self-contained HTML file (and optionally a PDF) of a drive's design, TE and studies.

Presentation only: the report calls the library and lays out its results (see
:mod:`swingdrive.report.build`).
"""

from swingdrive.report.build import ReportOptions, Section, build_report, collect_sections, render_html

__all__ = ["ReportOptions", "Section", "build_report", "collect_sections", "render_html"]
