"""Command line: ``isu <stage> | run | replicates --config FILE`` for the pipeline, and the model
commands the problems add (the ISU's ``isu evaluate | curves | damper | ride-limit`` for one design:
:mod:`pipeline.problems.isu.cli`).

All output is in SI units (temperatures in degC). ``--json`` prints one JSON
document on stdout and nothing else. Bad input prints one line naming the
argument, the value and what is allowed, and exits with code 2.
"""
from __future__ import annotations

import argparse
import re
import sys

from . import graph
from .cli_values import UsageError
from .config import ConfigError, load_config
from .problems import problem_commands

EXIT_USAGE = 2
EXIT_STAGE = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _load_stage_config(args):
    """The config of a pipeline command, its notes (n_jobs capped) said on stderr."""
    cfg = load_config(args.config, args.set or ())
    for note in cfg.notes:
        print(f"isu: {note}", file=sys.stderr)
    return cfg


def cmd_stage(args):
    from .runner import run_stage

    cfg = _load_stage_config(args)
    run_stage(args.command, cfg, log=lambda s: print(s, file=sys.stderr, flush=True),
              skip_current=args.skip_current)
    return 0


def cmd_run(args):
    from .runner import run_all

    cfg = _load_stage_config(args)
    folder = run_all(cfg, force=args.force, log=lambda s: print(s, file=sys.stderr, flush=True))
    print(folder.path)
    return 0


def cmd_replicates(args):
    from .replicates import replicates

    cfg = _load_stage_config(args)
    table = replicates(args.config, args.set or (), log=lambda s: print(s, file=sys.stderr, flush=True))
    print(f"{cfg.run.data_dir}/{cfg.run.name}/replicates.csv ({len(table)} seeds)")
    return 0


# -- parser ------------------------------------------------------------------

VALUE_OPTIONS = ("--points", "--velocity", "--temperature", "--frequency", "--amplitude", "--speed", "--seeds",
                 "--limit", "--speeds")


def _join_negative_values(argv):
    """Let ``--points -0.12,0.1`` work like ``--points=-0.12,0.1``."""
    out = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in VALUE_OPTIONS and i + 1 < len(argv) and re.match(r"^-\.?\d", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def build_parser():
    p = _Parser(prog="isu", description="Hydropneumatic in-arm suspension unit: model and robust-design pipeline "
                                        "(Sun, Chang, Kim, Appl. Sci. 2025, 15, 6789).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add_commands in problem_commands():  # the model commands of the problems (the ISU's: evaluate ...)
        add_commands(sub)
    for stage in graph.stage_names():
        s = sub.add_parser(stage, help=f"run the {stage} stage")
        s.add_argument("--config", required=True)
        s.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a config key")
        s.add_argument("--skip-current", action="store_true",
                       help="do nothing if the stage's outputs match the config and the code (used by make)")
        s.set_defaults(func=cmd_stage)
    r = sub.add_parser("run", help="run every stage in order (skips stages that are up to date)")
    r.add_argument("--config", required=True)
    r.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    r.add_argument("--force", action="store_true", help="rerun every stage")
    r.set_defaults(func=cmd_run)
    q = sub.add_parser("replicates", help="the study on each of replicates.seeds (run folders <name>-seed<k>), "
                                          "and the spread of its recommendation (not part of run)")
    q.add_argument("--config", required=True)
    q.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    q.set_defaults(func=cmd_replicates)
    return p


def _remedy(message, args):
    """An artifact error's message with the config it was run with in place of ``CONFIG``."""
    config = getattr(args, "config", None)
    return message.replace("--config CONFIG", f"--config {config}") if config else message


def _write_error(e: OSError) -> str:
    """One line for a file the pipeline could not write (a read-only or full run folder, a missing one)."""
    import errno

    where = e.filename or "the run folder"
    verb = "write" if e.errno in (errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EDQUOT,
                                  errno.ENOTDIR, errno.EEXIST) else "read or write"
    return (f"cannot {verb} {where}: {e.strerror or e} (errno {e.errno}); check that the run folder can be written "
            "(permissions, free space) or choose another one with `--set run.data_dir=...`")


def _on_sigterm(signum, frame):
    raise KeyboardInterrupt  # the same path as Ctrl-C: workers stopped, finished batches kept


def main(argv=None):
    import signal

    from .artifacts import ArtifactError
    from .stages import StageError

    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    args = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UsageError as e:
        print(f"isu: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ConfigError as e:
        print(f"isu: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (ArtifactError, StageError) as e:
        print(f"isu: {_remedy(str(e), args)}", file=sys.stderr)
        return EXIT_STAGE
    except OSError as e:
        print(f"isu: {_write_error(e)}", file=sys.stderr)
        return EXIT_STAGE
    except KeyboardInterrupt:
        from .workers import stop_workers

        stop_workers()
        print("isu: interrupted; finished batches are kept, rerun the same command to resume", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
