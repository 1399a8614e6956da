"""A training in stages, as one file: ``stages:`` in a training file's ``terrainrun:`` settings.

An env id's terrainrun settings may hold an ordered list of stages; each is the file's block
(RL Zoo's keys and the PPO keywords, and the id's terrainrun settings) with the keys it changes::

    terrainrun:
      terrainrun/LizardMultiTerrain-v5:
        eval_freq: 50000
        stages:
          - {name: student, seed: 2, distill: {iterations: 6, episodes: 32}}
          - name: crossing
            seed: 59
            init_from: previous              # the agent the stage before passes on
            n_timesteps: 500000              # a Zoo key, a PPO keyword or a terrainrun setting
            env_kwargs: {course_weights: {granular_to_solid: 1.0}}    # set key by key

RL Zoo reads only the block, never this section. A stage's own keys (``STAGE_KEYS``): ``name``
(a directory name, unique), ``seed``, ``init_from`` (``previous``: the agent the nearest earlier
stage of the sequence passes on; an agent directory; or absent: from scratch), ``passes_on`` (the
model of its run the next stage starts from: final, best or checkpoint_<timesteps>), ``distill``
(instead of PPO, ``terrainrun distill``'s options) and ``optional`` (run only by name, not in the
sequence). Any other key changes the block: a Zoo key, PPO keyword or terrainrun setting replaces
the block's value, ``env_kwargs`` are set key by key over the block's (as ``--env-kwargs`` sets
them); the result is validated as every block is (``config.validate_block``), so each stage is
checked, naming the stage, the key, the value and what is allowed, when the file is read.

``terrainrun train --config FILE --stages`` runs the sequence (``run_stages``): into ``OUT/<n>_<name>/``
(the run: ``ppo/<EnvName>_1`` or ``distill/<EnvName>_1``) and ``OUT/<n>_<name>_agent/<EnvName>/``
(the model it passes on, shipped as an agent by ``training.ship`` without evaluating it: what the
next stage's ``init_from: previous`` is). Everything is checked first (every stage, its env, its
inputs, the runs already in OUT); then a finished stage (its final model matching the sha256 its
run recorded, its settings those of the file) is skipped, an interrupted one resumed, and a run
that was started with other settings is refused. ``--dry-run`` prints each stage's command, state
and resolved block and runs nothing.
"""
from __future__ import annotations

import copy
import re
import shlex
import signal
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from terrainrun.common import is_finite_number
from terrainrun.config import MAX_SEED, ConfigError, Setting, check_settings, int_in, short_repr
from terrainrun.training.config import (
    FILE_SCHEMA,
    OWN_KEYS,
    OWN_SECTION,
    STAGES_KEY,
    ZOO_KEYS,
    _own_settings,
    load_yaml_mapping,
    resolved_block,
    validate_block,
)

MAX_STAGES = 64
NAME = re.compile(r"^[a-z0-9][a-z0-9_]{0,63}$")
WHICH = re.compile(r"^(best|final|checkpoint_[0-9]+)$")
PREVIOUS = "previous"
STAGE_KEYS = ("name", "seed", "init_from", "passes_on", "distill", "optional")
BLOCK_KEYS = (*ZOO_KEYS, *(k for k in FILE_SCHEMA if k not in ZOO_KEYS), *OWN_KEYS)


def _window(v) -> bool:
    return (isinstance(v, list) and len(v) == 2 and all(is_finite_number(x) and -1 <= x <= 1 for x in v)
            and v[0] < v[1])


# The shipped specialists: ``terrainrun distill``'s default teachers (what a distill stage checks
# when it names none, and what a distilled agent's restated command names: training.card).
DEFAULT_TEACHERS = {"solid": "agents/LizardSolid-v5", "granular": "agents/LizardGranular-v5"}
# ``terrainrun distill``'s options (cli.distill), with its limits
DISTILL_SCHEMA = {
    "iterations": int_in(1, 100),
    "episodes": int_in(1, 10_000),
    "epochs": int_in(1, 10_000),
    "crossing_repeat": int_in(1, 1000),
    "action_noise_std": Setting((int, float), "a finite number in [0, 2]",
                                lambda v: is_finite_number(v) and 0 <= v <= 2),
    "crossing_window": Setting(list, "[LO_M, HI_M], each in [-1, 1] m, LO_M < HI_M", _window),
    "solid": Setting(str, "an agent directory of the family's version of terrainrun/LizardSolid", bool),
    "granular": Setting(str, "an agent directory of the family's version of terrainrun/LizardGranular", bool),
    "crossing": Setting(str, "an agent directory", bool),
    "config": Setting(str, "a training file with a block for the id (distill's default: configs/ppo/lizard.yaml)",
                      bool),
}


@dataclass
class Stage:
    index: int                    # 1-based position in the file
    name: str
    seed: int
    init_from: str | None         # PREVIOUS, an agent directory, or None (from scratch)
    passes_on: str
    optional: bool
    changes: dict                 # the keys the stage gives, as written (without its own keys)
    block: dict | None = None     # the resolved training block (a PPO stage)
    distill: dict | None = None   # distill's options (a distill stage)

    @property
    def kind(self) -> str:
        return "distill" if self.distill is not None else "ppo"

    @property
    def dirname(self) -> str:
        return f"{self.index}_{self.name}"


@dataclass
class Family:
    path: Path
    env_id: str
    stages: list[Stage] = field(default_factory=list)

    def stage(self, name: str) -> Stage:
        for s in self.stages:
            if s.name == name:
                return s
        raise ConfigError(f"--stage has value {short_repr(name, 80)}; allowed: a stage of {self.path}"
                          f" [{self.env_id}]: {', '.join(s.name for s in self.stages)}")

    def sequence(self) -> list[Stage]:
        """The stages ``--stages`` runs: all but the optional ones, in order."""
        return [s for s in self.stages if not s.optional]

    def previous(self, stage: Stage) -> Stage | None:
        """The stage ``init_from: previous`` of ``stage`` means: the nearest earlier non-optional one."""
        earlier = [s for s in self.stages[:stage.index - 1] if not s.optional]
        return earlier[-1] if earlier else None


# ---------------------------------------------------------------- reading the file
def staged_env_ids(path: str | Path) -> list[str]:
    """The env ids of a training file whose terrainrun settings have stages."""
    data = load_yaml_mapping(path)
    own = data.get(OWN_SECTION)
    if not isinstance(own, dict):
        return []
    return [k for k, v in own.items() if isinstance(v, dict) and STAGES_KEY in v]


def load_stages(path: str | Path, env_id: str | None = None) -> Family:
    """Every stage of ``env_id``'s ``stages:`` in the training file ``path``, each resolved and
    validated; ``env_id`` None: the file's one id with stages. Errors (ConfigError, one line) name
    the stage, the key, its value and what is allowed."""
    from terrainrun.training.config import load_config

    path = Path(path)
    ids = staged_env_ids(path)
    if env_id is None:
        if len(ids) != 1:
            raise ConfigError(f"{path}: " + (f"has stages for several env ids ({', '.join(ids)}); allowed: --env one"
                                             " of them" if ids else
                                             f"has no stages (a '{STAGES_KEY}:' list under '{OWN_SECTION}:' -> an env"
                                             " id); allowed: a training file with stages, e.g."
                                             " configs/ppo/multiterrain.yaml"))
        env_id = ids[0]
    elif env_id not in ids:
        raise ConfigError(f"{path}: --env {env_id!r} has no stages in the file; allowed: "
                          + (", ".join(ids) if ids else "a file with stages, e.g. configs/ppo/multiterrain.yaml"))
    load_config(path, env_id)                       # the file and its block, checked as every file is
    data = load_yaml_mapping(path)
    settings = _own_settings(data, path)[env_id]
    raw = settings[STAGES_KEY]
    where = f"{path} [{OWN_SECTION}: {env_id}: {STAGES_KEY}]"
    if not isinstance(raw, list) or not raw or len(raw) > MAX_STAGES:
        raise ConfigError(f"{where}: has value {short_repr(raw, 80)}; allowed: a list of 1 to {MAX_STAGES} stages,"
                          f" each a mapping with a name")
    own = {k: v for k, v in settings.items() if k != STAGES_KEY}
    family = Family(path, env_id)
    names: dict[str, int] = {}
    for i, item in enumerate(raw, 1):
        stage = _stage(env_id, data[env_id], own, item, i, where)
        if stage.name in names:
            raise ConfigError(f"{where}: stage {i} key 'name' has value {stage.name!r}, the name of stage"
                              f" {names[stage.name]}; allowed: a name no other stage has")
        names[stage.name] = i
        family.stages.append(stage)
    for s in family.stages:
        if s.init_from == PREVIOUS and family.previous(s) is None:
            raise ConfigError(f"{where}: stage {s.name!r} key 'init_from' has value 'previous', but no stage of the"
                              " sequence comes before it; allowed: an agent directory, or no init_from (from"
                              " scratch)")
    return family


def _stage(env_id: str, zoo_block: dict, own: dict, item, i: int, where: str) -> Stage:
    if not isinstance(item, dict):
        raise ConfigError(f"{where}: stage {i} has value {short_repr(item, 80)}; allowed: a mapping with a name,"
                          " a seed and the keys it changes")
    name = item.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise ConfigError(f"{where}: stage {i} key 'name' has value {short_repr(name, 80)}; allowed: a directory"
                          " name of lower-case letters, digits and _ (at most 64), starting with a letter or digit")
    at = f"{where}: stage {name!r}"
    for key, value in item.items():
        if key not in STAGE_KEYS and key not in BLOCK_KEYS:
            import difflib
            close = difflib.get_close_matches(str(key)[:100], (*STAGE_KEYS, *BLOCK_KEYS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{at}: unknown key {short_repr(key, 80)} with value {short_repr(value)}{hint};"
                              f" allowed: the stage's {', '.join(STAGE_KEYS)}, or a key of the block it changes"
                              f" ({', '.join(BLOCK_KEYS)})")
    seed = item.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"{at}: key 'seed' has value {short_repr(seed)}"
                          + (" (required)" if "seed" not in item else "")
                          + f"; allowed: an integer in [0, {MAX_SEED}]")
    optional = item.get("optional", False)
    if not isinstance(optional, bool):
        raise ConfigError(f"{at}: key 'optional' has value {short_repr(optional)}; allowed: true or false")
    passes_on = item.get("passes_on", "final")
    if not isinstance(passes_on, str) or not WHICH.match(passes_on):
        raise ConfigError(f"{at}: key 'passes_on' has value {short_repr(passes_on)}; allowed: final, best or"
                          " checkpoint_<timesteps>")
    init_from = item.get("init_from")
    if "init_from" in item and not (isinstance(init_from, str) and init_from.strip()):
        raise ConfigError(f"{at}: key 'init_from' has value {short_repr(init_from)}; allowed: 'previous' (the agent"
                          " the stage before passes on) or the path of an agent directory (or no init_from: from"
                          " scratch)")
    changes = {k: copy.deepcopy(v) for k, v in item.items() if k not in STAGE_KEYS}
    if "distill" in item:
        return _distill_stage(item, at, i, name, seed, passes_on, optional, changes)
    zoo, settings = copy.deepcopy(zoo_block), copy.deepcopy(own)
    for key, value in changes.items():
        if key == "env_kwargs":
            if not isinstance(value, dict):
                raise ConfigError(f"{at}: key 'env_kwargs' has value {short_repr(value)}; allowed: a mapping of"
                                  " LizardEnv keywords (set key by key over the block's)")
            zoo["env_kwargs"] = {**(zoo.get("env_kwargs") or {}), **value}
        elif key in FILE_SCHEMA:
            zoo[key] = value
        else:
            settings[key] = value
    block = validate_block(env_id, resolved_block(env_id, zoo, settings, at), at)
    _check_passes_on(block, passes_on, at)
    return Stage(i, name, seed, init_from, passes_on, optional, changes, block=block)


def _distill_stage(item: dict, at: str, i: int, name: str, seed: int, passes_on: str, optional: bool,
                   changes: dict) -> Stage:
    options = item["distill"]
    check_settings(options, DISTILL_SCHEMA, f"{at}: distill")
    if changes:
        key = next(iter(changes))
        raise ConfigError(f"{at}: key {key!r} has value {short_repr(changes[key])} in a distill stage, which trains"
                          " no PPO; allowed: name, seed, distill, optional (and passes_on: final)")
    if "init_from" in item:
        raise ConfigError(f"{at}: key 'init_from' has value {short_repr(item['init_from'])} in a distill stage;"
                          " allowed: none (its teachers are distill's solid and granular options)")
    if passes_on != "final":
        raise ConfigError(f"{at}: key 'passes_on' has value {passes_on!r} in a distill stage; allowed: final (a"
                          " distillation writes only its final student)")
    return Stage(i, name, seed, None, passes_on, optional, {}, distill=copy.deepcopy(options))


def _check_passes_on(block: dict, which: str, at: str) -> None:
    total = block["n_timesteps"]
    if which == "best" and total < block["eval_freq"]:
        raise ConfigError(f"{at}: key 'passes_on' has value 'best' with n_timesteps {total} below eval_freq"
                          f" {block['eval_freq']}: no evaluation would run; allowed: final, or more steps")
    if which.startswith("checkpoint_"):
        n, freq = int(which.split("_")[1]), block["checkpoint_freq"]
        if not (0 < n <= total and n % freq == 0 and n % block["n_envs"] == 0):
            raise ConfigError(f"{at}: key 'passes_on' has value {which!r}, a checkpoint the run does not write (every"
                              f" {freq} steps up to n_timesteps {total}); allowed: final, best or"
                              f" checkpoint_<k x {freq}> up to {total}")


# ---------------------------------------------------------------- where each stage's files are
def default_out(env_id: str) -> Path:
    return Path("runs") / f"{env_id.split('/')[-1]}-stages"


@dataclass
class Planned:
    stage: Stage
    run: Path                     # the stage's run directory
    agent: Path                   # the agent made of the model it passes on
    init_dir: Path | None         # the agent it starts from
    state: str                    # "new", "resume", "finished"
    detail: str = ""              # what the state rests on
    n_timesteps: int | None = None  # resume: a new total for the run (the stage's, above the run's)


def stage_command(family: Family, stage: Stage, out: Path) -> list[str]:
    """The one-stage command (what a run records in meta.json, and what --dry-run prints)."""
    if stage.kind == "distill":
        cmd = ["terrainrun", "distill", "--env", family.env_id]
        for key, value in stage.distill.items():
            flag = "--" + key.replace("_", "-")
            cmd += [flag, *map(str, value)] if isinstance(value, list) else [flag, str(value)]
        return [*cmd, "--seed", str(stage.seed), "--out", str(out / stage.dirname)]
    return ["terrainrun", "train", "--config", str(family.path), "--stage", stage.name, "--out", str(out)]


def sequence_command(family: Family, out: Path | None = None) -> str:
    cmd = ["terrainrun", "train", "--config", str(family.path), "--stages"]
    if out is not None and Path(out) != default_out(family.env_id):
        cmd += ["--out", str(out)]
    return shlex.join(cmd)


def _agent_dir(family: Family, stage: Stage, out: Path) -> Path:
    return out / f"{stage.dirname}_agent" / family.env_id.split("/")[-1]


def _run_dir(family: Family, stage: Stage, out: Path, where: str) -> Path:
    name = family.env_id.split("/")[-1]
    kind_dir = out / stage.dirname / stage.kind
    others = sorted(p.name for p in kind_dir.glob(f"{name}_*") if p.name != f"{name}_1") if kind_dir.is_dir() else []
    if others:
        raise ConfigError(f"{where}: {str(kind_dir)!r} holds {', '.join(others)} besides the stage's run {name}_1;"
                          " allowed: the stage's one run (move the others away)")
    return kind_dir / f"{name}_1"


def plan(family: Family, stages: list[Stage], out: Path) -> list[Planned]:
    """Check everything the stages need before any of them runs, and say what each will do: its
    env builds, its inputs exist (teachers, the agent it starts from: made by an earlier stage of
    this call or already in ``out``), and a run already in ``out`` has the stage's settings."""
    from terrainrun.training.agents import inspect_agent
    from terrainrun.training.config import check_env_builds, load_config

    out = Path(out)
    running = {s.name for s in stages}
    planned = []
    for stage in stages:
        where = f"{family.path} [stage {stage.name!r}]"
        run, agent = _run_dir(family, stage, out, where), _agent_dir(family, stage, out)
        init_dir = None
        if stage.kind == "distill":
            config = stage.distill.get("config", "configs/ppo/lizard.yaml")
            load_config(config, family.env_id)
            for surface in ("solid", "granular", "crossing"):
                teacher = stage.distill.get(surface, DEFAULT_TEACHERS.get(surface))
                if teacher is not None:
                    _check_teacher(family.env_id, surface, teacher, inspect_agent(teacher).env_id, where)
            state, detail = _distill_state(run, where)
        else:
            check_env_builds(family.env_id, stage.block["env_kwargs"], where)
            if stage.init_from == PREVIOUS:
                before = family.previous(stage)
                init_dir = _agent_dir(family, before, out)
                if before.name not in running and not (init_dir / "model.zip").is_file():
                    raise ConfigError(f"{where}: init_from 'previous' is the agent of stage {before.name!r},"
                                      f" {str(init_dir)!r}, which does not exist; allowed: run the stages before it"
                                      f" first ({sequence_command(family, out)}, or --stage {before.name})")
            elif stage.init_from is not None:
                init_dir = Path(stage.init_from)
                if not init_dir.is_dir():
                    raise ConfigError(f"{where}: key 'init_from' has value {stage.init_from!r}, which is neither"
                                      " 'previous' nor an agent directory (it does not exist); allowed: 'previous'"
                                      " or the path of an agent directory")
                inspect_agent(init_dir)
            state, detail, total = _ppo_state(family, stage, run, where)
        planned.append(Planned(stage, run, agent, init_dir, state, detail, total if stage.kind == "ppo" else None))
    return planned


def wrong_teacher(student_env_id: str, surface: str, teacher_env_id: str) -> str | None:
    """None when an agent of ``teacher_env_id`` may teach a student of ``student_env_id`` on
    ``surface`` ("solid", "granular": an agent of that surface at the student's version;
    "crossing": of any id at that version, which share observation, action and reward); else what
    is allowed, in words (for the caller's error)."""
    from terrainrun.envs.registration import env_version, same_version_env_id

    if surface == "crossing":
        version = env_version(student_env_id)
        return None if env_version(teacher_env_id) == version else f"any {version} id"
    wanted = same_version_env_id(student_env_id, surface)
    return None if teacher_env_id == wanted else wanted


def _check_teacher(env_id: str, surface: str, teacher: str, teacher_env_id: str, where: str) -> None:
    allowed = wrong_teacher(env_id, surface, teacher_env_id)
    if allowed is not None:
        raise ConfigError(f"{where}: distill key {surface!r} has value {teacher!r}, an agent of {teacher_env_id};"
                          f" allowed: an agent of {allowed} (the version of {env_id})")


def _distill_state(run: Path, where: str) -> tuple[str, str]:
    if (run / "distill.json").is_file():
        return "finished", f"{run} (distill.json)"
    if run.exists():
        raise ConfigError(f"{where}: {str(run)!r} is incomplete (no distill.json: the distillation stopped);"
                          " allowed: remove it and run again (a distillation does not resume)")
    return "new", ""


def _ppo_state(family: Family, stage: Stage, run: Path, where: str) -> tuple[str, str, int | None]:
    """new / resume / finished, for a run directory of the stage, refusing one whose settings are
    not the stage's and a finished model that does not match the sha256 its run recorded."""
    import json

    from terrainrun.training.checkpoints import verify_recorded
    from terrainrun.training.train import (
        TRAINED_CONFIG,
        _changes,
        _effective,
        _finished,
        _shown,
        read_run_config,
        read_status,
    )

    if not run.exists():
        return "new", "", None
    env_id, cfg, seed = read_run_config(run)
    started = cfg
    try:
        rec = json.loads((run / TRAINED_CONFIG).read_text())
        if isinstance(rec, dict) and isinstance(rec.get("block"), dict):
            env_id, started, seed = rec.get("env_id"), rec["block"], rec.get("seed")
    except (OSError, ValueError):
        pass
    old, new = _effective(env_id, started, seed), _effective(family.env_id, stage.block, stage.seed)
    changed = list(_changes(old, new))
    if changed:
        raw_new = {"env id": family.env_id, "seed": stage.seed, **stage.block}
        raw_old = {"env id": env_id, "seed": seed, **started}
        items = [f"key {'.'.join(map(str, p))!r} was {_shown(raw_old, old, p)} and is now {_shown(raw_new, new, p)}"
                 for p in changed[:3]]
        more = f" (and {len(changed) - 3} more)" if len(changed) > 3 else ""
        raise ConfigError(f"{where}: its run {str(run)!r} was started with other settings: {'; '.join(items)}{more};"
                          " allowed: the settings it was started with (put them back), or a new run (move the run"
                          " away, or give another --out)")
    total, want = cfg["n_timesteps"], stage.block["n_timesteps"]
    if want < total:
        raise ConfigError(f"{where}: key 'n_timesteps' has value {want}, below the {total} its run {str(run)!r} was"
                          f" trained to; allowed: >= {total} (or move the run away to train the stage again)")
    status = read_status(run)
    if _finished(run) and want == total:
        files = [run / "model.zip"] + ([run / "vecnormalize.pkl"] if cfg["normalize"] else [])
        if not verify_recorded(files, status.get("sha256"), run / "status.json"):
            raise ConfigError(f"{where}: its run {str(run)!r} has a final model but status.json records no sha256 of"
                              " it (written before runs recorded them); allowed: a run that recorded them (move this"
                              " one away to train the stage again)")
        return "finished", f"{status.get('num_timesteps')} of {total} timesteps, sha256 checked", None
    have = status.get("num_timesteps")
    return "resume", f"{have if isinstance(have, int) else '?'} of {want} timesteps", (want if want != total else None)


# ---------------------------------------------------------------- dry run and run
def describe(family: Family, planned: list[Planned], out: Path, skipped: list[Stage] = ()) -> list[str]:
    """The dry run's lines: for each stage its command, state, start, changes and resolved block."""
    n = len(family.stages)
    lines = [f"terrainrun train: {len(planned)} stage(s) of {family.env_id} from {family.path} into {out}"
             " (dry run: nothing is trained or written)"]
    for p in planned:
        s = p.stage
        state = {"new": "to run", "resume": f"to resume ({p.detail})", "finished": f"finished ({p.detail}): skipped"}
        lines.append(f"stage {s.index}/{n} {s.name} [{s.kind}, seed {s.seed}]: {state[p.state]}: "
                     f"{shlex.join(stage_command(family, s, out))}")
        if s.kind == "ppo":
            before = family.previous(s) if s.init_from == PREVIOUS else None
            start = ("from scratch" if p.init_dir is None else
                     f"{p.init_dir} (the {before.passes_on} model of stage {before.name})" if before
                     else str(p.init_dir))
            lines.append(f"  init from: {start}")
            lines.append(f"  changes: {_flow(s.changes) if s.changes else 'none (the block as it is)'}")
            lines.append(f"  config: {_flow(s.block)}")
        else:
            lines.append(f"  distill: {_flow(s.distill)}")
        lines.append(f"  passes on: {s.passes_on} -> {p.agent}")
    for s in skipped:
        lines.append(f"stage {s.index}/{n} {s.name}: optional, not in the sequence (--stage {s.name} runs it)")
    if planned:
        lines.append(f"the agent: {planned[-1].agent}")
    return lines


def _flow(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=10**9).strip()


@contextmanager
def _stop_signals_as_usual(signals):
    """During a distillation (which polls no signal): SIGINT raises KeyboardInterrupt and SIGTERM /
    SIGHUP end the process, as without the training's handlers (an ignored signal stays ignored)."""
    saved = {}
    handle = getattr(signals, "_handle", None)
    for sig, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL),
                         (signal.SIGHUP, signal.SIG_DFL)):
        try:
            current = signal.getsignal(sig)
            if handle is not None and current == handle:
                saved[sig] = signal.signal(sig, default)
        except ValueError:                         # not the main thread
            pass
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)


def run_stages(family: Family, stages: list[Stage], out: Path, signals=None, log=None, run_distill=None) -> int:
    """Run ``stages`` of ``family`` in order into ``out`` (``plan`` first: nothing runs unless all
    of them can); 0 when all are done, 130 when a signal stopped one (run the command again to
    resume). ``run_distill(argv)`` runs a distill stage's one-stage command (``stage_command``:
    ``terrainrun distill ...``) as the command line does; the command line passes it in (the
    library does not import the command line), and a distill stage to run needs it."""
    from terrainrun.outputs import check_output_dir
    from terrainrun.training.runlock import RunLock
    from terrainrun.training.signals import SignalStop, say

    log = log or say
    out = Path(out)
    check_output_dir(out, "--out")
    signals = signals if signals is not None else SignalStop()
    again = sequence_command(family, out) if len(stages) > 1 else shlex.join(stage_command(family, stages[0], out))
    with signals:
        planned = plan(family, stages, out)
        if run_distill is None and any(p.stage.kind == "distill" and p.state != "finished" for p in planned):
            raise ValueError("run_stages: a distill stage is to run and no run_distill was given; allowed: the"
                             " command line's (terrainrun train --config FILE --stages)")
        out.mkdir(parents=True, exist_ok=True)
        with RunLock(out):
            for p in planned:
                if signals.received is not None:
                    return _stopped(log, p.stage, again)
                code = _run_one(family, p, out, signals, log, run_distill)
                if code:
                    return _stopped(log, p.stage, again)
                if not (p.agent / "model.zip").is_file():
                    _ship(p, log)
                if signals.received is not None:
                    return _stopped(log, p.stage, again)
    last = planned[-1]
    log(f"terrainrun train: the agent of stage {last.stage.name!r}: {last.agent}"
        + (f" (ship it: terrainrun evaluate --ship {last.run} --which {last.stage.passes_on} --out agents"
           " --seconds 4 --write-readme)" if last.stage is family.sequence()[-1] else ""))
    return 0


def _stopped(log, stage: Stage, again: str) -> int:
    log(f"terrainrun train: stopped at stage {stage.name!r}; run the same command again to go on from there: {again}")
    return 130


def _run_one(family: Family, p: Planned, out: Path, signals, log, run_distill) -> int:
    from terrainrun.training.train import read_status, resume, train

    s = p.stage
    head = f"terrainrun train: stage {s.index} {s.name}"
    if p.state == "finished":
        log(f"{head}: finished ({p.detail}): skipped")
        return 0
    if s.kind == "distill":
        argv = stage_command(family, s, out)
        log(f"{head}: {shlex.join(argv)}")
        with _stop_signals_as_usual(signals):
            run_distill(argv)
        return 0
    command = stage_command(family, s, out)
    if p.state == "resume":
        log(f"{head}: resuming {p.run} ({p.detail})")
        run = resume(p.run, n_timesteps=p.n_timesteps, command=command, signals=signals)
    else:
        log(f"{head}: training from {p.init_dir or 'scratch'} into {p.run}")
        run = train(family.env_id, s.block, s.seed, out / s.dirname, command=command, init_from=p.init_dir,
                    signals=signals)
    status = read_status(run)
    log(status.get("message", f"{head}: {run}"))
    return 130 if status.get("interrupted_by_signal") is not None or status.get("error") else 0


def _ship(p: Planned, log) -> None:
    from terrainrun.training.ship import ship

    agent = ship(p.run, p.agent.parent, p.stage.passes_on, log=log)
    log(f"terrainrun train: stage {p.stage.index} {p.stage.name}: its {p.stage.passes_on} model -> {agent}")


# ---------------------------------------------------------------- for the agent cards
def stages_command(env_id: str, root: Path, configs: str = "configs/ppo") -> str | None:
    """``terrainrun train --config <configs>/<file> --stages`` for the training file in ``root``'s
    ``configs`` directory that has stages for ``env_id``, or None."""
    for path in sorted((Path(root) / configs).glob("*.yaml")):
        try:
            if env_id in staged_env_ids(path):
                return f"terrainrun train --config {path.relative_to(root)} --stages"
        except (ValueError, OSError):          # ConfigError is a ValueError: not this file
            continue
    return None
