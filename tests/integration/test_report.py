"""The report stage on the smoke run (real pipeline, every stage): figures, the HTML
opened in headless Chromium, and the comparison with the paper's numbers; its
failure table on the failures of a subset of the paper-a020 study."""
import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

FIGURES = ("fig07_gas_pressure.png", "fig08_wheel_force.png", "fig10_damping_force.png", "fig11_side_force.png",
           "fig12_acceleration.png", "fig13_sobol.png", "fig14_metamodel.png", "fig15_improvement.png",
           "pareto_front.png", "pareto_designs.png", "basins.png")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 10_000
MIN_TABLES = 9  # timings, per condition, validation, Sobol, Table 1, Table 2, verified designs, readings, comparison
ROOT = Path(__file__).resolve().parents[2]
A020_CONFIG = ROOT / "configs" / "paper-a020.yaml"
# 40 designs of the A = 0.2 m study, read from rest (one start per condition: sample + simulate take about
# 15 s; every start of the grid, 15 per condition, takes minutes at this amplitude). With damped stops, and
# with a start that finds no periodic state an entry of its own rather than a failure (MODEL.md 6.1), the
# failures left are the arm reaching the vertical: 9 of the 360 simulations.
A020_SUBSET = ("sample.n_samples=40", "sample.seed=1", "simulate.progress=false", "study.orbit=from_rest")

# Each number the paper reports (MODEL.md section 8): a word of the row's quantity and the value.
PAPER_VALUES = [
    ("RMS acceleration, 20 degC", 36.981), ("RMS acceleration, 120 degC", 38.856),
    ("peak side force", 40.0), ("crank length L2", 0.12991),
    ("optimum L1", 0.5282), ("optimum L3", 0.3498), ("optimum Dz", 0.005794), ("optimum Dd", 0.01196),
    ("optimum n", 2.0),
    ("optimum f1, metamodel", 25.46), ("optimum f1, verified", 25.50),
    ("optimum f2 = max |F_cs|, metamodel", 6936.84), ("optimum f2 = max |F_cs|, verified", 7096.00),
    ("change of f1", -53.3), ("change of f2", -81.4),
    ("R^2 of f1", 0.9429), ("R^2 of f2", 0.9998),
    ("share of L1 for f1", 31.8), ("share of Dz for f1", 25.8), ("share of n for f1", 21.2),
    ("share of Dd for f1", 10.7), ("share of L3 for f1", 10.4),
    ("share of L1 for f2", 43.1), ("share of Dz for f2", 13.9), ("share of n for f2", 11.7),
    ("share of Dd for f2", 1.3), ("share of L3 for f2", 30.0),
]

# Appended to a copy of the report: once everything has loaded, count the images that
# decoded, the tables and the captions, and write the result into the page.
CHECK_SCRIPT = """
<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var external = Array.prototype.slice.call(document.querySelectorAll("[src], link[href]")).filter(
    function (e) { return !(e.getAttribute("src") || "").startsWith("data:"); });
  var result = {
    images: imgs.length,
    decoded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0 && i.naturalHeight > 0; }).length,
    tables: document.querySelectorAll("table").length,
    captions: document.querySelectorAll("figure figcaption").length,
    external: external.length
  };
  var pre = document.createElement("pre");
  pre.id = "result";
  pre.textContent = JSON.stringify(result);
  document.body.appendChild(pre);
});
</script>
"""


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


@pytest.fixture(scope="module")
def report_dir(smoke_run):
    cfg, folder = smoke_run
    return folder.path / "report"


@pytest.mark.parametrize("name", FIGURES)
def test_figure_is_a_valid_png(report_dir, name):
    from matplotlib.image import imread

    path = report_dir / name
    assert path.is_file(), f"{name} was not written"
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{name} is not a PNG"
    assert len(data) > MIN_PNG_BYTES, f"{name} is only {len(data)} bytes"
    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] >= 300 and img.shape[1] >= 500, f"{name} is {img.shape[1]}x{img.shape[0]} px"
    assert img.std() > 0.01, f"{name} is blank"


def test_html_is_self_contained(report_dir):
    text = (report_dir / "report.html").read_text(encoding="utf-8")
    assert "<script" not in text
    assert "<link" not in text
    assert not re.search(r"""src=["'](?!data:image/png;base64,)""", text), "an image is not embedded"
    assert len(re.findall(r'src="data:image/png;base64,', text)) == len(FIGURES)
    assert "Appl. Sci. 2025, 15, 6789" in text


def test_html_loads_every_figure_in_chromium(report_dir, tmp_path):
    chromium = _chromium()
    if chromium is None:
        pytest.skip("no chromium binary on PATH or at /usr/bin/chromium (apt-get install chromium)")
    page = tmp_path / "report_check.html"
    text = (report_dir / "report.html").read_text(encoding="utf-8")
    page.write_text(text.replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8")
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'chromium-profile'}", "--virtual-time-budget=5000", "--dump-dom",
           page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="result">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"the check script did not run (exit {proc.returncode}): {proc.stderr[-2000:]}"
    result = json.loads(html.unescape(m.group(1)))
    assert result["images"] == len(FIGURES)
    assert result["decoded"] == len(FIGURES), f"only {result['decoded']} of {result['images']} images decoded"
    assert result["captions"] == len(FIGURES)
    assert result["tables"] >= MIN_TABLES
    assert result["external"] == 0


def test_markdown_shows_every_figure_and_the_tables(report_dir):
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    for name in FIGURES:
        assert f"]({name})" in text
    for heading in ("Run", "Sample and full-model simulations", "Metamodels", "Sensitivity", "Optimum",
                    "Verification", "Both studies", "Every steady state", "Comparison with the paper"):
        assert re.search(rf"^## {re.escape(heading)}", text, re.M), heading
    assert "```yaml" in text and "amplitude_m" in text
    # the smoke config names no companion run: the table has the references and our recommendation, and says so
    assert "names no companion run" in text


def test_both_studies_table_is_the_runs_designs_on_the_full_model(smoke_run):
    cfg, folder = smoke_run
    table = pd.read_csv(folder.path / "companion.csv")
    optimum = json.loads((folder.path / "optimum.json").read_text())
    ver = pd.read_csv(folder.path / "verification.csv")
    assert list(table["design"]) == ["baseline", "paper_optimum", "sinusoid_recommendation"]
    rec = table.iloc[2]
    assert {k: rec[k] for k in optimum["design"]} == pytest.approx(optimum["design"])
    # the sinusoid columns are this study's: the verify stage's full-model values of the same designs
    for role, row in (("baseline", 0), ("paper_optimum", 1), ("optimum", 2)):
        v = ver[ver["role"] == role].iloc[0]
        assert table.loc[row, "sinusoid_f1"] == pytest.approx(v["f1"], rel=1e-9), role
        assert table.loc[row, "sinusoid_f2"] == pytest.approx(v["f2"], rel=1e-9), role
    assert (table["terrain_status"] == "ok").all() and (table["terrain_f1"] > 0).all()


def test_comparison_has_a_row_per_paper_value(report_dir):
    comp = pd.read_csv(report_dir / "comparison.csv")
    assert list(comp.columns) == ["quantity", "ours", "paper", "difference", "reason"]
    for key, value in PAPER_VALUES:
        hit = comp[comp["quantity"].str.contains(key, regex=False) & np.isclose(comp["paper"], value)]
        assert len(hit) == 1, f"no single comparison row for {key} = {value}"
        row = hit.iloc[0]
        assert np.isfinite(row["ours"]), f"{key}: no value of ours"
        assert np.isclose(row["difference"], row["ours"] - row["paper"])
        assert isinstance(row["reason"], str) and row["reason"].strip(), f"{key}: no reason"
    # A reason that claims agreement is true (within 1 % or 1 percentage point).
    agrees = comp[comp["reason"].str.startswith("agrees")]
    in_pp = agrees["quantity"].str.contains("[%]", regex=False)
    assert (np.abs(agrees["difference"]) <= np.where(in_pp, 1.0, 0.01 * np.abs(agrees["paper"])) + 1e-12).all()


def test_comparison_numbers_match_the_run(smoke_run, report_dir):
    cfg, folder = smoke_run
    comp = pd.read_csv(report_dir / "comparison.csv").set_index("quantity")
    ver = pd.read_csv(folder.path / "verification.csv")
    opt = json.loads((folder.path / "optimum.json").read_text())
    # Table 2 is the metamodels' error at the optimum they found: our last proposal, verified
    row = comp.filter(like="optimum f1, verified", axis=0).iloc[0]
    assert np.isclose(row["ours"], ver.loc[ver["role"] == "proposal", "f1"].iloc[0])
    row = comp.filter(like="optimum f1, metamodel predicted", axis=0).iloc[0]
    assert np.isclose(row["ours"], opt["proposal"]["f1_pred"])
    row = comp.filter(like="optimum L1", axis=0).iloc[0]
    assert np.isclose(row["ours"], opt["design"]["L1"])
    # The baseline's L2 from the equilibrium formula is the paper's 0.12991 m (MODEL.md section 8).
    row = comp.filter(like="crank length L2", axis=0).iloc[0]
    assert row["ours"] == pytest.approx(0.12991, rel=1e-4)


@pytest.fixture(scope="module")
def a020_simulations(tmp_path_factory):
    """simulations.parquet of the sample and simulate stages on a subset of configs/paper-a020.yaml."""
    from pipeline.cli import main

    data_dir = tmp_path_factory.mktemp("a020_data")
    sets = [arg for item in (f"run.data_dir={data_dir}", *A020_SUBSET) for arg in ("--set", item)]
    for stage in ("sample", "simulate"):
        assert main([stage, "--config", str(A020_CONFIG), *sets]) == 0
    return pd.read_parquet(data_dir / "paper-a020" / "simulations.parquet")


def test_failure_table_has_one_row_per_cause(a020_simulations):
    from pipeline.model.ride import STATUS_MESSAGES
    from pipeline.problems.isu.report.tables import failures_by_cause

    sims = a020_simulations
    failed = sims[sims["status"] != "ok"]
    # The messages name the forcing period a run failed in, so they cannot be the key (here the failures
    # happen to share one period).
    assert len(failed) > 2
    table = failures_by_cause(sims)
    assert list(table.columns) == ["cause", "what happened", "failed simulations", "designs"]
    assert list(table["cause"]) == ["arm_vertical"]
    assert table["failed simulations"].sum() == len(failed)
    # a start that stays within the reach but finds no periodic state is a result (orbit length 0), not a failure
    assert ((sims["orbit_periods"] == 0) & (sims["status"] == "ok")).any()
    for _, row in table.iterrows():
        # Read independently of the status code: the messages that begin with the cause's sentence.
        text = row["what happened"]
        assert text in STATUS_MESSAGES.values()
        hit = failed[failed["message"].str.startswith(text)]
        assert row["failed simulations"] == len(hit)
        assert row["designs"] == hit["sample_id"].nunique()


def test_html_escapes_what_it_shows():
    from pipeline.report.format import table_view
    from pipeline.report.common import environment

    view = table_view(pd.DataFrame({"a <b>": ["x & <i>y</i>"]}), caption="<script>")
    page = environment(html=True).get_template("blocks.html.j2").module.table(view)
    assert "<script>" not in page and "<i>" not in page
    assert "&lt;script&gt;" in page and "x &amp; &lt;i&gt;y&lt;/i&gt;" in page
    text = environment(html=False).get_template("blocks.md.j2").module.table(view)
    assert "| x & <i>y</i> |" in text


def test_the_readings_section_names_each_hidden_orbit_of_the_optimum(smoke_run, report_dir):
    cfg, folder = smoke_run
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    section = text[text.index("## Every steady state"):text.index("## Comparison with the paper")]
    assert "study.orbit: worst" in section and "](basins.png)" in section
    ver = pd.read_csv(folder.path / "verification.csv").set_index("role")
    for role in ("baseline", "paper optimum", "optimum"):  # the table of both readings
        assert re.search(rf"^\| {role} \| ", section, re.M), role
    # the optimum's conditions whose worst orbit is not the one the start from rest reaches, one sentence each
    c = pd.read_csv(folder.path / "verification_conditions.csv")
    c = c[(c["role"] == "optimum") & c["from_rest"] & (c["orbit_id"] > 0)]
    sentences = re.findall(r"^- At (\S+) degC, (\S+) Hz ", section, re.M)
    assert sorted(sentences) == sorted((f"{T:g}", f"{f:g}") for T, f in zip(c["temperature_C"], c["frequency_Hz"]))
    assert bool(ver.loc["optimum", "worst_differs"]) == bool(len(c))
    if not len(c):
        assert "In every condition our optimum's worst steady state is the one the start from rest reaches" in section
