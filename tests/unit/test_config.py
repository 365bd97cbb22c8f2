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
    ({"fit": {"inputs": "area"}}, ["fit.inputs='area'", "features", "design"]),
    ({"optimize": {"restarts": 0}}, ["optimize.restarts=0", "greater than or equal to 1"]),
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


@pytest.mark.parametrize("text", ["", "\n", "# only a comment\n", "{}\n"])
def test_an_empty_config_file_is_refused(tmp_path, text):
    """A truncated file must not run the paper study on the built-in defaults."""
    f = tmp_path / "truncated.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_config(f)
    msg = str(e.value)
    assert "\n" not in msg and str(f) in msg and "empty" in msg and "run:" in msg


def test_a_config_holding_only_a_run_name_runs_on_the_defaults(tmp_path):
    f = tmp_path / "defaults.yaml"
    f.write_text("run:\n  name: my-defaults\n")
    cfg = load_config(f)
    assert cfg.run.name == "my-defaults"
    assert cfg.model_dump(exclude={"run"}) == parse_config({}).model_dump(exclude={"run"})


def test_ride_and_study_defaults_are_the_models_own():
    from pipeline.model.ride import RideSettings
    from pipeline.model.study import StudySettings

    assert parse_config({}).model.ride.settings() == RideSettings()
    study = parse_config({}).study.settings()
    assert study == StudySettings.grid([20.0, 70.0, 120.0], [1.0, 2.0, 3.0], 0.05)
    one = parse_config({}).study.settings(temperatures_C=[20.0], frequencies_Hz=[3.0], amplitude_m=0.2)
    assert [(c.temperature_C, c.frequency_Hz, c.amplitude_m) for c in one.conditions] == [(20.0, 3.0, 0.2)]
    assert one.robustness_weight == study.robustness_weight and one.rms_limit == study.rms_limit


def test_trajectories_section_replaces_the_report_keys():
    cfg = load_config("configs/paper.yaml")
    assert (cfg.trajectories.amplitude_m, cfg.trajectories.frequency_Hz) == (0.2, 3.0)
    assert cfg.trajectories.temperatures_C == [20.0, 120.0]
    with pytest.raises(ConfigError, match="report.trajectory_amplitude_m"):
        parse_config({"report": {"trajectory_amplitude_m": 0.2}})
    with pytest.raises(ConfigError, match="trajectories.amplitude_m=0"):
        parse_config({"trajectories": {"amplitude_m": 0}})
    a, b = parse_config({}), parse_config({"trajectories": {"frequency_Hz": 2.0}})
    assert a.lineage_hash("trajectories") != b.lineage_hash("trajectories")
    assert a.lineage_hash("report") != b.lineage_hash("report")
    assert a.lineage_hash("verify") == b.lineage_hash("verify")


def test_sample_lineage_includes_the_parameters_its_crank_length_uses():
    a, b = parse_config({}), parse_config({"model": {"parameters": {"x_static": -0.17}}})
    assert a.lineage_hash("sample") != b.lineage_hash("sample")
    assert a.lineage_hash("sample") == parse_config({"model": {"eos": "reference"}}).lineage_hash("sample")


def test_objective_names_come_from_the_problem():
    from pipeline.problems import problem_of
    from pipeline.stages.fit import fitted_responses

    cfg = parse_config({})
    assert cfg.problem == "isu-sine"
    assert fitted_responses(cfg.fit, problem_of(cfg)) == ("f1", "f2", "max_rms")
    assert parse_config({"optimize": {"selection": "f2_bound", "bound": 1.0}}).optimize.selection == "f2_bound"
    with pytest.raises(ConfigError, match="optimize.weights"):
        parse_config({"optimize": {"weights": [1.0]}})
    with pytest.raises(ConfigError, match="fit.responses: 'rms'.*allowed: f1, f2, max_rms"):
        parse_config({"fit": {"responses": ["f1", "rms"]}})
    with pytest.raises(ConfigError, match="optimize.selection='f3_bound': allowed knee, weighted, f1_bound, f2_bound"):
        parse_config({"optimize": {"selection": "f3_bound", "bound": 1.0}})
    with pytest.raises(ConfigError, match="audit.reference_point=.*one value per objective"):
        parse_config({"audit": {"reference_point": [1.0, 2.0, 3.0]}})


def test_unknown_problem_names_the_allowed_ones():
    with pytest.raises(ConfigError, match="problem='isu-cosine': allowed isu-sine"):
        parse_config({"problem": "isu-cosine"})
