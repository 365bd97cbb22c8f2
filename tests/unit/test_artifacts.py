"""Reading a finished run's artifacts as its stages wrote them (``RunFolder.read(name, current=False)``, for a
replay of a stage under changed code or settings): a stale artifact is read, an edited or missing one is not."""
from pathlib import Path

import pandas as pd
import pytest

from pipeline.artifacts import ArtifactError, RunFolder
from pipeline.config import load_config

ROOT = Path(__file__).resolve().parents[2]


def _folder(tmp_path, *sets):
    return RunFolder(load_config(ROOT / "configs" / "constr-mi.yaml",
                                 [f"run.data_dir={tmp_path}", "run.name=replay", *sets]))


def test_a_stale_artifact_is_read_as_written_only_when_asked_and_an_edited_one_never(tmp_path):
    made = _folder(tmp_path)
    table = pd.DataFrame({"sample_id": [0, 1], "x1": [0.25, 0.5]})
    made.write("infill.parquet", table, "refine")
    made.write("optimum.json", {"design": {"x1": 0.5}}, "refine")
    later = _folder(tmp_path, "refine.seed=7")  # a setting of refine changed: its outputs are stale
    with pytest.raises(ArtifactError, match="different config or code"):
        later.read("infill.parquet")
    pd.testing.assert_frame_equal(later.read("infill.parquet", current=False), table)
    assert later.read("optimum.json", current=False) == {"design": {"x1": 0.5}}
    (later.path / "optimum.json").write_text('{"design": {"x1": 0.9}}')  # edited by hand: not what refine wrote
    with pytest.raises(ArtifactError, match="not what `refine` wrote"):
        later.read("optimum.json", current=False)
    with pytest.raises(ArtifactError, match="missing"):
        later.read("pareto.csv", current=False)
