"""Tests of ``multirobot reproduce`` (``reproduce``): one ``--quick`` run into a tmp
directory, then the report's table (rows, numbers, ratios, verdicts), its agreement with
``results.json``, and the pictures; plus the small helpers (paper names, ratio verdicts)."""

from __future__ import annotations

import json
import re
import struct

import numpy as np
import pytest

from commands.cli import main
from reproduce import (
    DELTA_ROWS,
    FIGURES,
    PAPER,
    VERDICTS,
    Row,
    fmt_ratio,
    mark_coarse_delta,
    paper_pair,
    ratio_verdict,
)

NUM = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"
pytestmark = pytest.mark.slow  # one --quick run (about 20 s on 2 cores)

REQUIRED_ROWS = ("1", "1z", "2", "2i", "3", "3r", "3p", "4", "4g", "5", "6", "7a", "7at",
                 "7b", "7bt", "8a", "8b", "8c", "9a", "9b", "9c", "10", "11")  # fmt: skip


# ------------------------------------------------------------------------------ helpers


def test_paper_names():
    assert paper_pair("base23–tool") == "D2D3–OO'"
    assert paper_pair("leg3–serial1") == "D3E3–A'B'"
    assert paper_pair("platform31–turntable") == "E3E1–turntable"
    assert paper_pair("leg1–leg2") == "D1E1–D2E2"


def test_ratio_verdict_and_format():
    assert ratio_verdict([]) == "no paper number"
    assert ratio_verdict([1.0, 1.2]) == "agrees"
    assert ratio_verdict([1.0, 1.6]) == "partly agrees"
    assert ratio_verdict([1.53, 1.84]) == "same order"
    assert ratio_verdict([3.0]) == "differs"
    assert fmt_ratio(1.534) == "1.53"
    assert fmt_ratio(-0.0) == "0.00"
    assert fmt_ratio(3.1e-5) == "3.10e-05"


def test_mark_coarse_delta():
    cases = (("1", "differs"), ("9b", "agrees"), ("8a", "differs"), ("4", "no paper number"))
    rows = [Row(i, "r", "p", "o", [], v, "note.") for i, v in cases]
    assert mark_coarse_delta(rows, 0.005, 0.03) == rows  # the paper's δ: nothing to say
    out = {r.id: r for r in mark_coarse_delta(rows, 0.02, 0.03)}
    assert out["1"].verdict == "differs (coarse δ)"
    assert out["1"].note.startswith("Coarse δ = 20 mm (--quick; the paper uses 5 mm)")
    assert out["1"].note.endswith("run without --quick. note.")
    assert (
        out["9b"].verdict == "agrees"
        and "threshold D_link + √2δ is 58.3 mm instead of 37.1 mm" in out["9b"].note
    )
    assert out["8a"] == rows[2]  # exact distances: δ plays no part
    assert out["4"].verdict == "no paper number" and out["4"].note.startswith("Coarse δ")


def base_verdict(cell: str) -> str:
    """The verdict without the --quick run's "(coarse δ)" mark."""
    return cell.removesuffix(" (coarse δ)")


# ------------------------------------------------------------------------------ one run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code = main(["reproduce", "--quick", "--quiet", "--out", str(out)])
    report = (out / "REPORT.md").read_text(encoding="utf-8")
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return code, out, report, data


def table(report: str) -> dict[str, list[str]]:
    """The main table: row id -> its 7 cells."""
    lines = report.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| # | Result | Paper"))
    assert lines[start + 1].startswith("|---")
    rows = {}
    for ln in lines[start + 2 :]:
        if not ln.startswith("|"):
            break
        cells = [c.strip() for c in ln.strip().strip("|").split(" | ")]
        assert len(cells) == 7, ln
        assert cells[0] not in rows, f"duplicate row {cells[0]}"
        rows[cells[0]] = cells
    return rows


def test_exit_code_and_files(run):
    code, out, _, data = run
    assert code == 0
    assert data["quick"] is True and data["delta_mm"] == 20
    for name in data["files"]:
        assert (out / name).is_file(), name
    assert set(FIGURES.values()) <= set(data["files"])


def test_rows_match_results_json(run):
    _, _, report, data = run
    rows = table(report)
    assert list(rows) == [r["id"] for r in data["rows"]]
    for rid in REQUIRED_ROWS:
        assert rid in rows, f"row {rid} missing"
    for r in data["rows"]:
        cells = rows[r["id"]]
        assert cells[5] == r["verdict"]
        assert any(cells[5].startswith(v) for v in VERDICTS), cells
        # the ratio column is exactly the JSON ratios, formatted
        if r["ratio"]:
            assert cells[4] == " / ".join(fmt_ratio(x) for x in r["ratio"])
            assert [float(x) for x in cells[4].split(" / ")]  # numbers parse
        else:
            assert cells[4] == "—"


@pytest.mark.parametrize(
    "rid, key", [("1", "ws90"), ("2", "ws95"), ("3", "det_neg"), ("4", "swept")]
)
def test_volume_rows(run, rid, key):
    _, _, report, data = run
    cells = table(report)[rid]
    m = re.search(rf"certain ({NUM}), possible ({NUM}) ×10⁶ mm³", cells[3])
    assert m, cells[3]
    certain, possible = float(m[1]), float(m[2])
    assert 0 < certain <= possible
    row = next(r for r in data["rows"] if r["id"] == rid)
    assert row["ratio"] == pytest.approx([certain / PAPER[key], possible / PAPER[key]],
                                         rel=0.01)  # fmt: skip
    assert base_verdict(cells[5]) == ratio_verdict(row["ratio"])
    # the table rounds the JSON values
    assert f"{row['values']['certain']:.2f}" == m[1]
    if key == "swept":  # the paper's sampled sweep compared, the certified one beside it
        assert f"{row['values']['possible_sampled']:.2f}" == m[2]
        cont = re.search(rf"continuous φ: possible ({NUM})", cells[3])
        assert cont and float(cont[1]) >= possible


def test_quick_run_says_coarse_delta_in_its_rows(run):
    """--quick runs at δ = 20 mm: every δ-dependent row says so, and any verdict there
    other than "agrees" is marked as caused by the coarse δ; the δ-free rows are not."""
    _, _, report, data = run
    rows = table(report)
    for rid in DELTA_ROWS:
        if rid not in rows:
            continue
        assert rows[rid][6].startswith("Coarse δ = 20 mm (--quick; the paper uses 5 mm)"), rid
        v = rows[rid][5]
        if not v.startswith(("agrees", "no paper number", "n/a")):
            assert v.endswith("(coarse δ)"), (rid, v)
    for rid in ("8a", "8b", "8c", "10"):
        assert "Coarse δ" not in rows[rid][6] and "coarse δ" not in rows[rid][5]
    assert "threshold D_link + √2δ is 58.3 mm instead of 37.1 mm" in rows["9b"][6]


def test_unit_reading_is_explained(run):
    _, _, report, _ = run
    note = table(report)["1"][6]
    assert "×10⁶ mm³" in note and "19 mm" in note


def test_derived_rows_are_consistent(run):
    _, _, _, data = run
    rows = {r["id"]: r for r in data["rows"]}
    v1, v2 = rows["1"]["values"], rows["2"]["values"]
    assert rows["2i"]["values"]["certain_pct"] == pytest.approx(
        100 * (v2["certain"] / v1["certain"] - 1)
    )
    v3, v4 = rows["3"]["values"], rows["4"]["values"]
    assert rows["4g"]["values"]["certain"] == pytest.approx(v4["certain"] / v3["certain"])
    assert rows["4g"]["values"]["paper"] == pytest.approx(62.04 / 5.71)
    # det < 0 and det > 0 each lie inside the legs-only workspace (up to det J = 0)
    assert v3["certain"] <= v1["certain"]
    assert rows["3p"]["values"]["certain"] <= v1["certain"]


def test_link_intersection_rows(run):
    _, _, report, data = run
    rows = table(report)
    for rid in ("7a", "7at", "7b", "7bt"):
        m = re.match(r"(\d+) of (\d+) nodes; pairs: ", rows[rid][3])
        assert m, rows[rid][3]
        assert 0 <= int(m[1]) <= int(m[2])
        vals = next(r for r in data["rows"] if r["id"] == rid)["values"]
        assert vals["colliding_nodes"] == int(m[1])
        assert (vals["colliding_nodes"] == 0) == (not vals["pairs"])
    # the paper saw none at ±90° (its link set); the turntable adds collisions, never removes
    assert base_verdict(rows["7a"][5]) == (
        "agrees" if rows["7a"][3].startswith("0 of") else "differs"
    )
    n = {rid: int(rows[rid][3].split()[0]) for rid in ("7a", "7at", "7b", "7bt")}
    assert n["7at"] >= n["7a"] and n["7bt"] >= n["7b"]


def test_problem1_rows(run):
    _, _, report, _ = run
    rows = table(report)
    assert rows["8a"][3].startswith("links:")
    assert any(link in rows["8a"][3] for link in ("A'B'", "B'C'", "C'G"))  # a serial link
    assert rows["8b"][3].startswith("free:")
    assert rows["8c"][3].startswith("turntable:") and "turntable" in rows["8c"][3]
    for rid in ("8a", "8b", "8c"):  # exact distances: independent of δ
        assert rows[rid][5] == "agrees", rows[rid]


def test_problem2_rows(run):
    _, _, report, _ = run
    rows = table(report)
    for rid, expect in (("9a", "safe"), ("9b", "possible"), ("9c", "intersect")):
        m = re.match(rf"Δ = ({NUM}) mm → (\w+) \(threshold D_link \+ √2δ = ({NUM}) mm\)",
                     rows[rid][3])  # fmt: skip
        assert m, rows[rid][3]
        dist, verdict, thr = float(m[1]), m[2], float(m[3])
        assert dist >= 0
        assert verdict == ("intersect" if dist == 0 else "possible" if dist <= thr else "safe")
        assert base_verdict(rows[rid][5]) == ("agrees" if verdict == expect else "differs")


def test_timing_rows(run):
    _, _, report, data = run
    rows = {r["id"]: r for r in data["rows"]}
    sp = rows["10"]["values"]
    assert sp["configs"] >= 1_000_000
    assert sp["rate"] > 0
    assert rows["10"]["ratio"] == pytest.approx([sp["rate"] / 1e6])
    t = rows["11"]["values"]
    assert t["seconds"] > 0 and t["index_s"] > 0
    assert rows["11"]["ratio"] == pytest.approx([t["seconds"] / 14.0])
    assert re.search(rf"({NUM}) positions/s", table(report)["10"][3])


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", head[16:24])


@pytest.mark.parametrize("key", sorted(FIGURES))
def test_pictures(run, key):
    import matplotlib.image as mpimg

    _, out, report, _ = run
    path = out / FIGURES[key]
    assert path.is_file()
    assert f"]({FIGURES[key]})" in report  # shown in the report
    w, h = _png_size(path)
    assert w >= 600 and h >= 400
    assert path.stat().st_size > 20_000
    img = mpimg.imread(path)[..., :3]
    colours = np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert len(colours) > 50, "picture looks blank"
    # something other than white covers a fair part of the picture
    assert (img.min(axis=2) < 0.9).mean() > 0.02


def test_problem2_lattice_row(run):
    """Row 9l: condition (56) for Fig. 13c on shifted tripod lattices (the first unshifted, so
    its verdict is row 9c's), the shared voxels that decide it, the certified verdict."""
    _, _, report, data = run
    rows = {r["id"]: r for r in data["rows"]}
    v = rows["9l"]["values"]
    offsets = v["offsets_mm"]
    assert len(offsets) >= 2 and offsets[0] == [0.0, 0.0, 0.0]
    assert all(0 <= x < 20 for off in offsets for x in off)  # fractions of δ (≤ 20 mm)
    c = v["cases"]["intersect"]
    assert sum(c["counts"].values()) == len(c["verdicts"]) == len(offsets)
    assert c["verdicts"][0] == re.search(r"→ (\w+)", table(report)["9c"][3])[1]
    assert (c["shared_voxels"] > 0) == (c["verdicts"][0] == "intersect")
    assert all(x["certified"] in ("proven_safe", "proven_intersect", "undecided")
               for x in v["cases"].values())  # fmt: skip
    assert f"{c['shared_voxels']} shared voxel(s)" in table(report)["9l"][3]
