"""``terrainrun evaluate``: the shipping bar for an agent, on its own terrain and the other one.

5 deterministic episodes of 2 s (default) on different individuals: mean forward CoM speed,
falls, lateral drift, heading change, stride frequency, and the diagonal-gait check (right hind
and left fore in stance together, phase lag of the left hind about half a stride).
``--ship RUN_DIR --out agents/`` ships a run's best (or final, or a checkpoint's) model with its
VecNormalize statistics and config as one transaction: the candidate is built beside the agent it
replaces, its files checked against the sha256 the run recorded and read as data only, evaluated
(and its card written) there, and only then swapped in with its SHA256SUMS lines; a failure
leaves the old agent and the manifest as they were. The console output ends with a legend and
one verdict line (the shipping bar on the agent's own courses); ``--write-readme`` writes the
agent's card, whose training command names only committed files and the current id (for an
agent made in stages: its ``configs/stages/<EnvName>.sh``).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

from terrainrun.analysis.gait_check import gait_check, step_log
from terrainrun.envs.registration import ENV_IDS, PURE_TERRAIN_ENV_ID
from terrainrun.training.checkpoints import checkpoint_candidates
from terrainrun.training.config import load_yaml_mapping


def _n_envs(cfg: dict):
    """n_envs of the agent's resolved training block (config.yaml: {env_id: block})."""
    block = next(iter(cfg.values())) if isinstance(cfg, dict) and cfg else {}
    return block.get("n_envs", "?") if isinstance(block, dict) else "?"

def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate an agent (speed bar, falls, diagonal gait) on both terrains")
    p.add_argument("agent", nargs="?", help="agent directory (model.zip, vecnormalize.pkl, config.yaml)")
    p.add_argument("--episodes", type=int, default=5, help="episodes per terrain, one individual each")
    p.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per episode")
    p.add_argument("--seed", type=int, default=1000, help="seed of the individuals; episode k uses seed + k")
    p.add_argument("--size-correlation", type=float, default=None, metavar="R",
                   help="correlation of any two Table 1 dimensions of the individuals (default:"
                        " model.morphology.SIZE_CORRELATION; 0: independent draws)")
    p.add_argument("--ship", metavar="RUN_DIR",
                   help="ship RUN_DIR's model as --out/<EnvName>/: checked and evaluated first, then it replaces"
                        " the old agent directory (card, GIFs, SHA256SUMS lines) at once; a failure changes nothing")
    p.add_argument("--which", default="best", help="model of RUN_DIR to ship: best, final or checkpoint_<timesteps> "
                                                   "(a file of RUN_DIR/checkpoints/; default best)")
    p.add_argument("--out", default="agents", help="where --ship puts the agent (<out>/<EnvName>/)")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    p.add_argument("--write-readme", action="store_true",
                   help="write <agent>/README.md (training command, timesteps, wall clock, this evaluation)")
    p.set_defaults(func=run)


# An agent made in several stages (fine-tuned from another agent) has one committed file that
# runs all of them on the current id: configs/stages/<EnvName>.sh (its card's command).
STAGES_DIR = "configs/stages"
# options of `terrainrun train` / `distill` whose value is an input file or directory
PATH_OPTIONS = ("--config", "--init-from", "--resume", "--solid", "--granular", "--crossing")


def repo_root() -> Path:
    """The repository this terrainrun runs from (the cards' commands are relative to it)."""
    return Path(__file__).resolve().parents[2]


def stage_file(env_id: str) -> str | None:
    """``configs/stages/<EnvName>.sh`` (relative to the repository) if it exists, else None."""
    rel = f"{STAGES_DIR}/{env_id.split('/')[-1]}.sh"
    return rel if (repo_root() / rel).is_file() else None


def _read_json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def current_command(command: list[str], env_id: str) -> list[str] | None:
    """The recorded ``train`` / ``distill`` command restated for the current id: ``terrainrun``
    for the program's path, ``--env`` set to ``env_id`` (the id the agent was relabeled to),
    ``--out`` dropped (its default runs/), distill's teachers named (the current specialists).
    None when it names an input outside the repository or one the repository lacks, or fine-tunes
    another agent (``--init-from``: an agent made in stages, whose command is its stage file)."""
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
        from terrainrun.cli.distill import DEFAULT_TEACHERS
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


def command_block(command: list[str], env_id: str) -> dict:
    """The training block ``command`` (a ``current_command``) trains with, as ``train`` builds it."""
    from terrainrun.cli.main import build_parser
    from terrainrun.cli.train import DEFAULTS
    from terrainrun.training.config import load_config, parse_env_kwargs, validate_block

    args = build_parser().parse_args(command[1:])
    cfg = load_config(repo_root() / (args.config or DEFAULTS["config"]), env_id)
    if getattr(args, "n_timesteps", None) is not None:
        cfg["n_timesteps"] = int(args.n_timesteps)
    if getattr(args, "n_envs", None) is not None:
        cfg["n_envs"] = args.n_envs
    cfg["env_kwargs"].update(parse_env_kwargs(getattr(args, "env_kwargs", None)))
    return validate_block(env_id, cfg, "the command's config")


def with_env_kwargs(command: list[str], env_id: str, block: dict) -> list[str]:
    """``command`` with ``--env-kwargs KEY=VALUE`` for each scalar env keyword of ``block`` (the
    agent's config.yaml) that the command's config does not give (a relabeling may have recorded
    one: the granular agent's independent draws are ``morphology_size_correlation=0.0``)."""
    have = command_block(command, env_id)["env_kwargs"]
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


def command_settings_differ(command: list[str], env_id: str, block: dict) -> list[str]:
    """Keys of the training block that ``command`` (a ``current_command``) would train with and
    that differ from ``block`` (the agent's config.yaml), both merged over the defaults."""
    from terrainrun.training.config import validate_block

    cfg = command_block(command, env_id)
    have = validate_block(env_id, block, "the agent's config.yaml")
    return sorted(k for k in set(cfg) | set(have) if cfg.get(k) != have.get(k))


def training_lines(agent_dir: Path, env_id: str) -> list[str]:
    """The card's title, its first line and its Training section (up to the Evaluation heading):
    a command that names only committed files and the current id, and where the shipped weights
    came from."""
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
        stages = stage_file(env_id)
        head = (f"trained in stages, each from the one before (`{stages}`)" if stages
                else "fine-tuned from another agent")
        if stages:
            command_lines = [f"* command: `bash {stages}`: runs every stage of this agent on `{env_id}` from"
                             " committed files (the stages, their seeds and the model each passes on: the file's"
                             " header; what each gave: docs/training.md, Runs). The shipped weights came from the"
                             f" runs the provenance below names, the last at git commit `{commit}`, seed"
                             f" {meta.get('seed')}; a new run trains the same stages, not the same weights"]
        else:
            command_lines = [f"* command: none committed: the agent was fine-tuned from `{meta.get('init_from')}`"
                             f" and no `{STAGES_DIR}/{env_id.split('/')[-1]}.sh` runs its stages"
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
                now = with_env_kwargs(now, env_id, cfg[env_id])
                differ = command_settings_differ(now, env_id, cfg[env_id])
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


def rewrite_training_section(agent_dir: Path) -> Path:
    """Regenerate an existing card's title and Training section from the agent's files, keeping
    its evaluation (no episode is run)."""
    agent_dir = Path(agent_dir)
    path = agent_dir / "README.md"
    text = path.read_text()
    if "\n## Evaluation" not in text:
        raise ValueError(f"{path} has no '## Evaluation' section to keep")
    env_id = next(k for k in load_yaml_mapping(agent_dir / "config.yaml", "agent config") if k in ENV_IDS)
    path.write_text("\n".join(training_lines(agent_dir, env_id)) + "\n" + text[text.index("\n## Evaluation") + 1:])
    return path


def write_agent_readme(agent_dir: Path, res: dict, shown_as: Path | None = None) -> Path:
    """README for a shipped agent from its training files and an evaluation result (``shown_as``:
    the directory the card names, where ``agent_dir`` is a ship in progress)."""
    from terrainrun.versions import package_versions

    files_dir = Path(agent_dir)
    agent_dir = Path(shown_as) if shown_as is not None else files_dir
    meta = _read_json(files_dir / "training_meta.json")
    cfg = load_yaml_mapping(files_dir / "config.yaml", "agent config")
    env_id = res["env_id"]
    lines = training_lines(files_dir, env_id)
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
    lines += ["", "Gait check (`terrainrun.analysis.gait_check.gait_check`, debounced foot contacts > 5% body weight):"
              " periodic = at least 70% of right-hind touchdown intervals within 30% of their median (regularity ="
              " that fraction); a diagonal gait has the left fore foot in stance with the right hind more often than"
              " the right fore (LF / RF columns); LH lag 0.5 = hind feet alternate.", "",
              "Evaluated with: " + ", ".join(f"{k} {v}" for k, v in package_versions().items()
                                              if k not in ("platform", "machine")) + ". The speeds differ in the"
              " last digits on another CPU or mujoco version (a rollout amplifies last-bit differences); the sd"
              " and the falls' interval are the spread to compare with.", ""]
    from terrainrun.envs.registration import task_kwargs
    from terrainrun.training.agents import loading_snippet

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


def check_which(which: str) -> None:
    """``--which``: best, final or checkpoint_<timesteps>."""
    if which not in ("best", "final") and not re.fullmatch(r"checkpoint_[0-9]+", str(which)):
        raise ValueError(f"--which has value {which!r}; allowed: best, final or checkpoint_<timesteps>")


def _shipped(run_dir: Path, which: str) -> tuple[Path, Path | None, Path, dict | None]:
    """(model, VecNormalize statistics or None) of ``which`` in ``run_dir`` (its best model, its
    final one or one of its checkpoints, ``checkpoint_<timesteps>``, as
    ``training.checkpoints.checkpoint_candidates`` finds them), the JSON record the run wrote
    beside them with their sha256 (best.json, status.json or the checkpoint's metadata), and those
    hashes (None where it records none)."""
    from terrainrun.training.checkpoints import checkpoint_record

    if which == "best":
        record = run_dir / "best" / "best.json"
        return run_dir / "best" / "best_model.zip", run_dir / "best" / "best_vecnormalize.pkl", record, \
            _read_hashes(record)
    if which == "final":
        record = run_dir / "status.json"
        return run_dir / "model.zip", run_dir / "vecnormalize.pkl", record, _read_hashes(record)
    check_which(which)
    candidates, _ = checkpoint_candidates(run_dir / "checkpoints")
    found = [c for c in candidates if Path(c["model"]).name == f"{which}.zip"]
    if not found:
        have = [Path(c["model"]).stem for c in sorted(candidates, key=lambda c: c["num_timesteps"])]
        raise FileNotFoundError(f"--which has value {which!r}: {str(run_dir / 'checkpoints' / which)!r}.zip does "
                                "not exist; the run's checkpoints: " + (", ".join(have) or "none"))
    meta = found[0]
    hashes = meta.get("sha256")
    return Path(meta["model"]), (Path(meta["vecnormalize"]) if meta["vecnormalize"] else None), \
        checkpoint_record(meta), (hashes if isinstance(hashes, dict) else None)


def _read_hashes(record: Path) -> dict | None:
    """``sha256`` of a JSON record of the run ({file name: hex}), or None if it has none."""
    try:
        hashes = json.loads(record.read_text()).get("sha256")
    except (OSError, ValueError, AttributeError):
        return None
    return hashes if isinstance(hashes, dict) else None


CARRIED = ("meta.json", "evaluations.csv", "status.json", "distill.json")   # -> training_<name>


def _stage(run_dir: Path, staged: Path, which: str, model: Path, vn: Path | None, normalize: bool) -> None:
    """The candidate agent's files in ``staged``: model, statistics (the run's pickle and its
    normalization.json), config and the training records. Nothing from the old agent (its card,
    its GIFs) is carried over."""
    from terrainrun.training.safeload import write_normalization

    staged.mkdir()
    shutil.copyfile(model, staged / "model.zip")
    if normalize:
        shutil.copyfile(vn, staged / "vecnormalize.pkl")
    shutil.copyfile(run_dir / "config.yaml", staged / "config.yaml")
    for extra in CARRIED:
        if (run_dir / extra).is_file():
            shutil.copyfile(run_dir / extra, staged / f"training_{extra}")
    (staged / "shipped.json").write_text(json.dumps({"run_dir": str(run_dir), "which": which,
                                                     "model": str(model)}, indent=2) + "\n")
    if normalize:
        write_normalization(staged)        # by the restricted unpickler: no code from the pickle runs


class _DeferredSignals:
    """SIGINT, SIGTERM and SIGHUP held back while the agent directories and the manifest are
    swapped (in the main thread), then delivered: an interrupt cannot land between two renames."""
    SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")

    def __enter__(self):
        import signal
        import threading

        self.caught, self.saved = [], {}
        if threading.current_thread() is threading.main_thread():
            for name in self.SIGNALS:
                if hasattr(signal, name):
                    num = getattr(signal, name)
                    self.saved[num] = signal.signal(num, lambda n, frame: self.caught.append(n))
        return self

    def __exit__(self, *exc):
        import signal

        for num, handler in self.saved.items():
            signal.signal(num, handler)
        for num in dict.fromkeys(self.caught):
            signal.raise_signal(num)          # what it would have done during the swap, now
        return False


def _swap_in(staged: Path, dest: Path) -> None:
    """Replace ``dest`` (if any) by ``staged`` and update ``<dest.parent>/SHA256SUMS`` with it: the
    old directory is renamed aside, the new one renamed in, the manifest rewritten (write-then-
    rename) and only then the old directory deleted (a symlinked agent directory: the link, not
    what it points at). A failure on the way puts the old directory and manifest back, deciding
    from what is on disk what to undo (run it inside ``_DeferredSignals``: no signal lands in it)."""
    from terrainrun.training.checkpoints import atomic_write_bytes
    from terrainrun.training.manifest import MANIFEST, manifest_text

    manifest = dest.parent / MANIFEST
    text = manifest_text(dest.parent, {dest.name: staged})       # before anything moves: a bad manifest fails here
    old_text = manifest.read_bytes() if manifest.is_file() else None
    backup = dest.with_name(f".{dest.name}.old-{os.getpid()}")
    had_old = os.path.lexists(dest)
    if had_old and os.path.lexists(backup):
        _remove(backup)
    try:
        if had_old:
            os.rename(dest, backup)
        os.rename(staged, dest)
        atomic_write_bytes(manifest, text)
    except BaseException:
        if not os.path.lexists(staged) and os.path.lexists(dest):      # the new agent was moved in
            os.rename(dest, staged)
        if had_old and os.path.lexists(backup) and not os.path.lexists(dest):
            os.rename(backup, dest)
        if (manifest.read_bytes() if manifest.is_file() else None) != old_text:
            if old_text is None:
                manifest.unlink()
            else:
                atomic_write_bytes(manifest, old_text)
        raise
    if had_old:
        _remove(backup, dest.parent)


def _remove(path: Path, agents_dir: Path | None = None) -> None:
    """Delete the old agent ``path`` (a link: the link only); one line if it cannot be deleted."""
    try:
        if os.path.islink(path):
            os.unlink(path)
        else:
            shutil.rmtree(path)
    except OSError as err:
        if agents_dir is None:
            raise
        print(f"terrainrun evaluate: notice: shipped, but the replaced agent could not be deleted ({err}):"
              f" remove {str(path)!r} (a hidden directory in {agents_dir})", file=sys.stderr)


def ship(run_dir: Path, out: Path, which: str, check=None, log=None) -> Path:
    """Ship ``which`` of ``run_dir`` as ``<out>/<EnvName>/``, as one transaction: the candidate is
    built in a hidden directory beside the destination, its files checked against the sha256 the
    run recorded (a mismatch is an error; a run that recorded none gets a notice) and read without
    running code from them (``training.safeload``), loaded as an agent, and passed to
    ``check(staged_dir, agent, dest)`` (the CLI's evaluation, which may write the card there); only then
    does it replace the old agent directory, with every file beside it (card, GIFs) and its
    SHA256SUMS entries, at once. On any failure the old agent and the manifest are unchanged."""
    from terrainrun.training.agents import load_agent, version_notice
    from terrainrun.training.checkpoints import (
        IntegrityError,
        file_hashes,
        load_vecnormalize_stats,
        no_hash_notice,
        sha256_file,
        verify_recorded,
    )
    from terrainrun.training.safeload import check_sb3_zip, load_state_dict
    from terrainrun.training.train import read_run_config

    run_dir = Path(run_dir)
    env_id, cfg, _ = read_run_config(run_dir)
    model, vn, record, hashes = _shipped(run_dir, which)
    if cfg["normalize"] and vn is None:
        raise FileNotFoundError(f"{str(model)!r} has no VecNormalize statistics beside it, but the run normalizes")
    sources = (model, vn) if cfg["normalize"] else (model,)
    for src in sources:
        if not src.is_file():
            raise FileNotFoundError(f"{str(src)!r} does not exist (is the run finished? try --which)")
    dest = Path(out) / env_id.split("/")[-1]
    if dest.exists() and not dest.is_dir():
        raise FileExistsError(f"{str(dest)!r} exists and is not a directory; allowed: an agent directory to replace")
    if verify_recorded(sources, hashes, record):           # before anything is copied or unpickled
        checked = {src.name: hashes[src.name] for src in sources}     # each file matched its recorded hash
    else:
        no_hash_notice(record, log)
        checked = file_hashes(*sources)
    check_sb3_zip(model)                                   # read as data only: errors name the run's file
    load_state_dict(model)
    if cfg["normalize"]:
        load_vecnormalize_stats(vn)
    dest.parent.mkdir(parents=True, exist_ok=True)
    staged = dest.with_name(f".{dest.name}.ship-{os.getpid()}")
    swapped = False
    if staged.exists():
        shutil.rmtree(staged)
    try:
        _stage(run_dir, staged, which, model, vn, bool(cfg["normalize"]))
        for src, copy in zip(sources, ("model.zip", "vecnormalize.pkl")):   # the copies are the files checked
            if sha256_file(staged / copy) != checked[src.name]:
                raise IntegrityError(f"{str(src)!r} changed while it was shipped; nothing was shipped (try again"
                                     " once the run has stopped writing it)")
        agent = load_agent(staged, log=log, check_manifest=False)
        if check is not None:
            check(staged, agent, dest)
        with _DeferredSignals():               # a signal now is delivered once the swap is done
            _swap_in(staged, dest)
            swapped = True
    except BaseException:
        if swapped:                            # a signal held back during the swap, delivered now
            raise
        (log or (lambda s: print(s, file=sys.stderr)))(
            f"terrainrun evaluate: not shipped: {dest} and {dest.parent / 'SHA256SUMS'} are unchanged")
        raise
    finally:
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)
    version_notice(dest, log)
    return dest


# What an agent is evaluated on: both pure terrains always; the transition agent also its track,
# the multi-terrain agent both transition orders. A transition course puts the boundary at
# EVAL_TRANSITION_X_M (the transition id's own), so the lizard crosses it within the first second.
TRANSITION_COURSES = ("solid_to_granular", "granular_to_solid")
EVAL_TRANSITION_X_M = 0.5
BAR_M_PER_S = {"solid": 0.8, "granular": 0.8, "solid_to_granular": 0.6, "granular_to_solid": 0.6}
OWN_TRACK_BAR_M_PER_S = 0.8     # a transition agent on its own track: the bar of its own terrain


def bar_m_per_s(env_id: str, course: str) -> float:
    """The speed bar of ``course`` for an agent of ``env_id``: 0.8 m/s on a pure terrain and on a
    transition agent's own track, 0.6 m/s over a transition for the multi-terrain agent."""
    from terrainrun.envs.registration import TASK_KWARGS
    kw = TASK_KWARGS.get(env_id, {})
    if kw.get("terrain") == "transition" and course == kw.get("transition_order", "solid_to_granular"):
        return OWN_TRACK_BAR_M_PER_S
    return BAR_M_PER_S[course]


def agent_courses(env_id: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(courses evaluated, the agent's own courses) for an agent trained on ``env_id``."""
    from terrainrun.envs.registration import TASK_KWARGS
    terrain = TASK_KWARGS.get(env_id, {}).get("terrain", "solid")
    if terrain == "multi":
        return tuple(PURE_TERRAIN_ENV_ID) + TRANSITION_COURSES, tuple(PURE_TERRAIN_ENV_ID) + TRANSITION_COURSES
    if terrain == "transition":
        order = TASK_KWARGS[env_id].get("transition_order", "solid_to_granular")
        return tuple(PURE_TERRAIN_ENV_ID) + (order,), (order,)
    return tuple(PURE_TERRAIN_ENV_ID), (terrain,)


def _course_env(agent, course: str, individual):
    import gymnasium as gym

    from terrainrun.envs.registration import TERRAIN_ENV_ID, course_kwargs
    kwargs = {a: b for a, b in agent.env_kwargs.items() if a != "morphology"}
    if course in TRANSITION_COURSES:
        kwargs.update(terrain="transition", transition_order=course, transition_distance_m=EVAL_TRANSITION_X_M)
        env_id = TERRAIN_ENV_ID["transition"]
    else:
        kwargs.update(terrain=course)
        env_id = PURE_TERRAIN_ENV_ID[course]
    kwargs = course_kwargs(kwargs, kwargs["terrain"])
    kwargs["randomize_morphology"] = False
    return gym.make(env_id, max_episode_steps=None, morphology=individual, **kwargs)


def _episode(agent, env, seed: int, seconds: float) -> dict:
    obs, info = env.reset(seed=seed)
    x0, y0 = info["x_position"], info["y_position"]
    log, fell = [], False
    n = max(1, int(round(seconds / env.unwrapped.dt)))
    for _ in range(n):
        obs, _, term, _, info = env.step(agent.act(obs))
        sim = env.unwrapped.sim
        log.append(step_log(info, sim.fore_foot_forces_N()))
        if term:
            fell = True
            break
    t = len(log) * env.unwrapped.dt
    quat = sim.data.qpos[3:7]
    yaw = float(np.degrees(np.arctan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]),
                                      1 - 2 * (quat[2] ** 2 + quat[3] ** 2))))
    return {"speed_m_per_s": (info["x_position"] - x0) / t, "fell": fell, "seconds": t,
            "final_x_m": info["x_position"], "lateral_drift_m": info["y_position"] - y0,
            "final_heading_deg": yaw, **gait_check(env.unwrapped.dt, log)}


def evaluate_agent(agent_dir: str | Path, episodes: int, seconds: float, seed: int,
                   size_correlation: float | None = None, agent=None) -> dict:
    """Deterministic episodes on every course of ``agent_courses``: one individual (Table 1) and
    seed ``seed + k`` per episode k, the same individuals on every course (``agent``: the agent
    of ``agent_dir`` already loaded)."""
    from terrainrun.analysis.recording import RolloutRecorder  # noqa: F401  (same env stack)
    from terrainrun.model.morphology import SIZE_CORRELATION, sample_individuals
    from terrainrun.training.agents import load_agent

    corr = SIZE_CORRELATION if size_correlation is None else size_correlation
    individuals = sample_individuals(episodes, seed, size_correlation=corr)
    agent = agent if agent is not None else load_agent(agent_dir)
    courses, own = agent_courses(agent.env_id)
    out = {"agent": str(agent_dir), "env_id": agent.env_id, "episodes": episodes, "seconds": seconds, "seed": seed,
           "size_correlation": corr, "courses": list(courses), "own_courses": list(own)}
    for course in courses:
        rows = []
        for k, ind in enumerate(individuals):
            env = _course_env(agent, course, ind)
            rows.append(_episode(agent, env, seed + k, seconds))
            env.close()
        speeds = [r["speed_m_per_s"] for r in rows]
        falls = int(sum(r["fell"] for r in rows))
        bar = bar_m_per_s(agent.env_id, course)
        out[course] = {"own_terrain": course in own, "mean_forward_speed_m_per_s": float(np.mean(speeds)),
                       "sd_forward_speed_m_per_s": float(np.std(speeds)), "falls": falls,
                       "fall_rate_ci95": fall_rate_ci95(falls, len(rows)), "bar_m_per_s": bar,
                       "meets_bar": bool(np.mean(speeds) >= bar and falls == 0),
                       "episodes": rows}
    return out


def fall_rate_ci95(falls: int, episodes: int) -> list[float]:
    """Wilson 95% interval of the per-episode fall probability (statsmodels): 0 falls in 5
    episodes still allows a rate up to 0.43, so a fall rate needs many individuals
    (``--episodes 50``)."""
    from statsmodels.stats.proportion import proportion_confint

    lo, hi = proportion_confint(falls, episodes, alpha=0.05, method="wilson")
    return [float(lo), float(hi)]


def run(args) -> int:
    from terrainrun.cli import checks
    from terrainrun.outputs import check_output_dir

    checks.numbers(args, {"episodes": ("integer", 1, 1000),
                          "seconds": ("number", 0, 3600, {"lo_open": True, "unit": "s"}), "seed": ("seed",),
                          "size_correlation": ("number", 0, 1, {"hi_open": True})})
    check_which(args.which)
    agent_dir = args.agent
    if args.ship:                  # evaluated (and its card written) before it replaces the old agent
        check_output_dir(args.out, "--out")
        done = {}

        def check(staged: Path, agent, dest: Path) -> None:
            res = evaluate_agent(staged, args.episodes, args.seconds, args.seed, args.size_correlation, agent=agent)
            done["res"] = {**res, "agent": str(dest)}
            if args.write_readme:
                write_agent_readme(staged, done["res"], shown_as=dest)

        agent_dir = ship(Path(args.ship), Path(args.out), args.which, check=check)
        print(f"shipped {args.ship} ({args.which}) -> {agent_dir} (evaluated before it replaced the agent there)",
              file=sys.stderr if args.json else sys.stdout)
        res = done["res"]
        if args.write_readme:
            print(f"wrote {Path(agent_dir) / 'README.md'}", file=sys.stderr if args.json else sys.stdout)
    elif agent_dir is None:
        raise ValueError("give an agent directory or --ship RUN_DIR")
    else:
        if args.write_readme:
            check_output_dir(agent_dir, "agent directory (--write-readme)")
        res = evaluate_agent(agent_dir, args.episodes, args.seconds, args.seed, args.size_correlation)
        if args.write_readme:
            print(f"wrote {write_agent_readme(Path(agent_dir), res)}")
    if args.json:                  # with the CPU and versions that produced it (they change the numbers)
        from terrainrun.versions import package_versions
        print(json.dumps({**res, "versions": package_versions()}, indent=2))
        return 0
    print_result(res)
    return 0


def legend() -> list[str]:
    """What the console figures of ``print_result`` mean."""
    from terrainrun.analysis.gait_check import PERIOD_TOLERANCE, PERIODIC_FRACTION

    return ["legend: speed = mean forward CoM speed (m/s), +- its sd over the episodes; a course's bar is met"
            " by a mean speed at or above it with no fall; own = a course the agent is for (the verdict),"
            " other = shown only",
            f"        drift = lateral CoM drift; heading = final yaw (beyond 90 deg: turned back); regularity ="
            f" fraction of right-hind (RH) touchdown intervals within {PERIOD_TOLERANCE:.0%} of their median"
            f" (periodic: >= {PERIODIC_FRACTION:.2f})",
            "        LF|RH, RF|RH = fraction of RH stance with the left / right fore foot in stance too (a diagonal"
            " gait: LF|RH above RF|RH); hind lag = left hind touchdown after the RH's, in strides (0.5: the"
            " hind feet alternate)"]


def verdict(res: dict) -> str:
    """One line: whether the agent meets the shipping bar on its own courses (speed at the bar, no
    fall), naming each course that misses it and why; the other courses are not part of it."""
    own = res["own_courses"]
    missed = []
    for course in own:
        r = res[course]
        if r["meets_bar"]:
            continue
        why = []
        if r["mean_forward_speed_m_per_s"] < r["bar_m_per_s"]:
            why.append(f"speed {r['mean_forward_speed_m_per_s']:.3f} < {r['bar_m_per_s']} m/s")
        if r["falls"]:
            why.append(f"{r['falls']}/{len(r['episodes'])} falls")
        missed.append(f"{course} " + " and ".join(why))
    n = f"{len(own) - len(missed)}/{len(own)} own course{'s' if len(own) > 1 else ''}"
    if missed:
        return f"verdict: does not meet the shipping bar (met on {n}): " + "; ".join(missed)
    return f"verdict: meets the shipping bar on {n}"


def print_result(res: dict, file=None) -> None:
    """The console output of ``terrainrun evaluate``: a line per course and per episode, the
    legend, and the verdict as the last line."""
    file = file or sys.stdout
    for terrain in res["courses"]:
        r = res[terrain]
        tag = "own" if r["own_terrain"] else "other"
        print(f"{terrain:17s} ({tag}): speed {r['mean_forward_speed_m_per_s']:.3f} +- "
              f"{r['sd_forward_speed_m_per_s']:.3f} m/s, falls {r['falls']}/{len(r['episodes'])}"
              f" (rate 95% CI {r['fall_rate_ci95'][0]:.3f}-{r['fall_rate_ci95'][1]:.3f}), "
              f"bar {r['bar_m_per_s']} m/s {'MET' if r['meets_bar'] else 'not met'}", file=file)
        for e in r["episodes"]:
            print(f"    {e['speed_m_per_s']:.3f} m/s  fell={e['fell']}  drift {e['lateral_drift_m'] * 100:.1f} cm"
                  f"  heading {e['final_heading_deg']:.0f} deg  periodic={e['periodic']}"
                  f"  regularity={_r2(e.get('stride_regularity'))}  LF|RH={_r2(e.get('diagonal_overlap'))}"
                  f"  RF|RH={_r2(e.get('lateral_overlap'))}  hind lag={_r2(e.get('hind_phase_lag_stride_fraction'))}",
                  file=file)
    for line in legend():
        print(line, file=file)
    print(verdict(res), file=file)


def _r2(value) -> str:
    """A figure for the human output: 2 decimals, '-' when missing."""
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
        return str(value)
    return f"{float(value):.2f}"
