"""Documentation rules of the source (STYLE.md; issue 11, item 9), checked on the code itself.

1. Every public module-level function and class, and every public method of a public class, has a
   docstring (numpydoc; units in brackets).
2. Every reference to the paper in a docstring or comment has the one form of the project:
   "Wei 2020, eq. (N)", "Wei 2020, eqs (N)-(M)", "Wei 2020, sect. N", "Wei 2020, Fig. N" (plural
   forms "eqs (N), (M)", "sects N and M", "Figs N-M" for lists). A reference to another source is
   written the same way ("Johnson 1985, eqs 4.43-4.45"): an equation, section or figure number is
   never left without its source, and "Wei et al.", "Wei (2020)", "Wei 2020 sect. 5",
   "Eq. (26)" are rejected.

The checks parse the files (``ast``, ``tokenize``) and import nothing, so a file that does not
import cannot hide a missing docstring. Strings that the program prints (messages, plot titles)
are not docstrings and are left alone: item 9 is about the documentation, not the output.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "swingdrive"

ALLOWLIST = frozenset()  # every module is checked (the list held the files being refactored in parallel, issue 11)


def _modules():
    """(relative path, source) of every module of the package, allowlisted files left out."""
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel not in ALLOWLIST:
            yield rel, path.read_text(encoding="utf-8")


def missing_docstrings(source: str) -> list[tuple[int, str]]:
    """(line, name) of each public function, class or public-class method without a docstring."""
    out = []
    for node in ast.parse(source).body:
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) or node.name.startswith("_"):
            continue
        if ast.get_docstring(node) is None:
            out.append((node.lineno, node.name))
        if isinstance(node, ast.ClassDef):
            out += [(m.lineno, f"{node.name}.{m.name}") for m in node.body
                    if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef)) and not m.name.startswith("_")
                    and ast.get_docstring(m) is None]
    return out


def documentation_text(source: str) -> list[tuple[int, str]]:
    """(first line, text) of every docstring (module, class, function, at any depth) and comment."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.append((body[0].lineno, body[0].value.value))
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out.append((tok.start[0], tok.string))
    return out


# --- the reference forms ---------------------------------------------------------------------------
_S = r"\s+"  # a reference may break across lines of a docstring
_EQ = r"\(\d+\)"
_EQ_ITEM = rf"{_EQ}(?:-{_EQ})?"
_NUM = r"\d+(?:\.\d+)*"  # a section: 5, 3.2
_FIG = r"\d+[a-z]?(?:-[a-z0-9]+)?"  # a figure: 6, 6g, 6a-g
_PLACE_OF_WEI = (
    rf"(?:eq\.{_S}{_EQ}(?!-)"
    rf"|eqs{_S}{_EQ_ITEM}(?:,{_S}{_EQ_ITEM})*(?:,?{_S}and{_S}{_EQ_ITEM})?"
    rf"|sect\.{_S}{_NUM}(?!-)"
    rf"|sects{_S}{_NUM}(?:(?:-|,{_S}|{_S}and{_S}){_NUM})+"
    rf"|Fig\.{_S}{_FIG}"
    rf"|Figs{_S}{_FIG}(?:(?:,{_S}|{_S}and{_S}){_FIG})+"
    rf"|abstract|nomenclature)"
)
# one or more places, e.g. "Wei 2020, sect. 5, Fig. 6"
CANONICAL_WEI = re.compile(rf"Wei{_S}2020,{_S}{_PLACE_OF_WEI}(?:,{_S}{_PLACE_OF_WEI})*")
# another source, cited as "Author Year, eq./eqs/sect./Fig." (any numbering of that source)
OTHER_SOURCE = re.compile(rf"\b(?!Wei\b)[A-Z][A-Za-z-]+{_S}(?:et{_S}al\.{_S})?\d{{4}},{_S}$")
# what any reference to a place in a source looks like
PLACE = re.compile(r"\b(?:eqs?|Eqs?|equations?|Equations?|eqn|Eqn)\.?\s*\(?\d"
                   r"|\b(?:sects?|Sects?|sections?|Sections?)\.?\s*\d"
                   r"|\b(?:Figs?|figs?|Figures?|figures?)\.?\s*\d"
                   r"|§\s*\d")
# mentions of the paper that are never right
WRONG_WEI = re.compile(r"Wei\s+et\s+al|Wei\s*\(\s*2020\s*\)|Wei,\s*Jin")
# places of project documents ("MODEL.md sect. 9", "docs/load.md sect. 2") are not paper references
PROJECT_DOC = re.compile(r"\S+\.md\s*(?:,\s*)?$")


def bad_references(text: str) -> list[str]:
    """The paper references in ``text`` that are not in the project's form (empty if all are)."""
    bad = [m.group(0) for m in WRONG_WEI.finditer(text)]
    good_spans = [m.span() for m in CANONICAL_WEI.finditer(text)]
    for m in PLACE.finditer(text):
        start = m.start()
        if any(lo <= start < hi for lo, hi in good_spans):
            continue
        before = text[max(0, start - 60):start]
        if PROJECT_DOC.search(before) or OTHER_SOURCE.search(before):
            continue
        bad.append(text[max(0, start - 20):m.end() + 10].replace("\n", " "))
    return bad


def test_reference_checker_accepts_the_forms_and_rejects_the_rest():
    # the checker itself must be able to fail: each wrong form is caught, each right one passes
    for good in ("Wei 2020, eq. (14)", "Wei 2020, eqs (19)-(22)", "Wei 2020, eqs (5), (10)", "Wei 2020, sect. 5",
                 "Wei 2020, sects 2 and 5", "Wei 2020, Fig. 6g", "Wei 2020, sect. 5, Fig. 6", "Wei 2020, Fig. 6a-g", "MODEL.md sect. 9",
                 "(Wei 2020,\n    sect. 6)", "Johnson 1985, eqs 4.43-4.45", "the paper's drive (Wei 2020)"):
        assert bad_references(good) == [], good
    for wrong in ("Wei et al. (2020)", "Wei (2020), eq. 5", "Wei 2020 sect. 5", "Wei 2020, Eq. (26)",
                  "paper eq 26", "Eq. (26)", "eq. 26 of the paper", "see equation (27)", "Fig. 6a-g of Wei 2020",
                  "Wei 2020 eqs 25-27", "Wei 2020, eq. 26", "Wei 2020, eq. (24)-(26)", "as in sect. 5",
                  "Wei 2020, eqs (3), (8), and eq. (10)"):
        assert bad_references(wrong), wrong


def test_docstring_checker_finds_what_is_missing():
    # the checker itself must be able to fail: public names without a docstring are found, private ones
    # and methods of private classes are not asked for
    source = '''
def f(): pass
def _g(): pass
class C:
    """Documented."""
    def m(self): pass
    @property
    def p(self): return 1
    def _h(self): pass
class _D:
    def m(self): pass
def documented():
    """Yes."""
'''
    assert missing_docstrings(source) == [(2, "f"), (6, "C.m"), (8, "C.p")]


def test_every_public_function_class_and_method_has_a_docstring():
    missing = [f"{rel}:{line} {name}" for rel, source in _modules() for line, name in missing_docstrings(source)]
    assert not missing, "public names without a docstring (numpydoc, units in brackets):\n" + "\n".join(missing)


def test_paper_references_have_the_one_form():
    bad = [f"{rel}:{line}: {ref!r}" for rel, source in _modules() for line, text in documentation_text(source)
           for ref in bad_references(text)]
    assert not bad, ('paper references not in the form "Wei 2020, eq. (N)" / "eqs (N)-(M)" / "sect. N" / '
                     '"Fig. N":\n' + "\n".join(bad))
