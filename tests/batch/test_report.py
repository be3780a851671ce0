"""``floatover report DIR``: one self-contained page per results folder (a heave batch, a
heave-roll-pitch batch, a statistics folder, an operability study), with units in every
results header, the folder's figures embedded, numbers equal to the CSV files', and the
same page read by a real browser (Debian's chromium through selenium)."""

import math
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.cli import main

pytestmark = pytest.mark.filterwarnings("ignore:sea=jonswap")

HEAVE = """scenario_id,system,wave_height,wave_period,n_periods,transient_periods
T10,one_body,1.5,10,30,200
T25,one_body,1.5,25,30,200
two22,two_body,1.5,22,30,200
"""
HRP = """scenario_id,system,dofs,wave_height,wave_period,wave_heading,n_periods,transient_periods
one_h150,one_body,heave_roll_pitch,1.5,10,150,10,20
two_h135,two_body,heave_roll_pitch,1.5,10,135,10,20
"""
SEA = """scenario_id,system,sea,hs,tp,seed,n_components,duration,transient
s1,one_body,jonswap,1.5,12,1,60,600,100
s2,one_body,jonswap,1.5,12,2,60,600,100
s3,one_body,jonswap,1.5,12,3,60,600,100
"""
STUDY = """seeds = 2
duration = 600.0
transient = 100.0

[base]
system = "one_body"
n_components = 60

[grid]
tp = [10.0]
hs = [1.0, 2.0]

[exposure]
tpop = 1.0
tc = 0.5
alpha = 0.8

[limits]
lmu_force = 3.0e7
impact_velocity = 0.08
"""


class _Page(HTMLParser):
    """The parts of a page the tests read: tables (headers, cells with their data-value),
    images, scripts, and every external address."""

    def __init__(self):
        super().__init__()
        self.tables, self.images, self.scripts, self.links = {}, [], 0, []
        self._table = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = {"class": a.get("class", ""), "headers": [], "rows": []}
            self.tables[a.get("id")] = self._table
        elif tag == "tr" and self._table is not None:
            self._table["rows"].append([])
        elif tag in ("th", "td") and self._table is not None:
            self._cell = {"tag": tag, "text": "", "value": a.get("data-value")}
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag == "script":
            self.scripts += 1
        for key in ("src", "href"):
            if a.get(key, "").startswith(("http:", "https:", "//")):
                self.links.append(a[key])

    def handle_data(self, data):
        if self._cell is not None:
            self._cell["text"] += data

    def handle_endtag(self, tag):
        if tag in ("th", "td") and self._cell is not None:
            row = self._table["rows"][-1]
            row.append(self._cell)
            self._cell = None
        elif tag == "tr" and self._table is not None:
            row = self._table["rows"][-1]
            if row and all(c["tag"] == "th" for c in row) and not self._table["headers"]:
                self._table["headers"] = [c["text"] for c in row]
                self._table["rows"].pop()
        elif tag == "table":
            self._table = None


def _read(path) -> _Page:
    page = _Page()
    page.feed(Path(path).read_text(encoding="utf-8"))
    return page


def _check_page(folder, page):
    """Self-contained (no script, no external address), every figure of the folder
    embedded as a PNG, a unit in every header of every results table."""
    assert page.scripts == 0 and page.links == []
    figures = [
        *folder.glob("*.png"),
        *(folder / "stats").glob("*.png"),
        *(folder / "figures").glob("*.png"),
    ]
    assert len(page.images) == min(len(figures), 60)
    assert all(src.startswith("data:image/png;base64,") for src in page.images)
    for name, t in page.tables.items():
        if t["class"] != "results":
            continue
        for h in t["headers"]:
            assert re.fullmatch(r".+ \[[^\]]+\]", h), f"table {name}: header {h!r} has no unit"


def _column(page, table_id, header_prefix):
    """A results table's column by its header's name: the cells' exact values."""
    t = page.tables[table_id]
    names = [h.rsplit(" [", 1)[0] for h in t["headers"]]
    i = names.index(header_prefix)
    return [row[i] for row in t["rows"]]


def _equal_to_csv(page, table_id, frame, column):
    """Every cell's exact value equals the CSV's (the page shows 4 digits: its text is
    the value to 4 significant digits)."""
    cells = _column(page, table_id, column)
    values = pd.to_numeric(frame[column], errors="coerce").tolist()
    assert len(cells) == len(values)
    for cell, value in zip(cells, values, strict=True):
        if isinstance(value, float) and math.isnan(value):
            assert cell["value"] == ""
            continue
        assert float(cell["value"]) == value
        shown = float(cell["text"].replace(" ", ""))
        assert shown == pytest.approx(value, rel=5e-4)


@pytest.fixture(scope="module")
def heave(tmp_path_factory):
    d = tmp_path_factory.mktemp("heave")
    (d / "heave.csv").write_text(HEAVE)
    out = d / "out"
    assert main(["batch", str(d / "heave.csv"), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    return out


def test_a_heave_batch_reports_its_inputs_basis_results_and_figures(heave, columns_described):
    page = _read(heave / "report.html")
    _check_page(heave, page)
    summary = pd.read_csv(heave / "summary.csv")
    elements = pd.read_csv(heave / "elements.csv")
    for column in ("max_lmu_force", "max_penetration", "max_impact_velocity"):
        _equal_to_csv(page, "results", summary, column)
    _equal_to_csv(page, "elements", elements, "max_force")
    # the lumped systems' elements: one LMU per run, and the two-body run's DSU
    assert list(elements["name"]) == ["LMU", "LMU", "LMU", "DSU"]
    lmu = elements[elements["element"] == "lmu"].set_index("scenario_id")["max_force"]
    assert (lmu == summary.set_index("scenario_id")["max_lmu_force"]).all()
    assert set(summary["max_lmu_leg"]) == {"LMU"}
    columns_described(heave)
    text = (heave / "report.html").read_text()
    # the basis: the database with its sha256, the fit, the mass
    from floatover_fmu.hydro.cache import database_sha256
    from floatover_fmu.hydro.database import resolve

    barge = resolve("barge")
    assert database_sha256(barge) in text
    assert "Radiation state-space fit" in text and "added_mass_inf (heave)" in text
    # provenance and what the model leaves out
    assert "floatover batch" in text and "floatover report" in text
    assert "Mean and slow-drift (second-order) wave forces" in text


def test_a_heave_roll_pitch_batch_reports_each_leg_and_dsu(tmp_path, columns_described):
    (tmp_path / "hrp.csv").write_text(HRP)
    out = tmp_path / "out"
    args = ["batch", str(tmp_path / "hrp.csv"), "--out", str(out), "--jobs", "1", "--quiet"]
    assert main([*args, "--no-plot"]) == 0
    assert main(["report", str(out)]) == 0
    page = _read(out / "report.html")
    _check_page(out, page)
    elements = pd.read_csv(out / "elements.csv")
    assert len(elements) == 4 + (4 + 6)  # four legs each, and the two-body run's six DSUs
    _equal_to_csv(page, "elements", elements, "max_force")
    layout = page.tables["layout"]
    assert len(layout["rows"]) == len(elements)  # two layouts: one body's, two bodies'
    assert [c["text"] for c in _column(page, "layout", "scenarios")] == ["one_h150"] * 4 + [
        "two_h135"
    ] * 10
    # the three-DOF fit per kernel entry
    assert any(name.startswith("fit-entries-") for name in page.tables)
    columns_described(out)


def test_a_statistics_folder_and_an_operability_study_are_reported(tmp_path, columns_described):
    (tmp_path / "sea.csv").write_text(SEA)
    out = tmp_path / "sea"
    assert main(["batch", str(tmp_path / "sea.csv"), "--out", str(out), "--quiet"]) == 0
    assert main(["stats", str(out), "--quiet", "--limit", "lmu_force=6e7"]) == 0
    assert main(["report", str(out)]) == 0
    page = _read(out / "report.html")
    _check_page(out, page)
    stats = pd.read_csv(out / "stats.csv")
    _equal_to_csv(page, "stats", stats, "lmu_force_mpm")
    assert _column(page, "stats", "lmu_force_element")[0]["text"] == "LMU"
    columns_described(out)

    (tmp_path / "study.toml").write_text(STUDY)
    study = tmp_path / "study"
    assert main(["operability", str(tmp_path / "study.toml"), "--out", str(study), "--quiet"]) == 0
    assert main(["report", str(study)]) == 0
    page = _read(study / "report.html")
    _check_page(study, page)
    table = pd.read_csv(study / "operability.csv", dtype=str)
    shown = [c["text"] for c in _column(page, "operability", "allowable_hs")]
    assert shown == [
        format(float(v.lstrip("<> ")), ".4g") if v[0].isdigit() else v
        for v in table["allowable_hs"]
    ]
    basis = {r[0]["text"]: r[1]["text"] for r in page.tables["study-basis"]["rows"]}
    # TR = TPOP + TC: 1 h + 0.5 h
    assert basis["reference period TR"] == "5400 s" and basis["alpha"] == "alpha = 0.8"
    assert basis["level"] == "most probable maximum"
    columns_described(study)


def test_a_folder_without_results_is_one_line(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no summary.csv, stats.csv or operability.csv" in err[0]
    assert main(["report", str(tmp_path / "missing")]) == 1
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["report", str(tmp_path / "file")]) == 1
    assert "not a folder" in capsys.readouterr().err
    # a summary.csv that is not floatover's: one line naming the file and the column
    (tmp_path / "summary.csv").write_text("garbage,,,\n")
    assert main(["report", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.csv: no column scenario_id, status" in err[0]
    (tmp_path / "summary.csv").write_text("scenario_id,status\n")
    assert main(["report", str(tmp_path)]) == 1
    assert "summary.csv: no scenario row" in capsys.readouterr().err
    (tmp_path / "summary.csv").write_text("scenario_id,status\nx,ok\n")
    (tmp_path / "study.json").write_text("[1]")
    (tmp_path / "operability.csv").write_text("tp,allowable_hs\n10,1.5\n")
    assert main(["report", str(tmp_path)]) == 1
    assert "study.json: expected a JSON object" in capsys.readouterr().err


def _browser():
    """A headless Chrome driven by selenium through Debian's chromedriver, or the reason
    there is none."""
    try:
        from selenium import webdriver
    except ImportError:
        return None, "selenium is not installed"
    driver_path, browser = shutil.which("chromedriver"), shutil.which("chromium")
    if driver_path is None or browser is None:
        return None, "Debian's chromium and chromium-driver are not installed (apt)"
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--window-size=1300,2000",
    ):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = webdriver.ChromeService(executable_path=driver_path)
    return webdriver.Chrome(options=options, service=service), ""


def test_the_report_reads_in_a_real_browser(heave, tmp_path):
    """Chromium loads the page with no console error, decodes every image, shows a unit
    in every results header and the CSV's numbers; a screenshot is kept."""
    driver, reason = _browser()
    if driver is None:
        pytest.skip(reason)
    from selenium.webdriver.common.by import By

    try:
        driver.get((heave / "report.html").resolve().as_uri())
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == []
        widths = driver.execute_script(
            "return Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)"
        )
        assert widths and all(w > 0 for w in widths)
        for t in driver.find_elements(By.CSS_SELECTOR, "table.results"):
            for th in t.find_elements(By.CSS_SELECTOR, "thead th"):
                assert re.fullmatch(r".+ \[[^\]]+\]", th.text), th.text
        summary = pd.read_csv(heave / "summary.csv")
        cells = driver.find_elements(By.CSS_SELECTOR, "#results tbody tr")
        headers = [h.text for h in driver.find_elements(By.CSS_SELECTOR, "#results thead th")]
        i = headers.index("max_lmu_force [N]")
        for row, value in zip(cells, summary["max_lmu_force"], strict=True):
            td = row.find_elements(By.TAG_NAME, "td")[i]
            assert float(td.get_attribute("data-value")) == value
            assert float(td.text) == pytest.approx(value, rel=5e-4)
        driver.save_screenshot(str(tmp_path / "report.png"))
        assert (tmp_path / "report.png").stat().st_size > 10_000
    finally:
        driver.quit()
