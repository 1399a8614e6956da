"""The agent card (``<agent>/README.md``): its training command, where the shipped weights came
from, its evaluation and how to load it (``terrainrun evaluate --write-readme``).

The command a card names is the recorded ``train`` / ``distill`` command restated for the current
id and the committed files (:func:`current_command`; an agent made in stages: ``terrainrun train
--config FILE --stages`` of the training file in ``configs/ppo`` with its stages), and the card
says whether it trains the agent's own training block. What training block a command line trains
with is the command line's to say: the functions that compare take ``block_of(command, env_id)
-> block`` (``terrainrun.cli.evaluate`` passes its ``command_block``, which parses the command as
``terrainrun train`` / ``distill`` do).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import yaml

from terrainrun.envs.registration import ENV_IDS, task_kwargs
from terrainrun.training.agents import loading_snippet
from terrainrun.training.config import load_yaml_mapping, validate_block
from terrainrun.training.stages import DEFAULT_TEACHERS, stages_command
from terrainrun.versions import package_versions

BlockOf = Callable[[list, str], dict]    # (a current_command, env id) -> the training block it trains with
# An agent made in several stages (fine-tuned from another agent) has one command that runs all
# of them on the current id: the stages of the training file in STAGES_CONFIGS that has stages for
# its id (training.stages.stages_command; its card's command).
STAGES_CONFIGS = "configs/ppo"
# options of `terrainrun train` / `distill` whose value is an input file or directory
PATH_OPTIONS = ("--config", "--init-from", "--resume", "--solid", "--granular", "--crossing")


def repo_root() -> Path:
    """The repository this terrainrun runs from (the cards' commands are relative to it)."""
    return Path(__file__).resolve().parents[2]


def stages_of(env_id: str) -> str | None:
    """``terrainrun train --config <STAGES_CONFIGS>/<file> --stages`` for the committed training
    file with stages for ``env_id``, else None."""
    return stages_command(env_id, repo_root(), STAGES_CONFIGS)


def _read_json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def _n_envs(cfg: dict):
    """n_envs of the agent's resolved training block (config.yaml: {env_id: block})."""
    block = next(iter(cfg.values())) if isinstance(cfg, dict) and cfg else {}
    return block.get("n_envs", "?") if isinstance(block, dict) else "?"


def current_command(command: list[str], env_id: str) -> list[str] | None:
    """The recorded ``train`` / ``distill`` command restated for the current id: ``terrainrun``
    for the program's path, ``--env`` set to ``env_id`` (the id the agent was relabeled to),
    ``--out`` dropped (its default runs/), distill's teachers named (the current specialists).
    None when it names an input outside the repository or one the repository lacks, or fine-tunes
    another agent (``--init-from``: an agent made in stages, whose command is its stages')."""
    if len(command) < 2 or command[1] not in ("train", "distill"):
        return None
    out, rest = ["terrainrun", command[1]], list(command[2:])
    while rest:
        arg = rest.pop(0)
        name, eq, _ = arg.partition("=")
        if name in ("--out", "--env", "--init-from", "--resume") and not eq and rest:
            rest.pop(0)                # the option's value
        if name == "--out":
            continue
        if name in ("--init-from", "--resume"):
            return None
        if name == "--env":
            out += ["--env", env_id]
            continue
        out.append(arg)
    if "--env" not in out:
        out[2:2] = ["--env", env_id]
    if command[1] == "distill":
        for surface, teacher in DEFAULT_TEACHERS.items():
            if f"--{surface}" not in out and not any(a.startswith(f"--{surface}=") for a in out):
                out += [f"--{surface}", teacher]
    for k, arg in enumerate(out):
        name, eq, value = arg.partition("=")
        if name in PATH_OPTIONS:
            path = Path(value if eq else (out[k + 1] if k + 1 < len(out) else ""))
            if path.is_absolute() or ".." in path.parts or not (repo_root() / path).exists():
                return None
    return out


def with_env_kwargs(command: list[str], env_id: str, block: dict, block_of: BlockOf) -> list[str]:
    """``command`` with ``--env-kwargs KEY=VALUE`` for each scalar env keyword of ``block`` (the
    agent's config.yaml) that the command's config does not give (a relabeling may have recorded
    one: the granular agent's independent draws are ``morphology_size_correlation=0.0``)."""
    have = block_of(command, env_id)["env_kwargs"]
    scalar = (bool, int, float, str)
    pairs = [f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix(chr(10) + '...')}"
             for k, v in (block.get("env_kwargs") or {}).items()
             if isinstance(v, scalar) and have.get(k) != v]
    if not pairs:
        return command
    out, k = [], 0
    while k < len(command):            # the pairs join an --env-kwargs already there, else follow --env
        out.append(command[k])
        if command[k] == "--env-kwargs":
            while k + 1 < len(command) and not command[k + 1].startswith("--"):
                k += 1
                out.append(command[k])
            out += pairs
            pairs = []
        k += 1
    if pairs:
        at = out.index("--env") + 2 if "--env" in out else len(out)
        out[at:at] = ["--env-kwargs", *pairs]
    return out


def command_settings_differ(command: list[str], env_id: str, block: dict, block_of: BlockOf) -> list[str]:
    """Keys of the training block that ``command`` (a ``current_command``) would train with and
    that differ from ``block`` (the agent's config.yaml), both merged over the defaults."""
    cfg = block_of(command, env_id)
    have = validate_block(env_id, block, "the agent's config.yaml")
    return sorted(k for k in set(cfg) | set(have) if cfg.get(k) != have.get(k))


def training_lines(agent_dir: Path, env_id: str, *, block_of: BlockOf) -> list[str]:
    """The card's title, its first line and its Training section (up to the Evaluation heading):
    a command that names only committed files and the current id, and where the shipped weights
    came from (``block_of``: the training block a command line trains with, module docstring)."""
    agent_dir = Path(agent_dir)
    meta, status = _read_json(agent_dir / "training_meta.json"), _read_json(agent_dir / "training_status.json")
    shipped, distilled = _read_json(agent_dir / "shipped.json"), _read_json(agent_dir / "training_distill.json")
    cfg = load_yaml_mapping(agent_dir / "config.yaml", "agent config")
    which = shipped.get("which")
    model_text = {"best": "the EvalCallback's best model",
                  "final": "the model at the end of " + ("the distillation" if distilled else "training")}.get(
        which, f"{which} of the run" if which else "model")
    recorded = meta.get("command", ["terrainrun", "train", "--env", env_id])
    chain, r = [], meta.get("relabeled")
    while r:                          # the latest relabeling holds the earlier ones
        chain.insert(0, r)
        r = r.get("earlier")
    commit = meta.get("git_commit")
    staged = bool(meta.get("init_from")) or "--init-from" in recorded
    if staged:
        stages = stages_of(env_id)
        head = (f"trained in stages, each from the one before (`{stages}`)" if stages
                else "fine-tuned from another agent")
        if stages:
            command_lines = [f"* command: `{stages}`: runs every stage of this agent on `{env_id}` from"
                             " committed files (the stages, their seeds and the model each passes on: the file's"
                             " `stages:`, and what each runs: the command with `--dry-run`; what each gave:"
                             " docs/training.md, Runs). The shipped weights came from the"
                             f" runs the provenance below names, the last at git commit `{commit}`, seed"
                             f" {meta.get('seed')}; a new run trains the same stages, not the same weights"]
        else:
            command_lines = [f"* command: none committed: the agent was fine-tuned from `{meta.get('init_from')}`"
                             f" and no training file in `{STAGES_CONFIGS}` has stages for `{env_id}`"
                             " (training_meta.json records the last stage's command)"]
    else:
        now = current_command(recorded, env_id)
        config = (now[now.index("--config") + 1] if now and "--config" in now[:-1]
                  else "configs/ppo/lizard.yaml")
        head = f"with the config `{config}`"
        if now is None:
            command_lines = ["* command: none that names only committed files: training_meta.json records the"
                             " command it was trained with"]
        else:
            try:
                now = with_env_kwargs(now, env_id, cfg[env_id], block_of)
                differ = command_settings_differ(now, env_id, cfg[env_id], block_of)
                same = ("the training block of its config.yaml" if not differ else
                        "its config.yaml's training block except " + ", ".join(f"`{k}`" for k in differ))
            except (ValueError, OSError, KeyError, SystemExit) as err:   # ConfigError is a ValueError
                same = f"a training block not compared with its config.yaml ({type(err).__name__})"
            if distilled:
                same += ", the current specialists as teachers"
            trained_on = chain[0]["from_env_id"] if chain else env_id
            command_lines = [f"* command: `{' '.join(now)}`: the current id and committed files, with {same}"]
            if trained_on != env_id:
                what = "distilled" if distilled else "trained"
                command_lines[0] += (f". The shipped weights are not this command's output: they were {what} on"
                                     f" `{trained_on}` (git commit `{commit}`, seed {meta.get('seed')};"
                                     " training_meta.json records that command"
                                     + ("; the teachers: below" if distilled else "")
                                     + ") and relabeled to this id (below); a new run trains the same settings"
                                     + (" from the current teachers" if distilled else "") + ", not the same weights")
            else:
                command_lines[0] += f"; the shipped weights: git commit `{commit}`, seed {meta.get('seed')}"
    lines = [f"# {env_id.split('/')[-1]} agent", "",
             f"PPO (stable-baselines3) policy for `{env_id}`, {head}.", "",
             "## Training", "", *command_lines]
    for r in chain:
        lines.append(f"* relabeled from `{r['from_env_id']}` to `{r['to_env_id']}`: {r['why']}")
    if meta.get("provenance"):        # what the recorded command's paths held when it ran
        lines.append(f"* provenance: {meta['provenance']}")
    if distilled:
        hist = distilled["history"]
        lines += [f"* distilled by DAgger (`terrainrun distill`, docs/training.md) from the teachers of that run"
                  f" {distilled['teachers']}: {len(hist)} iterations of {hist[-1]['episodes']} episodes,"
                  f" {hist[-1]['samples']} labelled steps, action noise {distilled['action_noise_std']};"
                  f" last fit: actor MSE {hist[-1]['actor_mse']:.4f}; no PPO update after it",
                  f"* wall clock: {distilled.get('wall_clock_s')} s on the 2-core CPU machine (one process)"]
    else:
        last = " (its last stage)" if staged else ""
        lines += [f"* timesteps{last}: {status.get('num_timesteps')} of {status.get('total_timesteps')} configured",
                  f"* wall clock{last}: {status.get('wall_clock_s')} s on the 2-core CPU machine with"
                  f" {_n_envs(cfg)} environment process(es)"]
    lines += [f"* files: `model.zip` ({model_text}), `vecnormalize.pkl` (its observation statistics),"
              " `normalization.json` (the same statistics as plain numbers), `config.yaml` (the resolved training"
              " block; env kwargs used for evaluation), `training_*.{json,csv}`",
              "* `model.zip` and `vecnormalize.pkl` are pickles, which can run code when loaded with plain"
              " stable-baselines3 (as it documents for `load`); `load_agent` checks the files against"
              " `../SHA256SUMS` first (a notice for agents it does not list), then reads them without running code"
              " from them: the weights with `torch.load(weights_only=True)`, the statistics from"
              " `normalization.json`, the zip's other fields with an unpickler that allows only data types"
              " (docs/reliability.md)", ""]
    return lines


def rewrite_training_section(agent_dir: Path, *, block_of: BlockOf) -> Path:
    """Regenerate an existing card's title and Training section from the agent's files, keeping
    its evaluation (no episode is run)."""
    agent_dir = Path(agent_dir)
    path = agent_dir / "README.md"
    text = path.read_text()
    if "\n## Evaluation" not in text:
        raise ValueError(f"{path} has no '## Evaluation' section to keep")
    env_id = next(k for k in load_yaml_mapping(agent_dir / "config.yaml", "agent config") if k in ENV_IDS)
    path.write_text("\n".join(training_lines(agent_dir, env_id, block_of=block_of)) + "\n"
                    + text[text.index("\n## Evaluation") + 1:])
    return path


def write_agent_readme(agent_dir: Path, res: dict, shown_as: Path | None = None, *, block_of: BlockOf) -> Path:
    """README for a shipped agent from its training files and an evaluation result (``shown_as``:
    the directory the card names, where ``agent_dir`` is a ship in progress)."""
    files_dir = Path(agent_dir)
    agent_dir = Path(shown_as) if shown_as is not None else files_dir
    meta = _read_json(files_dir / "training_meta.json")
    cfg = load_yaml_mapping(files_dir / "config.yaml", "agent config")
    env_id = res["env_id"]
    lines = training_lines(files_dir, env_id, block_of=block_of)
    lines += [f"## Evaluation (`terrainrun evaluate {agent_dir} --episodes {res['episodes']}"
              f" --seconds {res['seconds']:g} --seed {res.get('seed', 1000)}`:"
              f" {res['episodes']} deterministic episodes of "
              f"{res['seconds']} s, individuals sampled from Table 1, seed {res.get('seed', 1000)})", "",
              "| course | mean forward CoM speed (m/s) | sd over the episodes | falls (fall rate's 95% interval) |"
              " bar (m/s) | bar met |",
              "|---|---|---|---|---|---|"]
    for terrain in res["courses"]:
        r = res[terrain]
        tag = " (own)" if r["own_terrain"] else " (other)"
        met = "met" if r["meets_bar"] else "NOT met"
        lines.append(f"| {terrain}{tag} | {r['mean_forward_speed_m_per_s']:.3f} | {r['sd_forward_speed_m_per_s']:.3f} |"
                     f" {r['falls']}/{len(r['episodes'])} ({r['fall_rate_ci95'][0]:.2f}-{r['fall_rate_ci95'][1]:.2f}) |"
                     f" {r['bar_m_per_s']} | {met} |")
    lines += ["", f"Per episode ({res['own_courses'][0]}):", "",
              "| speed (m/s) | fell | lateral drift (cm) | final heading (deg) | periodic (regularity) |"
              " RH duty factor | LF / RF in stance with RH | LH lag (stride) | stride period (s) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for e in res[res["own_courses"][0]]["episodes"]:
        def f2(key, fmt=".2f", e=e):
            v = e.get(key)
            return "-" if v is None else format(v, fmt)
        lines.append(f"| {e['speed_m_per_s']:.3f} | {e['fell']} | {e['lateral_drift_m'] * 100:.1f} |"
                     f" {e['final_heading_deg']:.0f} |"
                     f" {e['periodic']} ({f2('stride_regularity')}) | {f2('duty_factor_RH')} |"
                     f" {f2('diagonal_overlap')} / {f2('lateral_overlap')} | {f2('hind_phase_lag_stride_fraction')} |"
                     f" {f2('stride_period_s', '.3f')} |")
    lines += ["", "Gait check (`terrainrun.training.gait_events.gait_check`, debounced foot contacts > 5% body weight):"
              " periodic = at least 70% of right-hind touchdown intervals within 30% of their median (regularity ="
              " that fraction); a diagonal gait has the left fore foot in stance with the right hind more often than"
              " the right fore (LF / RF columns); LH lag 0.5 = hind feet alternate.", "",
              "Evaluated with: " + ", ".join(f"{k} {v}" for k, v in package_versions().items()
                                              if k not in ("platform", "machine")) + ". The speeds differ in the"
              " last digits on another CPU or mujoco version (a rollout amplifies last-bit differences); the sd"
              " and the falls' interval are the spread to compare with.", ""]
    overrides = cfg[env_id].get("env_kwargs") or {}
    lines += ["## Loading with plain stable-baselines3", "",
              f"The registered `{env_id}` is the task this agent solves (`gym.make(\"{env_id}\")` uses the"
              f" task keywords `{task_kwargs(env_id)}`; training added `{overrides}`, e.g. a new individual"
              " each episode):", "", "```python", loading_snippet(agent_dir, env_id).rstrip(), "```", ""]
    if meta.get("versions"):
        lines += ["Trained with: " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items()
                                               if k not in ("platform", "machine")) + ".", ""]
    path = files_dir / "README.md"
    path.write_text("\n".join(lines))
    return path
