"""The study's configuration: YAML, one section per stage, validated once here.

Everything downstream receives typed sections; nothing else reads YAML. A
bad value raises :class:`ConfigError` with one line naming the key, the value
and what is allowed; the CLI prints it and exits with code 2.

The stages' sections are in :mod:`pipeline.sections`; the sections of the problem the config names
(top-level key ``problem``, :mod:`pipeline.problems`) are the problem's own
(the ISU's: :mod:`pipeline.problems.isu.config`), joined to these into one
validated :class:`Config` per problem.
"""
from __future__ import annotations

import copy
import difflib
import functools
import hashlib
import json
from pathlib import Path

from pydantic import BaseModel, PrivateAttr, ValidationError, create_model

from . import graph, yamlio
from .problems import DEFAULT_PROBLEM, PROBLEMS, problem_class
from .moo.selection import selection_names
from .sections import (AuditSection, FitSection, OptimizeSection, RefineSection, ReplicatesSection, ReportSection,
                       RunSection, SampleSection, Section, SensitivitySection, SimulateSection, VerifySection)

__all__ = ["Config", "ConfigError", "config_model", "load_config", "parse_config", "apply_overrides", "Section",
           "RunSection", "SampleSection", "SimulateSection", "FitSection", "SensitivitySection", "OptimizeSection",
           "RefineSection", "VerifySection", "AuditSection", "ReportSection", "ReplicatesSection"]

#: The stages ``isu run`` / ``make all`` run, in order (the on-demand ``audit`` is not among them).
STAGES = graph.default_stages()

#: Config keys the outputs of each stage depend on (its lineage, from the graph): a stage refuses
#: inputs whose lineage differs from the current config's.
LINEAGE = {name: graph.lineage_params(name) for name in graph.stage_names()}


def code_digest(stage: str, problem: str = DEFAULT_PROBLEM) -> str:
    """Hash of the package sources the outputs of ``stage`` depend on (:func:`pipeline.graph.code_globs`;
    ``@code`` is the problem's own, its class's ``CODE``)."""
    root = Path(__file__).parent
    cls = problem_class(problem)
    own = {"@code": cls.CODE, "@report": getattr(cls, "REPORT_CODE", ())}
    globs = [g for pattern in graph.code_globs(stage) for g in own.get(pattern, (pattern,))]
    paths = {p for pattern in globs for p in root.glob(pattern) if p.is_file() and "__pycache__" not in p.parts}
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class ConfigError(ValueError):
    """A configuration value that is not allowed (one line, names key, value and what is allowed)."""


class Config(Section):
    """The stages' sections; :func:`config_model` adds those of the problem ``problem`` names."""

    problem: str = DEFAULT_PROBLEM  # the problem studied (pipeline.problems): isu-sine, the paper's study
    run: RunSection = RunSection()
    sample: SampleSection = SampleSection()
    simulate: SimulateSection = SimulateSection()
    fit: FitSection = FitSection()
    sensitivity: SensitivitySection = SensitivitySection()
    optimize: OptimizeSection = OptimizeSection()
    refine: RefineSection = RefineSection()
    verify: VerifySection = VerifySection()
    audit: AuditSection = AuditSection()
    report: ReportSection = ReportSection()
    replicates: ReplicatesSection = ReplicatesSection()
    _notes: tuple = PrivateAttr(default=())  # what parse_config changed, for the CLI to say (n_jobs capped)

    @property
    def notes(self) -> tuple[str, ...]:
        """One line per setting :func:`parse_config` changed (``n_jobs`` above the cores)."""
        return self._notes

    def lineage_hash(self, stage: str) -> str:
        """Hash of the config keys and the code the outputs of ``stage`` depend on (:data:`LINEAGE`)."""
        full = self.model_dump(mode="json")
        own = problem_class(self.problem).LINEAGE
        keys = [k for key in LINEAGE[stage] for k in (own.get(key, ()) if key.startswith("@") else (key,))]
        picked = {}
        for key in ("problem", *keys):
            node = full
            for part in key.split("."):
                node = node.get(part) if isinstance(node, dict) else None
            if node is not None or key in full:  # a key of another problem's sections is not this one's lineage
                picked[key] = node
        picked["code"] = code_digest(stage, self.problem)
        return hashlib.sha256(json.dumps(picked, sort_keys=True).encode()).hexdigest()[:16]

    def digest(self) -> str:
        # Optional sections left out and the default problem keep the digest a config had before they existed.
        dump = self.model_dump(mode="json")
        for key in [k for k, v in dump.items() if v is None]:
            dump.pop(key)
        if dump.get("run", {}).get("companion", 0) is None:
            dump["run"].pop("companion")
        if dump.get("problem") == DEFAULT_PROBLEM:
            dump.pop("problem")
        return hashlib.sha256(json.dumps(dump, sort_keys=True).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def config_model(problem: str = DEFAULT_PROBLEM) -> type:
    """The :class:`Config` of ``problem``: the stages' sections and the problem's (``SECTIONS`` of its class)."""
    cls = problem_class(problem)
    fields = {name: (typ, default) for name, (typ, default) in cls.SECTIONS.items()}
    name = f"Config_{problem.replace('-', '_')}"
    model = create_model(name, __base__=Config, __module__=__name__, **fields)
    globals()[name] = model  # so that a config pickles (workers receive it)
    return model


def __getattr__(name):
    """``Config_<problem>`` on first use (an unpickling worker looks it up here)."""
    for problem in PROBLEMS:
        if name == f"Config_{problem.replace('-', '_')}":
            return config_model(problem)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_against_problem(cfg) -> None:
    """The stage settings that name responses or objectives, against the problem's (ValueError, one line)."""
    cls = problem_class(cfg.problem)
    responses, objectives = tuple(cls.RESPONSE_NAMES), tuple(cls.OBJECTIVE_NAMES)
    for name in cfg.fit.responses or ():
        if name not in responses:
            raise ConfigError(f"config error: fit.responses: {name!r} is not a response of problem {cfg.problem!r}; "
                              f"allowed: {', '.join(responses)}")
    if cfg.fit.responses is not None and len(set(cfg.fit.responses)) != len(cfg.fit.responses):
        raise ConfigError(f"config error: fit.responses={cfg.fit.responses!r}: each response once")
    rules = selection_names(objectives)
    if cfg.optimize.selection not in rules:
        raise ConfigError(f"config error: optimize.selection={cfg.optimize.selection!r}: allowed {', '.join(rules)}")
    w = cfg.optimize.weights
    if w is not None and (len(w) != len(objectives) or any(not x >= 0 for x in w)):
        raise ConfigError(f"config error: optimize.weights={list(w)!r}: need {len(objectives)} weights >= 0, one per "
                          f"objective ({', '.join(objectives)})")
    ref = cfg.audit.reference_point
    if ref is not None and len(ref) != len(objectives):
        raise ConfigError(f"config error: audit.reference_point={list(ref)!r}: need one value per objective "
                          f"({', '.join(objectives)})")
    for name in objectives:
        if not hasattr(cfg.refine, f"tol_{name}"):
            raise ConfigError(f"config error: refine has no tolerance tol_{name} for objective {name!r} of problem "
                              f"{cfg.problem!r}")


def _format_error(err: ValidationError, raw: dict, model=None) -> str:
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    node = raw
    value = "<missing>"
    try:
        for p in e["loc"]:
            node = node[p]
        value = node
    except (KeyError, IndexError, TypeError):
        pass
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        section_fields = _fields_at(e["loc"][:-1], model)
        close = difflib.get_close_matches(str(e["loc"][-1]), section_fields, n=3)
        hint = f"did you mean {', '.join(close)}?" if close else f"allowed keys: {', '.join(section_fields)}"
        return f"config error: unknown key {loc!r}; {hint}"
    if isinstance(value, dict):  # a check across keys: the message names them
        return f"config error: {loc}: {msg}"
    return f"config error: {loc}={value!r}: {msg}"


def _fields_at(loc, model=None):
    model = model or config_model(DEFAULT_PROBLEM)
    for part in loc:
        ann = model.model_fields.get(part)
        if ann is None or not isinstance(ann.annotation, type) or not issubclass(ann.annotation, BaseModel):
            return []
        model = ann.annotation
    return list(model.model_fields)


def apply_overrides(raw: dict, overrides) -> dict:
    """Apply ``section.key=value`` overrides (value parsed as YAML)."""
    raw = copy.deepcopy(raw)
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected section.key=value")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        node = raw
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {p!r} is not a section")
        try:
            node[parts[-1]] = yamlio.load(value)
        except yamlio.YAMLInputError as e:
            raise ConfigError(f"--set {item!r}: the value is not valid YAML ({e})") from None
    return raw


def parse_config(raw: dict, default_name: str = "run") -> Config:
    """Validate a config mapping; raises ConfigError with one line."""
    if not isinstance(raw, dict):
        raise ConfigError("config error: the file must hold a mapping of sections")
    problem = raw.get("problem", DEFAULT_PROBLEM)
    if problem not in PROBLEMS:
        raise ConfigError(f"config error: problem={problem!r}: allowed {', '.join(PROBLEMS)}")
    model = config_model(problem)
    try:
        cfg = model.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(_format_error(err, raw, model)) from None
    _check_against_problem(cfg)
    if cfg.run.name is None:
        if cfg.run.companion == default_name:
            raise ConfigError(f"config error: run.companion={default_name!r} names this run itself; "
                              "allowed: another study's run folder under data_dir, or null")
        cfg = cfg.model_copy(update={"run": cfg.run.model_copy(update={"name": default_name})})
    return _cap_jobs(cfg)


#: Sections whose ``n_jobs`` starts that many worker processes (each holds the model: about 135 MB).
JOB_SECTIONS = ("simulate", "fit", "refine", "audit")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _cap_jobs(cfg: Config) -> Config:
    """``cfg`` with every ``n_jobs`` above :func:`available_cores` set to it, and a note of each in ``notes``."""
    cores, update, notes = available_cores(), {}, []
    for name in JOB_SECTIONS:
        section = getattr(cfg, name)
        if section.n_jobs > cores:
            update[name] = section.model_copy(update={"n_jobs": cores})
            notes.append(f"note: {name}.n_jobs={section.n_jobs} capped at the {cores} cores of this machine "
                         "(more workers than cores only add memory, about 135 MB each)")
    if update:
        cfg = cfg.model_copy(update=update)
        cfg._notes = tuple(notes)
    return cfg


def load_config(path, overrides=()) -> Config:
    """Read, override and validate a YAML config file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config error: file {str(path)!r} not found")
    try:
        raw = yamlio.load(path.read_text())
    except yamlio.YAMLInputError as e:
        raise ConfigError(f"config error: {path} is not valid YAML: {e}") from None
    if raw is None or raw == {}:  # a truncated file must not run the paper study on the defaults
        raise ConfigError(f"config error: {path} is empty; a config that wants the built-in defaults says so "
                          "with at least `run: {name: ...}`")
    raw = apply_overrides(raw, overrides)
    return parse_config(raw, default_name=path.stem)
