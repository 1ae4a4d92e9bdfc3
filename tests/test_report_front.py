"""``swingdrive report CONFIG --front DIR``: the Design exploration section from an optimize folder.

The section reads the folder (it does not rerun the search): its table must show every design of
``front.csv`` with the objectives written there, in the HTML and in the PDF; a bad folder is a
one-line error naming --front, exit 2; the folder's files are inputs the report may not overwrite.
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess

import pytest

from swingdrive.cli.main import main
from swingdrive.report.names import num


@pytest.fixture(scope="module")
def front(tmp_path_factory):
    d = tmp_path_factory.mktemp("opt") / "front"
    # a tiny search (16 evaluations): the report only reads what optimize wrote
    assert main(["optimize", "--population", "8", "--generations", "2", "--seed", "2", "--out", str(d)]) == 0
    return d


def _rows(front):
    with open(front / "front.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_report_with_front_has_the_section_in_html_and_pdf(front, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "r.html"
    assert main(["report", "--front", str(front), "--out", str(out), "--pdf", "--samples", "200", "--step-deg", "4",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert "exploration" in res["sections"]
    html = out.read_text(encoding="utf-8")
    sec = html.split('id="exploration"')[1]
    rows = _rows(front)
    for r in rows:  # every design of the front, with the objective values front.csv holds (as the report rounds them)
        assert r["config"] in sec
        assert num(float(r["outer_diameter [mm]"])) in sec
    assert sec.count("<img") >= 1  # the Pareto plot
    if shutil.which("pdftotext"):
        txt = tmp_path / "r.txt"
        subprocess.run(["pdftotext", "-layout", res["pdf"], str(txt)], check=True, timeout=60)
        text = txt.read_text()
        assert "Design exploration" in text and rows[0]["config"][:10] in text


@pytest.mark.parametrize("damage, message", [
    (None, "no such folder"),
    ("front.csv", "no front.csv in the folder"),
    ("design_001.toml", "names 'design_001.toml', which is not in the folder"),
])
def test_bad_front_folder_is_one_line_exit_2(front, tmp_path, capsys, damage, message):
    if damage is None:
        bad = tmp_path / "missing"
    else:
        bad = tmp_path / "copy"
        shutil.copytree(front, bad)
        (bad / damage).unlink()
    capsys.readouterr()
    assert main(["report", "--front", str(bad), "--out", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swingdrive: error: --front=") and message in err, err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "r.html").exists()


def test_report_refuses_to_overwrite_a_file_of_the_front(front, tmp_path, capsys):
    before = (front / "front.csv").read_bytes()
    capsys.readouterr()
    assert main(["report", "--front", str(front), "--out", str(front / "pareto.png")]) == 2
    assert "input" in capsys.readouterr().err
    assert (front / "front.csv").read_bytes() == before
