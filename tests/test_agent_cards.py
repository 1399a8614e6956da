"""Every agent card's training command can be rerun from the repository as it is: it names only
committed files and currently registered ids, and an agent made in stages has one command that
runs them all (``terrainrun train --config FILE --stages`` of the training file with its stages)."""
from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from terrainrun.envs.registration import TASK_KWARGS

ROOT = Path(__file__).resolve().parents[1]
CARDS = sorted(ROOT.glob("agents/*/README.md"))
ENV_ID = re.compile(r"^(?:terrainrun:)?(terrainrun/\w+-v\d+)$")
COMMAND = re.compile(r"^(?:bash|terrainrun|\.venv/bin/terrainrun|python|\.venv/bin/python)\s")
INPUTS = ("--config", "--init-from", "--resume", "--solid", "--granular", "--crossing", "--ship")


def _repo_files() -> set[str]:
    """The repository's files: tracked, or new and not ignored (what a commit would hold; a clean
    checkout has no others). Ignored outputs (runs/) and paths outside the repository are not."""
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, text=True, cwd=ROOT)
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    return {f for f in out.stdout.splitlines() if (ROOT / f).exists()}


def _in_repo(path: str, files: set[str]) -> bool:
    """A committed file, or a directory holding committed files."""
    path = path.rstrip("/")
    return path in files or any(f.startswith(path + "/") for f in files)


def _training_section(text: str) -> str:
    m = re.search(r"^## Training\n(.*?)(?=^## )", text, re.S | re.M)
    assert m, "the card has no Training section"
    return m.group(1)


def _commands(section: str) -> list[str]:
    return [span for span in re.findall(r"`([^`]+)`", section) if COMMAND.match(span)]


def _check_tokens(tokens: list[str], files: set[str], where: str, produced: tuple[str, ...] = ()) -> None:
    for k, tok in enumerate(tokens):
        value = tok.split("=", 1)[1] if tok.startswith("--") and "=" in tok else tok
        assert not value.startswith("/") and "/tmp" not in value, f"{where}: {tok!r} is outside the repository"
        m = ENV_ID.match(value)
        if m:
            assert m.group(1) in TASK_KWARGS, f"{where}: {value!r} is not a current id ({', '.join(TASK_KWARGS)})"
            gym.spec(m.group(1))                       # registered, not deprecated
            continue
        is_input = k > 0 and tokens[k - 1] in INPUTS
        looks_like_path = "/" in value or value.endswith((".yaml", ".yml", ".sh", ".py", ".zip", ".pkl"))
        if (is_input or (looks_like_path and k > 0 and tokens[k - 1] != "--out")) and not value.startswith("<"):
            if value.isupper():                        # a placeholder such as RUN in prose
                continue
            assert ".." not in Path(value).parts, f"{where}: {value!r} leaves the repository"
            assert _in_repo(value, files) or value.startswith(produced), \
                f"{where}: {value!r} is not a committed file (git ls-files) nor made by an earlier command"


@pytest.mark.parametrize("card", CARDS, ids=[c.parent.name for c in CARDS])
def test_card_commands_name_committed_files_and_current_ids(card):
    from terrainrun.cli.main import build_parser

    files = _repo_files()
    section = _training_section(card.read_text())
    assert "/tmp" not in section, f"{card}: its Training section names /tmp"
    m = re.search(r"^\* command: `([^`]+)`", section, re.M)
    assert m, f"{card}: no '* command: `...`' line in its Training section"
    command = shlex.split(m.group(1))
    assert command[0] == "terrainrun", command
    build_parser().parse_args(command[1:])             # every option exists; --env only takes current ids
    for cmd in _commands(section):
        _check_tokens(shlex.split(cmd), files, f"{card.parent.name}: `{cmd}`")


@pytest.mark.parametrize("card", CARDS, ids=[c.parent.name for c in CARDS])
def test_card_training_section_is_the_generated_one(card):
    """The cards' Training sections are what the card generator writes from the agent's files
    (``rewrite_training_section`` regenerates them without running an episode)."""
    from terrainrun.cli.evaluate import command_block
    from terrainrun.training.card import training_lines

    env_id = next(k for k in yaml.safe_load((card.parent / "config.yaml").read_text()) if k in TASK_KWARGS)
    text = card.read_text()
    lines = training_lines(card.parent, env_id, block_of=command_block)
    assert text[:text.index("\n## Evaluation") + 1] == "\n".join(lines) + "\n"


def test_the_multiterrain_card_runs_the_stages_that_made_the_agent(monkeypatch, capsys):
    """The card's command is the stages of configs/ppo/multiterrain.yaml; their dry run names only
    committed inputs or what an earlier stage makes, in the order, with the seeds and the models
    each passes on of docs/training.md, and the last stage trains the shipped agent's block."""
    from terrainrun.cli.main import build_parser, main
    from terrainrun.training.config import validate_block
    from terrainrun.training.stages import load_stages

    env_id = "terrainrun/LizardMultiTerrain-v5"
    section = _training_section((ROOT / "agents/LizardMultiTerrain-v5/README.md").read_text())
    command = shlex.split(re.search(r"^\* command: `([^`]+)`", section, re.M).group(1))
    assert command == ["terrainrun", "train", "--config", "configs/ppo/multiterrain.yaml", "--stages"]
    monkeypatch.chdir(ROOT)
    out = "runs/card-check"                          # a dry run: nothing is written there
    assert main([*command[1:], "--dry-run", "--out", out]) == 0
    lines = capsys.readouterr().out.splitlines()
    files, produced = _repo_files(), []
    runs = [line.split(": to run: ", 1)[1] for line in lines if line.startswith("stage ") and ": to run: " in line]
    assert len(runs) == 7
    for line in runs:
        cmd = shlex.split(line)
        build_parser().parse_args(cmd[1:])
        _check_tokens(cmd, files, f"multiterrain.yaml: {line}", tuple(produced))
        produced.append(out + "/")
    family = load_stages(ROOT / "configs/ppo/multiterrain.yaml")
    assert [(s.name, s.seed, s.passes_on) for s in family.sequence()] == [
        ("student", 2, "final"), ("crossing", 59, "final"), ("edge", 67, "best"), ("all", 73, "final"),
        ("speed", 91, "checkpoint_500000"), ("wide", 95, "checkpoint_200000"), ("wide_edge", 97, "final")]
    assert all(s.init_from == "previous" for s in family.sequence()[1:])
    shipped = yaml.safe_load((ROOT / "agents/LizardMultiTerrain-v5/config.yaml").read_text())
    assert family.sequence()[-1].block == validate_block(env_id, shipped[env_id], "agent")
    assert family.sequence()[-1].seed == shipped["seed"]


def test_card_of_an_agent_trained_in_stages_names_its_stages_command(tmp_path, monkeypatch):
    """The card generator: a fine-tuned agent's command is its stages' command where a training
    file has stages for its id, else it says that none is committed (never the temporary paths it
    was trained from)."""
    import json

    from terrainrun.cli.evaluate import command_block
    from terrainrun.training import card

    agent = tmp_path / "LizardMultiTerrain-v5"
    agent.mkdir()
    (agent / "config.yaml").write_text((ROOT / "agents/LizardMultiTerrain-v5/config.yaml").read_text())
    meta = {"command": [".venv/bin/terrainrun", "train", "--env", "terrainrun/LizardMultiTerrain-v5",
                        "--init-from", "/tmp/x/LizardMultiTerrain-v5", "--out", "/tmp/y"],
            "init_from": "/tmp/x/LizardMultiTerrain-v5", "git_commit": "abc", "seed": 3}
    (agent / "training_meta.json").write_text(json.dumps(meta))
    text = "\n".join(card.training_lines(agent, "terrainrun/LizardMultiTerrain-v5", block_of=command_block))
    assert "* command: `terrainrun train --config configs/ppo/multiterrain.yaml --stages`" in text
    monkeypatch.setattr(card, "STAGES_CONFIGS", "configs/no-such-dir")
    text = "\n".join(card.training_lines(agent, "terrainrun/LizardMultiTerrain-v5", block_of=command_block))
    assert "* command: none committed" in text and "--stages" not in text


def test_card_of_a_relabeled_agent_restates_its_command_on_the_current_id(tmp_path):
    """A v3 run relabeled to v5: the command names the current id, drops the temporary --out, adds
    the env keyword its relabeling recorded, and says the weights came from the old run."""
    import json

    from terrainrun.cli.evaluate import command_block
    from terrainrun.training.card import training_lines

    agent = tmp_path / "LizardGranular-v5"
    agent.mkdir()
    (agent / "config.yaml").write_text((ROOT / "agents/LizardGranular-v5/config.yaml").read_text())
    meta = json.loads((ROOT / "agents/LizardGranular-v5/training_meta.json").read_text())
    (agent / "training_meta.json").write_text(json.dumps(meta))
    lines = training_lines(agent, "terrainrun/LizardGranular-v5", block_of=command_block)
    line = next(x for x in lines if x.startswith("* command:"))
    assert line.startswith("* command: `terrainrun train --env terrainrun/LizardGranular-v5 --env-kwargs"
                           " morphology_size_correlation=0.0 --n-envs 2 --seed 11`")
    assert "with the training block of its config.yaml" in line
    assert "not this command's output" in line and "`terrainrun/LizardGranular-v3`" in line
    assert "/tmp" not in line
