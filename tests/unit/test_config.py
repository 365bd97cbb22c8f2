"""Config validation: every bad value is one line naming the key, the value and what is allowed."""
import pytest

from pipeline.config import ConfigError, load_config, parse_config


def test_shipped_configs_validate():
    paper = load_config("configs/paper.yaml")
    a020 = load_config("configs/paper-a020.yaml")
    smoke = load_config("configs/smoke.yaml")
    assert paper.run.name == "paper" and a020.run.name == "paper-a020" and smoke.run.name == "smoke"
    assert paper.sample.n_samples == 380 and paper.study.amplitude_m == 0.05 and a020.study.amplitude_m == 0.2
    assert paper.study.robustness_weight == 3.0
    assert len(paper.study.settings().conditions) == 9
    # the paper config spells out Table A1: it must equal the built-in baseline
    assert paper.model.isu_parameters() == parse_config({}).model.isu_parameters()
    assert paper.design_space.L1 == (0.35, 0.60) and paper.design_space.n == (2, 5)


@pytest.mark.parametrize("raw, words", [
    ({"sampel": {}}, ["unknown key 'sampel'", "sample"]),
    ({"sample": {"n_sampels": 3}}, ["sample.n_sampels", "n_samples"]),
    ({"sample": {"n_samples": 0}}, ["sample.n_samples=0", "greater than 0"]),
    ({"sample": {"n_samples": -5}}, ["sample.n_samples=-5"]),
    ({"sample": {"n_samples": "many"}}, ["sample.n_samples='many'", "integer"]),
    ({"sample": {"method": "sobol"}}, ["sample.method='sobol'", "scipy-lhs"]),
    ({"design_space": {"L1": [0.6, 0.3]}}, ["design_space", "L1", "0.6", "below", "0.3"]),
    ({"fit": {"candidates": ["krig"]}}, ["fit.candidates.0='krig'", "kriging"]),
    ({"fit": {"criterion": "mae"}}, ["fit.criterion='mae'", "r2"]),
    ({"model": {"eos": "vdw"}}, ["model.eos='vdw'", "bb"]),
    ({"model": {"parameters": {"V_nii": 1e-3}}}, ["V_nii", "V_ni"]),
    ({"model": {"parameters": {"V_ni": -1}}}, ["V_ni=-1", "> 0"]),
    ({"study": {"L2_min_m": 0.2, "L2_max_m": 0.1}}, ["L2_min_m=0.2", "L2_max_m=0.1"]),
    ({"study": {"frequencies_Hz": [1, 0]}}, ["frequency 0", "> 0"]),
    ({"simulate": {"backend": "ray"}}, ["simulate.backend='ray'", "loky", "dask"]),
    ({"simulate": {"backend": "dask"}}, ["scheduler_address"]),
    ({"sensitivity": {"n_base": 1000}}, ["n_base=1000", "power of two"]),
    ({"optimize": {"selection": "f1_bound"}}, ["f1_bound", "bound"]),
])
def test_bad_config_one_line(raw, words):
    with pytest.raises(ConfigError) as e:
        parse_config(raw)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_overrides_and_missing_file(tmp_path):
    cfg = load_config("configs/smoke.yaml", overrides=["sample.n_samples=12", "run.name=other", "fit.cv_folds=4"])
    assert cfg.sample.n_samples == 12 and cfg.run.name == "other" and cfg.fit.cv_folds == 4
    with pytest.raises(ConfigError, match="expected section.key=value"):
        load_config("configs/smoke.yaml", overrides=["sample.n_samples"])
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("sample: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)


def test_lineage_tracks_only_upstream_sections():
    a = parse_config({})
    b = parse_config({"fit": {"cv_folds": 3}})
    c = parse_config({"simulate": {"n_jobs": 1, "batch_size": 3}})
    assert a.lineage_hash("simulate") == b.lineage_hash("simulate")
    assert a.lineage_hash("fit") != b.lineage_hash("fit")
    assert a.lineage_hash("simulate") == c.lineage_hash("simulate")  # parallel layout does not change results
    assert a.lineage_hash("sample") != parse_config({"sample": {"seed": 1}}).lineage_hash("sample")
