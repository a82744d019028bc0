"""The one table writer (weirsph.runs.table): column order, cells in CSV and Markdown, and the
two files of a summary."""

from __future__ import annotations

import csv
import math

from weirsph.runs import table

ROWS = [
    {"run": "a", "x": 1.0, "status": "complete", "resumed": True, "q": 0.123456789, "error": ""},
    {"run": "b", "x": 2.0, "status": "unstable", "error": "blew up | at t = 1\nsecond line", "q": math.nan,
     "v": [0.0, 4.0], "ok": False},
]


def test_columns_keep_first_then_the_order_met_then_last():
    assert table.columns(ROWS, ["run", "x", "status"], last=("error",), skip=("resumed",)) == \
        ["run", "x", "status", "q", "v", "ok", "error"]
    assert table.columns(ROWS, ["q"]) == ["q", "run", "x", "status", "resumed", "error", "v", "ok"]


def test_cells():
    assert table.cell(None, False) == "" and table.cell(True, True) == "true"
    assert table.cell(0.123456789, False) == "0.123456789" and table.cell(0.123456789, True) == "0.1235"
    assert table.cell(math.nan, False) == "nan" and table.cell(math.nan, True) == ""
    assert table.cell([0.0, 4.0], False) == "0,4" and table.cell(3, True) == "3"
    assert table.cell("a | b\nc", True) == "a \\| b c" and table.cell("a | b\nc", False) == "a | b c"


def test_write_tables(tmp_path):
    csv_path, md_path = table.write_tables(ROWS, tmp_path / "out", ["run", "x", "status"], title="T")
    with open(csv_path, encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["run", "x", "status", "q", "v", "ok", "error"]
    assert rows[1] == ["a", "1.0", "complete", "0.123456789", "", "", ""]
    assert rows[2] == ["b", "2.0", "unstable", "nan", "0,4", "false", "blew up | at t = 1 second line"]
    md = md_path.read_text(encoding="utf-8").splitlines()
    assert md[:2] == ["# T", ""]
    assert md[2] == "| run | x | status | q | v | ok | error |" and md[3] == "|" + "---|" * 7
    assert md[4] == "| a | 1 | complete | 0.1235 |  |  |  |"
    assert md[5] == "| b | 2 | unstable |  | 0,4 | false | blew up \\| at t = 1 second line |"
    assert len(md) == 6
    assert table.markdown_lines(["h"], [["1"], ["2"]]) == ["| h |", "|---|", "| 1 |", "| 2 |"]
