"""The paper's numbers live in one module (pipeline/problems/isu/paper.py): they match the spec's list of them
(docs/MODEL.md section 8), the derived values match hand calculations, the report's comparison has
a row for each, and no report module or template types one of them again."""
import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.problems.isu import paper

ROOT = Path(__file__).resolve().parents[2]
MODEL_MD = ROOT / "docs" / "MODEL.md"
REPORT_SOURCES = [ROOT / "pipeline" / "stages" / "report.py", *(ROOT / "pipeline" / "report").glob("*.py"),
                  *(ROOT / "pipeline" / "problems" / "isu" / "report").glob("*.py"),
                  *(ROOT / "pipeline" / "templates").glob("*")]
UNITS = {"m/s^2", "N", "m", "-", "%", "degC", "Hz"}


def _section_8_numbers():
    text = MODEL_MD.read_text(encoding="utf-8")
    section = text[text.index("## 8."):]
    section = section[:section.index("\n## ", 5)] if "\n## " in section[5:] else section
    return {float(m) for m in re.findall(r"-?\d+(?:\.\d+)?", section)}


def _printed_values():
    """Every number of paper.py that MODEL.md section 8 lists, in the unit section 8 writes it."""
    values = [r.value for r in paper.RMS_ACCELERATION.values()]
    values += [paper.PEAK_ACCELERATION.value, paper.PEAK_SIDE_FORCE.value / 1e3, paper.BASELINE_L2.value]
    values += [float(v) for v in paper.OPTIMUM_DESIGN.values()]
    values += [r.value for r in paper.TABLE2.values()]
    values += [r.value for r in paper.IMPROVEMENT.values()]
    values += [r.value for r in paper.R2.values()]
    values += [v for shares in paper.SOBOL_SHARES.values() for v in shares.values()]
    return values


def _all_reported():
    found = []
    for value in vars(paper).values():
        items = value.values() if isinstance(value, dict) else [value]
        found += [r for r in items if isinstance(r, paper.Reported)]
    return found


def test_every_number_matches_the_spec_list():
    listed = _section_8_numbers()
    for v in _printed_values():
        assert any(np.isclose(v, x, rtol=0, atol=1e-9) for x in listed), f"{v} is not in MODEL.md section 8"


def test_every_number_names_its_source_and_unit():
    reported = _all_reported()
    assert len(reported) >= 15
    for r in reported:
        assert r.unit in UNITS, r
        assert re.search(r"(Fig|Table|Section|MODEL\.md)", r.source), r


def test_citation():
    assert "Appl. Sci. 2025, 15, 6789" in paper.CITATION
    assert paper.DOI_URL == "https://doi.org/10.3390/app15126789"


def test_derived_values_against_hand_calculations():
    # (38.856 - 36.981) / 36.981 = 1.875 / 36.981: "rises 5 %" (MODEL.md section 8)
    assert paper.rms_rise_percent() == pytest.approx(5.0702, abs=1e-4)
    # Table 2 prints the side force's error as 2.24 %: (6936.84 - 7096.00) / 7096.00 = -159.16 / 7096
    assert paper.table2_error_percent("f2") == pytest.approx(-2.2430, abs=1e-4)
    assert round(abs(paper.table2_error_percent("f2")), 2) == paper.TABLE2_MAX_ERROR.value
    assert paper.table2_error_percent("f1") == pytest.approx(-0.04 / 25.50 * 100, rel=1e-9)
    # A baseline that -53.3 % / -81.4 % bring to 25.50 / 7096: 25.50 / 0.467 and 7096 / 0.186
    assert paper.implied_baseline("f1") == pytest.approx(54.604, abs=1e-3)
    assert paper.implied_baseline("f2") == pytest.approx(38150.5, abs=0.1)


def test_shares_add_up_to_100_percent():
    for response, shares in paper.SOBOL_SHARES.items():
        # five shares rounded to 0.1: their sum is within 5 x 0.05 of 100
        assert sum(shares.values()) == pytest.approx(100.0, abs=0.25), response
    assert paper.shares_text().startswith("L1 31.8/43.1, Dz 25.8/13.9")


def test_the_comparison_has_a_row_for_every_number():
    from pipeline.problems.isu.report.compare import ROWS

    rows = [r.paper.value if isinstance(r.paper, paper.Reported) else r.paper for r in ROWS]
    scaled = [v * r.scale for v, r in zip(rows, ROWS)]
    wanted = _printed_values() + [r.value for r in paper.TEST_RMSE.values()]
    wanted[2] = paper.PEAK_SIDE_FORCE.value * 1e-3  # the comparison shows it in kN, as section 8 does
    for v in wanted:
        assert any(np.isclose(v, x, rtol=1e-12, atol=0) for x in scaled), f"no comparison row for {v}"


@pytest.mark.parametrize("path", REPORT_SOURCES, ids=lambda p: p.name)
def test_the_report_types_no_paper_number(path):
    """Prose, captions and figures format the paper's numbers from pipeline/problems/isu/paper.py."""
    text = path.read_text(encoding="utf-8")
    percent = [r.value for r in _all_reported() if r.unit == "%"]
    percent += [v for shares in paper.SOBOL_SHARES.values() for v in shares.values()]
    values = [r.value for r in _all_reported() if r.unit not in ("degC", "Hz", "m", "-", "%")]
    values += [v for v in paper.OPTIMUM_DESIGN.values() if v != int(v)]
    numbers = {f"{v:g}" for v in values + percent} | {f"{v:.1f}" for v in percent}  # a share as "30.0"
    for number in (n for n in numbers if len(n.lstrip("-")) >= 3):  # "76", "30" also size a figure or a marker
        assert not re.search(rf"(?<![\d.]){re.escape(number)}(?![\d])", text), f"{path.name} types {number}"
