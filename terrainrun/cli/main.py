"""``terrainrun`` command line: one subcommand per job."""
from __future__ import annotations

import argparse
import sys

from terrainrun.cli import bench as bench_cmd
from terrainrun.cli import distill as distill_cmd
from terrainrun.cli import evaluate as evaluate_cmd
from terrainrun.cli import experiment as experiment_cmd
from terrainrun.cli import gait_search as gait_search_cmd
from terrainrun.cli import help as help_format
from terrainrun.cli import manifest as manifest_cmd
from terrainrun.cli import play as play_cmd
from terrainrun.cli import report as report_cmd
from terrainrun.cli import rollout as rollout_cmd
from terrainrun.cli import sweep as sweep_cmd
from terrainrun.cli import train as train_cmd
from terrainrun.cli import validate as validate_cmd

SUBCOMMANDS = {"rollout": rollout_cmd, "train": train_cmd, "play": play_cmd, "bench": bench_cmd,
               "validate": validate_cmd, "report": report_cmd, "evaluate": evaluate_cmd,
               "gait-search": gait_search_cmd, "experiment": experiment_cmd,
               "sweep": sweep_cmd, "manifest": manifest_cmd, "distill": distill_cmd}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="terrainrun", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for module in SUBCOMMANDS.values():
        module.add_parser(sub)
    help_format.apply(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"terrainrun {args.command}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError) as err:  # ConfigError, CheckpointError, RunLockedError
        print(f"terrainrun {args.command}: error: {one_line(str(err))}", file=sys.stderr)
        return 2
    except OSError as err:                     # FileNotFoundError, PermissionError, disk full, ...
        print(f"terrainrun {args.command}: error: {os_error_line(err)}", file=sys.stderr)
        return 2


def one_line(message: str) -> str:
    """Errors reach the user as one line (MuJoCo and YAML messages span several)."""
    return " ".join(part.strip() for part in message.splitlines() if part.strip())


def os_error_line(err: OSError) -> str:
    """One line naming the path and the reason ("No space left on device: 'runs/x'")."""
    if err.filename is None or not err.strerror:
        return str(err) or type(err).__name__
    path = repr(str(err.filename)) + (f" -> {str(err.filename2)!r}" if err.filename2 else "")
    return f"{err.strerror}: {path}"


if __name__ == "__main__":
    sys.exit(main())
