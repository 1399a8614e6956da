"""What a new user meets first: registered ids are the tasks, plain SB3 loading, pinned installs,
the README, play's videos, headless rendering and the CLI's help."""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from terrainrun.envs.registration import TASK_KWARGS, task_kwargs
from terrainrun.envs.task import TaskConfig

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "terrainrun/LizardSolid-v5"
TINY = {"n_timesteps": 256, "n_envs": 1, "vec_env": "dummy", "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "env_kwargs": {"randomize_morphology": True},
        "eval_freq": 128, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 256}


@pytest.fixture(scope="module")
def agent_dir(tmp_path_factory):
    """A tiny agent trained and shipped into a tmp agents/ directory as a user would."""
    from terrainrun.training.ship import ship
    from terrainrun.training.train import train

    tmp = tmp_path_factory.mktemp("front")
    run = train(ENV_ID, dict(TINY), 0, tmp / "runs", command=["terrainrun", "train"])
    return ship(run, tmp / "agents", "final")


# ---------------------------------------------------------------- ids are tasks
@pytest.mark.parametrize("env_id", list(TASK_KWARGS))
def test_registered_defaults_are_the_task_and_the_config_only_overrides(env_id):
    from terrainrun.training.config import load_config

    spec = gym.spec(env_id)
    assert spec.kwargs == TASK_KWARGS[env_id]
    assert TaskConfig().prior.cpg_gait != "handset"           # the tuned prior, not the placeholder
    cfg = load_config(ROOT / "configs/ppo/lizard.yaml", env_id)
    restated = set(cfg["env_kwargs"]) & set(TASK_KWARGS[env_id])
    assert not restated, f"configs/ppo/lizard.yaml restates registered task keywords {restated}"
    env = gym.make(env_id)
    try:
        for key, value in TASK_KWARGS[env_id].items():
            assert env.spec.kwargs[key] == value
        assert env.unwrapped.terrain == TASK_KWARGS[env_id]["terrain"]
    finally:
        env.close()


def test_task_kwargs_merge_and_reject_unknown_ids():
    kw = task_kwargs(ENV_ID, {"alpha": 2e5, "cpg_gait": "handset"})
    assert kw["alpha"] == 2e5 and kw["cpg_gait"] == "handset" and kw["terrain"] == "solid"
    assert "cpg_gait" not in TASK_KWARGS[ENV_ID]                        # not mutated
    with pytest.raises(KeyError, match="unknown env id"):
        task_kwargs("terrainrun/LizardSolid-v0")


def test_module_prefix_form_works_in_a_fresh_interpreter():
    code = ("import gymnasium as gym; e = gym.make('terrainrun:terrainrun/LizardGranular-v5');"
            "print(e.unwrapped.task.prior.residual_scale, e.unwrapped.task.prior.cpg_gait)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0.75", "animal_lifted_refined"]


@pytest.mark.integration
def test_training_records_env_id_full_kwargs_and_versions(agent_dir):
    from terrainrun.versions import NUMERICAL_PACKAGES

    meta = json.loads((agent_dir / "training_meta.json").read_text())
    assert meta["env_id"] == ENV_ID
    assert meta["env_kwargs"] == task_kwargs(ENV_ID, {"randomize_morphology": True})
    assert meta["env_kwargs_overrides"] == {"randomize_morphology": True}
    for name in ("python", *NUMERICAL_PACKAGES):
        assert meta["versions"][name], name
    block = yaml.safe_load((agent_dir / "config.yaml").read_text())[ENV_ID]
    assert block["env_kwargs"] == {"randomize_morphology": True}


@pytest.mark.integration
def test_loaded_agent_runs_on_its_own_task_keywords(agent_dir):
    from terrainrun.training.agents import load_agent

    agent = load_agent(agent_dir, log=lambda s: None)
    assert agent.env_kwargs == task_kwargs(ENV_ID, {"randomize_morphology": True})


@pytest.mark.integration
def test_plain_sb3_loading_acts_like_terrainrun(agent_dir):
    """PPO.load + VecNormalize.load on plain gym.make(id) gives the actions terrainrun's loader gives."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from terrainrun.training.agents import load_agent

    agent = load_agent(agent_dir, log=lambda s: None)
    venv = VecNormalize.load(str(agent_dir / "vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(ENV_ID)]))
    venv.training, venv.norm_reward = False, False
    model = PPO.load(agent_dir / "model.zip", device="cpu")
    venv.seed(3)
    obs = venv.reset()
    for _ in range(20):
        raw = venv.get_original_obs()[0]
        action, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(action[0], agent.act(raw), rtol=1e-6, atol=1e-6)
        obs, _, _, _ = venv.step(action)
    venv.close()


def _readme_snippet() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- loading-snippet -->\n```python\n(.*?)```", text, re.S)
    assert m, "README.md has no loading snippet (marked <!-- loading-snippet -->)"
    return m.group(1)


@pytest.mark.integration
def test_readme_loading_snippet_is_the_generated_one_and_runs(agent_dir):
    from terrainrun.training.agents import loading_snippet

    snippet = _readme_snippet()
    assert snippet == loading_snippet("agents/LizardSolid-v5", ENV_ID)
    assert len(snippet.strip().splitlines()) <= 15
    code = snippet.replace("agents/LizardSolid-v5", str(agent_dir)).replace("range(400)", "range(40)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert re.fullmatch(r"mean forward speed -?\d+\.\d\d m/s\n", out.stdout), out.stdout


@pytest.mark.integration
def test_agent_readme_shows_the_snippet(agent_dir, tmp_path):
    import shutil

    from terrainrun.analysis.evaluation import EvaluateOptions, evaluate_agent
    from terrainrun.cli.evaluate import command_block
    from terrainrun.training.agents import loading_snippet
    from terrainrun.training.card import write_agent_readme

    res = evaluate_agent(agent_dir, EvaluateOptions(episodes=1, seconds=0.05, seed=1000))
    copy = tmp_path / agent_dir.name
    shutil.copytree(agent_dir, copy)
    text = write_agent_readme(copy, res, block_of=command_block).read_text()
    assert "## Loading with plain stable-baselines3" in text
    assert loading_snippet(copy, ENV_ID).rstrip() in text
    assert "mujoco " in text and "stable-baselines3 " in text
    meta = json.loads((agent_dir / "training_meta.json").read_text())
    chain, r = [], meta.get("relabeled")
    while r:
        chain.insert(0, f"relabeled from `{r['from_env_id']}` to `{r['to_env_id']}`")
        r = r.get("earlier")
    positions = [text.index(line) for line in chain]   # every relabeling, oldest first
    assert positions == sorted(positions)


# ---------------------------------------------------------------- small CLI things
def test_short_run_warns_that_no_evaluation_runs():
    from terrainrun.training.train import warn_no_evaluation

    said = []
    assert warn_no_evaluation(1000, 25000, said.append)
    assert "below eval_freq 25000" in said[0] and "best/ stays empty" in said[0]
    assert not warn_no_evaluation(25000, 25000, said.append) and len(said) == 1


@pytest.mark.integration
def test_evaluate_prints_rounded_figures(agent_dir, capsys):
    from terrainrun.cli.main import main

    assert main(["evaluate", str(agent_dir), "--episodes", "1", "--seconds", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "regularity=" in out
    assert not re.search(r"\d\.\d{4,}", out), out
    lines = out.splitlines()
    assert lines[-1].startswith("verdict: ") and sum(line.startswith("verdict:") for line in lines) == 1
    assert any(line.startswith("legend: ") for line in lines)


def _course(speed: float, falls: int, bar: float, own: bool, n: int = 5) -> dict:
    episode = {"speed_m_per_s": speed, "fell": False, "seconds": 2.0, "lateral_drift_m": 0.01,
               "abs_lateral_drift_m": 0.01, "final_heading_deg": 3.0, "max_abs_heading_deg": 4.0,
               "periodic": True, "stride_regularity": 0.9, "diagonal_overlap": 0.8, "lateral_overlap": 0.2,
               "hind_phase_lag_stride_fraction": 0.5}
    return {"own_terrain": own, "mean_forward_speed_m_per_s": speed, "sd_forward_speed_m_per_s": 0.01,
            "falls": falls, "fall_rate_ci95": [0.0, 0.4], "bar_m_per_s": bar,
            "meets_bar": speed >= bar and falls == 0,
            "mean_abs_lateral_drift_cm": 1.0, "sd_abs_lateral_drift_cm": 0.0, "max_abs_lateral_drift_cm": 1.0,
            "lateral_drift_cm_per_m": 0.25,
            "mean_abs_final_heading_deg": 3.0, "sd_abs_final_heading_deg": 0.0, "max_abs_final_heading_deg": 3.0,
            "lateral_drift_bar_m": 0.10, "lateral_drift_bar_exceeded": 0, "meets_lateral_drift_bar": True,
            "episodes": [dict(episode, fell=k < falls) for k in range(n)]}


def test_evaluate_prints_a_legend_and_one_verdict_on_its_own_courses(capsys):
    """The console output ends with a legend of its abbreviations and one verdict line: the
    shipping bar on the agent's own courses (an other course is shown, not judged)."""
    from terrainrun.cli.evaluate import print_result

    res = {"courses": ["solid", "granular", "solid_to_granular"], "own_courses": ["solid", "granular"],
           "solid": _course(1.05, 0, 0.8, True), "granular": _course(0.95, 0, 0.8, True),
           "solid_to_granular": _course(0.3, 2, 0.6, False)}
    print_result(res)
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "verdict: meets the shipping bar on 2/2 own courses"
    assert sum(line.startswith("verdict:") for line in lines) == 1
    legend = " ".join(line for line in lines if line.startswith(("legend:", "        ")))
    for term in ("speed =", "bar", "own =", "other =", "drift =", "heading =", "straight =", "drift bar =",
                 "regularity =", "periodic:",
                 "LF|RH, RF|RH =", "hind lag =", "30%", "0.70"):
        assert term in legend, term
    res["granular"] = _course(0.62, 1, 0.8, True)
    print_result(res)
    assert capsys.readouterr().out.splitlines()[-1] == (
        "verdict: does not meet the shipping bar (met on 1/2 own courses): granular speed 0.620 < 0.8 m/s"
        " and 1/5 falls")
    res = {"courses": ["solid", "granular"], "own_courses": ["solid"], "solid": _course(0.9, 1, 0.8, True),
           "granular": _course(0.1, 0, 0.8, False)}
    print_result(res)
    assert capsys.readouterr().out.splitlines()[-1] == (
        "verdict: does not meet the shipping bar (met on 0/1 own course): solid 1/5 falls")


# ---------------------------------------------------------------- versions at loading
def _recorded(agent: str = "LizardSolid-v5") -> dict:
    return json.loads((ROOT / "agents" / agent / "training_meta.json").read_text())["versions"]


def test_loading_an_agent_says_in_one_line_when_its_versions_differ(monkeypatch):
    """load_agent compares the installed mujoco, torch and stable-baselines3 with the versions its
    training recorded: nothing when they match, one line naming each that differs."""
    from terrainrun.training import agents

    recorded = _recorded()
    same = {name: recorded[name] for name in agents.VERSION_CHECKED}
    from terrainrun import common

    monkeypatch.setattr(common, "_NOTICED", set())
    monkeypatch.setattr(agents, "installed_versions", lambda packages=agents.VERSION_CHECKED: dict(same))
    said = []
    agents.load_agent(ROOT / "agents/LizardSolid-v5", log=said.append)
    assert said == []
    newer = {**same, "mujoco": "4.1.0", "torch": "2.14.0"}
    monkeypatch.setattr(agents, "installed_versions", lambda packages=agents.VERSION_CHECKED: dict(newer))
    agent = agents.load_agent(ROOT / "agents/LizardSolid-v5", log=said.append)
    assert agent.env_id == "terrainrun/LizardSolid-v5"
    assert len(said) == 1 and "\n" not in said[0]
    assert said[0].startswith("terrainrun: notice: ")
    assert f"mujoco {recorded['mujoco']} (installed: 4.1.0)" in said[0]
    assert f"torch {recorded['torch']} (installed: 2.14.0)" in said[0]
    assert "stable-baselines3" not in said[0]
    assert "a mujoco minor version changes the dynamics" in said[0]
    agents.load_agent(ROOT / "agents/LizardSolid-v5", log=said.append)
    assert len(said) == 1                                  # once per agent directory and process


def test_version_differences_ignore_build_labels_and_unrecorded_packages():
    from terrainrun.training.agents import version_differences, version_line

    recorded = {"mujoco": "4.0.1", "torch": "2.13.0+cpu", "stable-baselines3": "2.9.2"}
    assert version_differences(recorded, {"mujoco": "4.0.1", "torch": "2.13.0", "stable-baselines3": "2.9.2"}) == []
    assert version_differences({"mujoco": "4.0.1"}, {"mujoco": "4.0.1", "torch": "9"}) == []
    assert version_differences({}, {"mujoco": "5.0.0"}) == []
    patch = version_differences(recorded, {"mujoco": "4.0.2", "torch": "2.13.0+cpu", "stable-baselines3": "2.10.0"})
    assert patch == [("mujoco", "4.0.1", "4.0.2"), ("stable-baselines3", "2.9.2", "2.10.0")]
    assert "changes the dynamics" not in version_line(Path("a"), patch)
    minor = version_differences(recorded, {"mujoco": "4.1.0", "torch": "2.13.0+cpu", "stable-baselines3": None})
    assert minor == [("mujoco", "4.0.1", "4.1.0"), ("stable-baselines3", "2.9.2", "not installed")]
    assert "a mujoco minor version changes the dynamics" in version_line(Path("a"), minor)


def _parsers():
    from terrainrun.cli.main import build_parser

    todo, out = [("terrainrun", build_parser())], []
    while todo:
        name, parser = todo.pop()
        out.append((name, parser))
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo += [(f"{name} {n}", p) for n, p in action.choices.items()]
    return out


def test_help_is_plain_text_and_every_option_has_help():
    for name, parser in _parsers():
        text = parser.format_help()
        assert "`" not in text, f"{name} --help shows backticks"
        for action in parser._actions:
            if action.dest != "help" and not isinstance(action, argparse._SubParsersAction):
                assert action.help, f"{name}: {action.option_strings or action.dest} has no help"


def test_help_shows_defaults():
    from terrainrun.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = sub.choices["evaluate"].format_help()
    assert "(default: 1000)" in text and "(default: 5)" in text


# ---------------------------------------------------------------- play and videos
def test_play_default_video_is_outside_the_agent(tmp_path, monkeypatch):
    from terrainrun.cli.play import default_video_path

    monkeypatch.chdir(tmp_path)
    path = default_video_path(ROOT / "agents" / "LizardSolid-v5", "solid")
    assert path == Path("play") / "LizardSolid-v5_solid.gif"
    assert "agents" not in path.parts


@pytest.mark.integration
def test_play_writes_a_real_time_gif_in_the_current_directory(agent_dir, tmp_path, monkeypatch, capsys):
    from PIL import Image

    from terrainrun.cli.main import main

    before = sorted(p.name for p in agent_dir.iterdir())
    monkeypatch.chdir(tmp_path)
    assert main(["play", str(agent_dir), "--seconds", "0.1"]) == 0
    gif = tmp_path / "play" / f"{agent_dir.name}_solid.gif"
    assert gif.is_file() and sorted(p.name for p in agent_dir.iterdir()) == before
    im = Image.open(gif)
    assert b"real time" in im.info["comment"]
    durations = []
    for k in range(im.n_frames):
        im.seek(k)
        durations.append(im.info["duration"])
    assert set(durations) == {20}                     # 50 frames per simulated second, real time
    assert "real time" in capsys.readouterr().out


def test_gif_slow_motion_and_mp4(tmp_path):
    import imageio.v2 as imageio
    from PIL import Image

    from terrainrun.video import write_video

    frames = [np.full((48, 64, 3), 12 * k, np.uint8) for k in range(20)]   # 100 frames per simulated s
    info = write_video(tmp_path / "slow.gif", frames, 100.0, slow_motion=3)
    assert info["frames"] == 10 and "3x slow motion" in info["timing"]
    im = Image.open(tmp_path / "slow.gif")
    assert im.info["duration"] == 60 and b"3x slow motion" in im.info["comment"]
    write_video(tmp_path / "clip.mp4", frames, 100.0)
    meta = imageio.get_reader(tmp_path / "clip.mp4").get_meta_data()
    assert meta["fps"] == 50.0


def test_mp4_without_ffmpeg_is_refused_before_any_work(tmp_path, monkeypatch):
    from terrainrun.video import VideoError, check_writer

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)     # import fails
    with pytest.raises(VideoError, match="MP4 needs ffmpeg from the imageio-ffmpeg package"):
        check_writer(tmp_path / "a.mp4")
    check_writer(tmp_path / "a.gif")
    with pytest.raises(VideoError, match="allowed: .gif, .mp4"):
        check_writer(tmp_path / "a.avi")


# ---------------------------------------------------------------- rendering
def _finder(*present):
    return lambda name: f"lib{name}.so" if name in present else None


def test_gl_backend_is_chosen_when_unset():
    from terrainrun.rendering import ensure_gl_backend

    env = {}
    assert ensure_gl_backend(env, "linux", _finder("EGL", "OSMesa")) == "egl"
    assert env == {"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    env = {}
    assert ensure_gl_backend(env, "linux", _finder("OSMesa")) == "osmesa" and env["MUJOCO_GL"] == "osmesa"
    env = {"MUJOCO_GL": "glfw"}
    assert ensure_gl_backend(env, "linux", _finder()) == "glfw" and env == {"MUJOCO_GL": "glfw"}
    assert ensure_gl_backend({}, "darwin", _finder()) is None
    assert ensure_gl_backend({"DISPLAY": ":0"}, "linux", _finder()) is None


def test_gl_backend_errors_say_what_to_install():
    from terrainrun.rendering import RenderingSetupError, ensure_gl_backend

    with pytest.raises(RenderingSetupError, match="apt-get install libegl1 .*apt-get install libosmesa6"):
        ensure_gl_backend({}, "linux", _finder())
    with pytest.raises(RenderingSetupError, match=r"MUJOCO_GL=osmesa but libOSMesa is not installed.*libosmesa6"
                                                  r".*MUJOCO_GL=egl \(its library is installed\)"):
        ensure_gl_backend({"MUJOCO_GL": "osmesa"}, "linux", _finder("EGL"))


def test_rendering_without_mujoco_gl_works_in_a_fresh_interpreter():
    """gym.make(id, render_mode=...) picks a headless backend itself; check_env passes."""
    import os

    if not __import__("ctypes.util").util.find_library("EGL"):
        pytest.skip("no libEGL on this machine")
    code = ("import gymnasium as gym; from gymnasium.utils.env_checker import check_env;"
            "env = gym.make('terrainrun/LizardSolid-v5', render_mode='rgb_array', width=64, height=48);"
            "env.reset(seed=0); f = env.render(); check_env(env.unwrapped, skip_render_check=False);"
            "import os; print(f.shape, os.environ['MUJOCO_GL'])")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, cwd=ROOT, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("(48, 64, 3) egl")


# ---------------------------------------------------------------- installs and README
def _pins() -> dict:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower().replace("_", "-")] = version
    return pins


def test_constraints_pin_every_numerical_package_and_the_install_uses_them():
    from importlib import metadata

    from terrainrun.versions import NUMERICAL_PACKAGES

    pins = _pins()
    for name in (*NUMERICAL_PACKAGES, "imageio", "imageio-ffmpeg"):
        assert name in pins, f"constraints.txt does not pin {name}"
        installed = metadata.version(name).split("+")[0]
        assert installed == pins[name], f"{name} {installed} installed, constraints.txt pins {pins[name]}"
    assert '.venv/bin/pip install -c constraints.txt -e ".[dev]"' in (ROOT / "README.md").read_text()
    assert re.search(r'\.venv/bin/pip install (--quiet )?-c constraints\.txt -e "\.\[dev\]"',
                     (ROOT / ".ci/run").read_text())


def test_readme_is_a_short_front_door():
    text = (ROOT / "README.md").read_text()
    lines = text.splitlines()
    assert len(lines) <= 200
    assert ".venv/bin/python -m pytest -q" in text                     # CI runs exactly this
    assert ".venv/bin/terrainrun validate all" in text
    for link in re.findall(r"\]\(([^)#]+)", text):
        if not link.startswith("http"):
            assert (ROOT / link).exists(), f"README links to missing {link}"
    for doc in ("docs/validation/validation.md", "docs/report/report.md", "docs/training.md"):
        assert f"]({doc})" in text


def test_no_history_narration_outside_the_changelog():
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], capture_output=True,
                           text=True, cwd=ROOT).stdout.split()      # new files too; a deleted one is skipped below
    pattern = re.compile(r"\bsessions?\b|\bround [0-9]+\b", re.I)
    offenders = []
    for name in files:
        if name == "CHANGELOG.md" or name.startswith("tests/") or not name.endswith((".md", ".py", ".yaml", ".toml")):
            continue
        if not (ROOT / name).is_file():                 # deleted in the working tree, not yet in git
            continue
        for k, line in enumerate((ROOT / name).read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{name}:{k}: {line.strip()[:80]}")
    assert not offenders, "\n".join(offenders)


def test_evaluation_bars_by_agent_and_course():
    """0.8 m/s on pure terrain and on a transition agent's own track, 0.6 m/s over the multi-terrain
    agent's transitions (and a transition agent's other order)."""
    from terrainrun.analysis.evaluation import bar_m_per_s

    for env_id in ("terrainrun/LizardSolid-v5", "terrainrun/LizardMultiTerrain-v5", "terrainrun/LizardTransition-v5"):
        assert bar_m_per_s(env_id, "solid") == bar_m_per_s(env_id, "granular") == 0.8
    assert bar_m_per_s("terrainrun/LizardTransition-v5", "solid_to_granular") == 0.8
    assert bar_m_per_s("terrainrun/LizardTransition-v5", "granular_to_solid") == 0.6
    for course in ("solid_to_granular", "granular_to_solid"):
        assert bar_m_per_s("terrainrun/LizardMultiTerrain-v5", course) == 0.6


def test_ship_a_checkpoint_and_refuse_a_bad_which(tmp_path):
    """--which checkpoint_<timesteps> ships that checkpoint's model and statistics; a malformed
    or missing one is refused before anything is copied, naming what the run has."""
    from terrainrun.training.ship import ship
    from terrainrun.training.train import train

    run = train(ENV_ID, dict(TINY), 0, tmp_path / "runs", command=["terrainrun", "train"])
    dest = ship(run, tmp_path / "agents", "checkpoint_256")
    assert (dest / "model.zip").read_bytes() == (run / "checkpoints" / "checkpoint_256.zip").read_bytes()
    assert (dest / "vecnormalize.pkl").read_bytes() == (
        run / "checkpoints" / "checkpoint_256_vecnormalize.pkl").read_bytes()
    assert json.loads((dest / "shipped.json").read_text())["which"] == "checkpoint_256"
    with pytest.raises(ValueError, match=r"--which has value 'latest'; allowed: best, final or checkpoint_<timesteps>"):
        ship(run, tmp_path / "other", "latest")
    missing = r"--which has value 'checkpoint_9'.*the run's checkpoints: checkpoint_256"
    with pytest.raises(FileNotFoundError, match=missing):
        ship(run, tmp_path / "other", "checkpoint_9")
    assert not (tmp_path / "other").exists()


def test_readme_summary_of_the_report_is_the_generated_report():
    """The README's agreement, findings and board storage numbers are docs/report/metrics.json's
    (regenerate both with `terrainrun report --agents agents/ --out docs/report`)."""
    root = Path(__file__).resolve().parents[1]
    readme = " ".join((root / "README.md").read_text().split())
    doc = json.loads((root / "docs" / "report" / "metrics.json").read_text())
    overall = doc["agreement"]["overall"]
    reproduced = sum(f["status"] == "reproduced" for f in doc["headline_findings"])
    storage = doc["solid"]["E_storage"]["sim"][0]
    n_findings = len(doc["headline_findings"])
    assert f"puts {overall['within']} of {overall['of']} Table 2/3 entries" in readme
    assert f"reproduces {reproduced} of the {n_findings} headline findings" in readme
    assert f"its tendon stores {storage:.3f} E_td at mid-stance" in readme
    # each figure with its spread over the report's sets of individuals, and the CPU that made them
    from terrainrun.analysis.spread import range_text

    sp = doc["spread"]
    assert sp["n_sets"] >= 5 and f"the first of {sp['n_sets']} sets of {doc['info']['individuals']} individuals" \
        in readme
    assert f"on an {doc['info']['versions']['cpu']}" in readme
    assert f"({range_text(sp['agreement']['overall'])} over the sets)" in readme
    lo, hi = sp["findings_reproduced"]["min"], sp["findings_reproduced"]["max"]
    assert (f"({lo} in every set" if lo == hi else f"({lo}-{hi} over the sets") in readme
    flips = [f for f, v in sp["findings"].items() if v["flips"]]
    assert ("no finding's verdict flips" in readme) == (not flips)
    second = doc["solid"]["touchdown_in_prior_early_swing_share"]["sim"][0]
    second_range = range_text(sp["entries"]["solid/touchdown_in_prior_early_swing_share"]["sim_mean"], "{:.2g}")
    assert f"and {second:.2f} of its touchdowns ({second_range}) are a second landing" in readme
    storage_range = range_text(sp["entries"]["solid/E_storage"]["sim_mean"], "{:.2g}")
    assert f"E_td at mid-stance ({storage_range})" in readme


def test_readme_falls_are_the_generated_evaluations_with_their_intervals():
    """The README's 100-individual figures are docs/evaluation/*.json's (regenerate with
    `terrainrun evaluate agents/<id> --episodes 100 --seconds 4 --seed 100 --json > docs/evaluation/<id>.json`)."""
    root = Path(__file__).resolve().parents[1]
    readme = " ".join((root / "README.md").read_text().split())

    def course(agent, name):
        doc = json.loads((root / "docs" / "evaluation" / f"{agent}.json").read_text())
        assert doc["episodes"] == 100 and doc["seed"] == 100 and doc["seconds"] == 4.0 and doc["versions"]["cpu"]
        r = doc[name]
        lo, hi = (100 * x for x in r["fall_rate_ci95"])
        return r, f"({lo:.1f}-{hi:.1f}%)"

    solid, ci = course("LizardSolid-v5", "solid")
    assert f"the solid specialist falls in {solid['falls']} of 100 episodes {ci}" in readme
    board, ci = course("LizardMultiTerrain-v5", "solid")
    sand, sand_ci = course("LizardMultiTerrain-v5", "granular")
    assert (f"({board['mean_forward_speed_m_per_s']:.2f} +- {board['sd_forward_speed_m_per_s']:.2f} m/s on the board, "
            f"{sand['mean_forward_speed_m_per_s']:.2f} +- {sand['sd_forward_speed_m_per_s']:.2f} on sand) in "
            f"{board['falls']} of 100 on the board {ci}, {sand['falls']} on sand {sand_ci}") in readme
    s2g, ci = course("LizardMultiTerrain-v5", "solid_to_granular")
    assert f"{s2g['falls']} from board to sand {ci}" in readme
    edge, ci = course("LizardMultiTerrain-v5", "granular_to_solid")
    standing = [e for e in edge["episodes"] if not e["fell"]]
    slow = sum(e["speed_m_per_s"] < 0.6 for e in standing)
    back = sum(abs(e["final_heading_deg"]) > 90 for e in standing)
    assert (f"{edge['falls']} at the sand-to-board edge {ci}, where {slow} more stay below 0.6 m/s ({back} of them "
            "turned back)") in readme
