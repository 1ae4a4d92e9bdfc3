"""The report as an A4 PDF document, laid out by ReportLab (platypus).

Layout: A4 portrait, 18 mm margins. The first page opens with the title block (project, part,
revision, author, date, software); every page has a running header (project, part, revision) and a
footer (author, date, "page n of N"). Each section starts with a numbered heading kept with what
follows; each table keeps its title, repeats its header row when it breaks across pages and
colours its pass / warn / fail column; each figure is kept together with its caption below it (a
caption is never drawn on the figure). The text face is DejaVu Sans, which matplotlib ships, so
that the Greek symbols and units (β0, ρK, η, ″, ≤) print as they do in the HTML.
"""

from __future__ import annotations

import io
from pathlib import Path
from xml.sax.saxutils import escape

from swingdrive import __version__

PAGE_MARGIN_MM = 18.0
STATUS_COLOURS = {"PASS": "#d9f2dd", "WARN": "#fff1c2", "FAIL": "#f9d2d0"}
_FONTS_DONE = False


def _fonts() -> tuple[str, str, str]:
    """Register DejaVu Sans (regular, bold) and DejaVu Sans Mono from matplotlib's font folder."""
    global _FONTS_DONE
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    if not _FONTS_DONE:
        import matplotlib

        folder = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
        pdfmetrics.registerFont(TTFont("DejaVuSans", str(folder / "DejaVuSans.ttf")))
        pdfmetrics.registerFont(TTFont("DejaVuSans-Bold", str(folder / "DejaVuSans-Bold.ttf")))
        pdfmetrics.registerFont(TTFont("DejaVuSansMono", str(folder / "DejaVuSansMono.ttf")))
        pdfmetrics.registerFontFamily("DejaVuSans", normal="DejaVuSans", bold="DejaVuSans-Bold",
                                      italic="DejaVuSans", boldItalic="DejaVuSans-Bold")
        _FONTS_DONE = True
    return "DejaVuSans", "DejaVuSans-Bold", "DejaVuSansMono"


def _styles():
    from reportlab.lib import colors
    from reportlab.lib.styles import ParagraphStyle

    font, bold, mono = _fonts()
    base = ParagraphStyle("body", fontName=font, fontSize=8.8, leading=11.6, spaceAfter=5)
    return {
        "body": base,
        "note": ParagraphStyle("note", parent=base, backColor=colors.HexColor("#fff8e1"), borderPadding=4,
                               leftIndent=4, rightIndent=4, spaceBefore=3, spaceAfter=8),
        "warning": ParagraphStyle("warning", parent=base, backColor=colors.HexColor("#fdecea"), borderPadding=4,
                                  leftIndent=4, rightIndent=4, spaceBefore=3, spaceAfter=8),
        "h1": ParagraphStyle("h1", parent=base, fontName=bold, fontSize=13, leading=16, spaceBefore=10, spaceAfter=6,
                             textColor=colors.HexColor("#1f4e79")),
        "h3": ParagraphStyle("h3", parent=base, fontName=bold, fontSize=8.8, leading=11, spaceBefore=6, spaceAfter=3),
        "cell": ParagraphStyle("cell", parent=base, fontSize=7.6, leading=9.4, spaceAfter=0),
        "cellnum": ParagraphStyle("cellnum", parent=base, fontSize=7.6, leading=9.4, spaceAfter=0, alignment=2),
        "cellhead": ParagraphStyle("cellhead", parent=base, fontName=bold, fontSize=7.6, leading=9.4, spaceAfter=0),
        "mono": ParagraphStyle("mono", parent=base, fontName=mono, fontSize=6.8, leading=8.4, spaceAfter=0),
        "caption": ParagraphStyle("caption", parent=base, fontSize=7.8, leading=9.8, textColor=colors.HexColor("#444444"),
                                  spaceBefore=2, spaceAfter=10),
        "title": ParagraphStyle("title", parent=base, fontName=bold, fontSize=17, leading=21, textColor=colors.HexColor("#1f4e79")),
        "subtitle": ParagraphStyle("subtitle", parent=base, fontSize=10, leading=13, textColor=colors.HexColor("#444444")),
    }


def _p(text, style):
    from reportlab.platypus import Paragraph

    return Paragraph(escape(str(text)), style)


def _is_num(text: str) -> bool:
    head = str(text).split(" ")[0].rstrip("″°%")
    try:
        float(head)
    except ValueError:
        return False
    return True


def _table(block, st, width):
    from reportlab.lib import colors
    from reportlab.platypus import KeepTogether, Table, TableStyle

    n = len(block.headers)
    rel = block.widths or [1] * n
    widths = [width * w / sum(rel) for w in rel]
    cell = st["mono"] if block.mono else st["cell"]
    data = [[_p(h, st["cellhead"]) for h in block.headers]]
    for row in block.rows:
        data.append([_p(c, st["cellnum"] if (not block.mono and _is_num(c) and k != block.status_col) else cell)
                     for k, c in enumerate(row)])
    t = Table(data, colWidths=widths, repeatRows=1, hAlign="LEFT")
    style = [("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#c9d1d9")),
             ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eef2f6")),
             ("VALIGN", (0, 0), (-1, -1), "TOP"),
             ("TOPPADDING", (0, 0), (-1, -1), 1.6), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.8),
             ("LEFTPADDING", (0, 0), (-1, -1), 3), ("RIGHTPADDING", (0, 0), (-1, -1), 3)]
    if block.status_col is not None:
        for r, row in enumerate(block.rows, start=1):
            colour = STATUS_COLOURS.get(row[block.status_col])
            if colour:
                style.append(("BACKGROUND", (block.status_col, r), (block.status_col, r), colors.HexColor(colour)))
    t.setStyle(TableStyle(style))
    title = _p(block.title, st["h3"])
    if len(block.rows) <= 25:  # short tables stay whole with their title
        return [KeepTogether([title, t]), _spacer(6)]
    # a long table breaks across pages with its header row repeated; its title starts where a few rows fit
    from reportlab.platypus import CondPageBreak

    return [CondPageBreak(45 * 72 / 25.4), title, t, _spacer(6)]


def _spacer(h):
    from reportlab.platypus import Spacer

    return Spacer(1, h)


def _figure(block, st, width, max_height):
    from reportlab.platypus import Image, KeepTogether

    img = Image(io.BytesIO(block.png))
    scale = min(width / img.imageWidth, max_height / img.imageHeight)
    img.drawWidth, img.drawHeight = img.imageWidth * scale, img.imageHeight * scale
    img.hAlign = "CENTER"
    return [KeepTogether([img, _p(f"Figure {block.number}. {block.caption}", st["caption"])])]


def _title_block(meta, title, st, width):
    from reportlab.lib import colors
    from reportlab.platypus import Table, TableStyle

    left = [_p(title, st["title"]), _spacer(4), _p(meta.part or "swing-rod movable teeth drive", st["subtitle"])]
    fields = [("Project", meta.project), ("Part", meta.part or "-"), ("Revision", meta.revision), ("Author", meta.author or "-"),
              ("Date", meta.date), ("Software", f"swingdrive {__version__}")]
    right = Table([[_p(k, st["cell"]), _p(v, st["cellhead"])] for k, v in fields], colWidths=[0.11 * width, 0.27 * width])
    right.setStyle(TableStyle([("LINEBELOW", (0, 0), (-1, -2), 0.4, colors.HexColor("#c9d1d9")),
                               ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5)]))
    t = Table([[left, right]], colWidths=[0.6 * width, 0.4 * width])
    t.setStyle(TableStyle([("BOX", (0, 0), (-1, -1), 1.2, colors.black), ("LINEAFTER", (0, 0), (0, 0), 0.8, colors.black),
                           ("VALIGN", (0, 0), (-1, -1), "MIDDLE"), ("LEFTPADDING", (0, 0), (0, 0), 8)]))
    return [t, _spacer(12)]


def write_pdf(sections, path, title: str, meta) -> int:
    """Lay the report out as an A4 PDF at ``path``; returns the number of pages."""
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.units import mm
    from reportlab.platypus import BaseDocTemplate, CondPageBreak, Frame, PageTemplate
    from reportlab.platypus.flowables import KeepTogether

    st = _styles()
    font = st["body"].fontName
    margin = PAGE_MARGIN_MM * mm
    page_w, page_h = A4
    width = page_w - 2 * margin
    frame_h = page_h - 2 * margin - 10 * mm
    header_left = " · ".join(x for x in (meta.project, meta.part) if x)
    pages = {"n": 0}

    class Doc(BaseDocTemplate):
        def afterFlowable(self, flowable):  # PDF outline: one bookmark per section heading
            key = getattr(flowable, "_bookmark", None)
            if key:
                self.canv.bookmarkPage(key)
                self.canv.addOutlineEntry(flowable.getPlainText(), key, level=0)

    def decorate(canvas, doc, first: bool):
        canvas.saveState()
        canvas.setFont(font, 7.5)
        canvas.setFillGray(0.35)
        if not first:
            canvas.drawString(margin, page_h - margin + 3 * mm, header_left)
            canvas.drawRightString(page_w - margin, page_h - margin + 3 * mm, f"{title} · revision {meta.revision}")
            canvas.setStrokeGray(0.6)
            canvas.line(margin, page_h - margin + 1.8 * mm, page_w - margin, page_h - margin + 1.8 * mm)
        canvas.line(margin, margin - 4 * mm, page_w - margin, margin - 4 * mm)
        canvas.drawString(margin, margin - 8 * mm, f"{meta.author + ' · ' if meta.author else ''}{meta.date} · swingdrive {__version__}")
        canvas.drawRightString(page_w - margin, margin - 8 * mm, f"page {doc.page} of {doc._total_pages or '?'}")
        canvas.restoreState()

    def build(target, total):
        doc = Doc(target, pagesize=A4, leftMargin=margin, rightMargin=margin, topMargin=margin,
                  bottomMargin=margin, title=f"{title}: {meta.part}" if meta.part else title,
                  author=meta.author, subject=meta.project, creator=f"swingdrive {__version__}")
        doc._total_pages = total
        frame = Frame(margin, margin, width, page_h - 2 * margin, id="body", leftPadding=0, rightPadding=0,
                      topPadding=0, bottomPadding=0)
        doc.addPageTemplates([PageTemplate("first", [frame], onPage=lambda c, d: decorate(c, d, True)),
                              PageTemplate("rest", [frame], onPage=lambda c, d: decorate(c, d, False))])
        from reportlab.platypus import NextPageTemplate

        story = _title_block(meta, title, st, width) + [NextPageTemplate("rest")]
        for k, s in enumerate(sections, start=1):
            head = _p(f"{k}. {s.title}", st["h1"])
            head._bookmark = f"s{k}"
            if s.appendix:
                from reportlab.platypus import PageBreak

                story.append(PageBreak())
            story.append(CondPageBreak(60 * mm))  # a heading never sits alone at the foot of a page
            flow = []
            for b in s.blocks:
                kind = type(b).__name__
                if kind == "Para":
                    flow.append(_p(b.text, st.get(b.kind, st["body"])))
                elif kind == "Table":
                    flow += _table(b, st, width)
                elif kind == "Figure":
                    flow += _figure(b, st, width, frame_h * 0.62)
            if flow:
                story.append(KeepTogether([head, flow[0]]))
                story += flow[1:]
            else:
                story.append(head)
        doc.build(story)
        return doc.page

    # two passes: the first counts the pages for "page n of N"
    total = build(io.BytesIO(), None)
    pages["n"] = build(str(path), total)
    return pages["n"]
