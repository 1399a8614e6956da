"""An agent directory laid out as an RL Zoo run, so that ``python -m rl_zoo3.enjoy`` runs it::

    python -m terrainrun.training.zoo agents/LizardSolid-v5 --folder logs
    python -m rl_zoo3.enjoy --algo ppo --env terrainrun/LizardSolid-v5 --gym-packages terrainrun -f logs

Zoo's run is ``<folder>/ppo/<name>_<n>/`` (``name``: the env id with ``/`` as ``-``, Zoo's
``EnvironmentName``) holding ``<name>.zip`` (the model) and ``<name>/`` with ``vecnormalize.pkl``
and ``config.yml``, the hyperparameters, from which enjoy takes ``normalize`` and ``env_kwargs``
(``training.config.zoo_hyperparameters`` of the agent's ``config.yaml``). The agent's files are
checked, against its manifest too, before they are copied; each call takes the next run number,
as Zoo's own train does, which is the run enjoy loads by default (``--exp-id 0``: the latest).
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import yaml

ALGO = "ppo"


def zoo_name(env_id: str) -> str:
    """Zoo's name of an env id in paths (``huggingface_sb3.EnvironmentName``)."""
    return env_id.replace("/", "-")


def lay_out(agent_dir: str | Path, folder: str | Path, log=None) -> Path:
    """Copy an agent directory into ``folder`` as a new RL Zoo run; returns the run directory."""
    from terrainrun.training.agents import inspect_agent
    from terrainrun.training.config import zoo_hyperparameters
    from terrainrun.training.train import new_run_dir

    files = inspect_agent(agent_dir, log)
    name = zoo_name(files.env_id)
    run = new_run_dir(Path(folder), name, ALGO)          # <folder>/ppo/<name>_<n>, Zoo's numbering
    params = run / name
    params.mkdir()
    shutil.copyfile(files.model, run / f"{name}.zip")
    if files.vecnormalize is not None:
        shutil.copyfile(files.vecnormalize, params / "vecnormalize.pkl")
    (params / "config.yml").write_text(yaml.safe_dump(zoo_hyperparameters(files.block), sort_keys=True))
    return run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m terrainrun.training.zoo", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("agent", help="agent directory (model.zip, vecnormalize.pkl, config.yaml),"
                   " e.g. agents/LizardSolid-v5")
    p.add_argument("--folder", default="logs", help="RL Zoo log folder, enjoy's -f (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        run = lay_out(args.agent, args.folder)
    except (ValueError, RuntimeError, OSError) as err:      # ConfigError, CheckpointError, missing files
        print(f"terrainrun.training.zoo: error: {err}", file=sys.stderr)
        return 2
    print(run)
    return 0


if __name__ == "__main__":
    sys.exit(main())
