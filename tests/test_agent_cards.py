"""Every agent card's training command can be rerun from the repository as it is: it names only
committed files and currently registered ids, and an agent made in stages has one committed
file that runs them all (configs/stages/<EnvName>.sh)."""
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
    if command[0] == "bash":
        assert len(command) == 2 and command[1].startswith("configs/stages/"), command
    else:
        assert command[0] == "terrainrun", command
        build_parser().parse_args(command[1:])         # every option exists; --env only takes current ids
    for cmd in _commands(section):
        _check_tokens(shlex.split(cmd), files, f"{card.parent.name}: `{cmd}`")


@pytest.mark.parametrize("card", CARDS, ids=[c.parent.name for c in CARDS])
def test_card_training_section_is_the_generated_one(card):
    """The cards' Training sections are what the card generator writes from the agent's files
    (``rewrite_training_section`` regenerates them without running an episode)."""
    from terrainrun.cli.evaluate import training_lines

    env_id = next(k for k in yaml.safe_load((card.parent / "config.yaml").read_text()) if k in TASK_KWARGS)
    text = card.read_text()
    assert text[:text.index("\n## Evaluation") + 1] == "\n".join(training_lines(card.parent, env_id)) + "\n"


def _stage_commands(script: Path) -> list[list[str]]:
    out = subprocess.run(["bash", str(script), "--dry-run"], capture_output=True, text=True, timeout=60, cwd="/")
    assert out.returncode == 0, out.stderr
    return [shlex.split(line) for line in out.stdout.splitlines() if line.startswith("terrainrun ")]


def test_stage_files_parse_and_chain_from_committed_files():
    """Each stage file parses (bash -n), and its dry run's commands are valid CLI calls on
    current ids whose inputs are committed or made by an earlier command of the file."""
    from terrainrun.cli.main import build_parser
    from terrainrun.training.config import load_config

    files = _repo_files()
    scripts = sorted(ROOT.glob("configs/stages/*.sh"))
    assert scripts
    for script in scripts:
        assert str(script.relative_to(ROOT)) in files
        syntax = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
        assert syntax.returncode == 0, syntax.stderr
        produced: list[str] = []
        for cmd in _stage_commands(script):
            args = build_parser().parse_args(cmd[1:])
            _check_tokens(cmd, files, f"{script.name}: {' '.join(cmd)}", tuple(produced))
            if getattr(args, "config", None) and getattr(args, "env", None):
                load_config(ROOT / args.config, args.env)       # the config has a block for the id
            if getattr(args, "out", None):
                produced.append(args.out.rstrip("/") + "/")


def test_multiterrain_stages_are_the_shipped_agents():
    """The stages of docs/training.md in order, with their seeds and the model each passes on, and
    the last stage trains the shipped agent's training block."""
    from terrainrun.cli.evaluate import command_block
    from terrainrun.training.config import validate_block

    env_id = "terrainrun/LizardMultiTerrain-v5"
    cmds = _stage_commands(ROOT / "configs/stages/LizardMultiTerrain-v5.sh")
    assert cmds[0][:2] == ["terrainrun", "distill"] and "--seed" in cmds[0]
    assert cmds[0][cmds[0].index("--seed") + 1] == "2" and cmds[0][cmds[0].index("--env") + 1] == env_id
    trains = [c for c in cmds if c[1] == "train"]
    stages = [(Path(c[c.index("--config") + 1]).name, c[c.index("--seed") + 1]) for c in trains]
    assert stages == [("multiterrain_crossing.yaml", "59"), ("multiterrain_edge.yaml", "67"),
                      ("multiterrain_all.yaml", "73"), ("multiterrain_speed.yaml", "91"),
                      ("multiterrain_wide.yaml", "95"), ("multiterrain_wide_edge.yaml", "97")]
    assert all(c[c.index("--n-envs") + 1] == "2" and c[c.index("--env") + 1] == env_id for c in trains)
    ships = [c[c.index("--which") + 1] for c in cmds if c[1] == "evaluate"]
    assert ships == ["final", "final", "best", "final", "checkpoint_500000", "checkpoint_200000", "final"]
    for c in trains:                 # each stage starts from the agent the one before shipped
        before = cmds[cmds.index(c) - 1]
        assert before[1] == "evaluate"
        assert c[c.index("--init-from") + 1].startswith(before[before.index("--out") + 1] + "/")
    shipped = yaml.safe_load((ROOT / "agents/LizardMultiTerrain-v5/config.yaml").read_text())[env_id]
    assert command_block(trains[-1], env_id) == validate_block(env_id, shipped, "agent")


def test_card_of_an_agent_trained_in_stages_names_its_stage_file(tmp_path, monkeypatch):
    """The card generator: a fine-tuned agent's command is its stage file where one exists, else
    it says that none is committed (never the temporary paths it was trained from)."""
    import json

    from terrainrun.cli import evaluate

    agent = tmp_path / "LizardMultiTerrain-v5"
    agent.mkdir()
    (agent / "config.yaml").write_text((ROOT / "agents/LizardMultiTerrain-v5/config.yaml").read_text())
    meta = {"command": [".venv/bin/terrainrun", "train", "--env", "terrainrun/LizardMultiTerrain-v5",
                        "--init-from", "/tmp/x/LizardMultiTerrain-v5", "--out", "/tmp/y"],
            "init_from": "/tmp/x/LizardMultiTerrain-v5", "git_commit": "abc", "seed": 3}
    (agent / "training_meta.json").write_text(json.dumps(meta))
    text = "\n".join(evaluate.training_lines(agent, "terrainrun/LizardMultiTerrain-v5"))
    assert "* command: `bash configs/stages/LizardMultiTerrain-v5.sh`" in text
    monkeypatch.setattr(evaluate, "STAGES_DIR", "configs/no-such-dir")
    text = "\n".join(evaluate.training_lines(agent, "terrainrun/LizardMultiTerrain-v5"))
    assert "* command: none committed" in text and "`bash" not in text


def test_card_of_a_relabeled_agent_restates_its_command_on_the_current_id(tmp_path):
    """A v3 run relabeled to v5: the command names the current id, drops the temporary --out, adds
    the env keyword its relabeling recorded, and says the weights came from the old run."""
    import json

    from terrainrun.cli.evaluate import training_lines

    agent = tmp_path / "LizardGranular-v5"
    agent.mkdir()
    (agent / "config.yaml").write_text((ROOT / "agents/LizardGranular-v5/config.yaml").read_text())
    meta = json.loads((ROOT / "agents/LizardGranular-v5/training_meta.json").read_text())
    (agent / "training_meta.json").write_text(json.dumps(meta))
    line = next(x for x in training_lines(agent, "terrainrun/LizardGranular-v5") if x.startswith("* command:"))
    assert line.startswith("* command: `terrainrun train --env terrainrun/LizardGranular-v5 --env-kwargs"
                           " morphology_size_correlation=0.0 --n-envs 2 --seed 11`")
    assert "with the training block of its config.yaml" in line
    assert "not this command's output" in line and "`terrainrun/LizardGranular-v3`" in line
    assert "/tmp" not in line
