"""No pickle from disk runs code, and shipping is a transaction.

A planted ``__reduce__`` payload (a pickle that creates a marker file when unpickled) in an
agent's or a run's files never runs: not on load_agent, evaluate, play, --init-from, ship or
resume; a changed checkpoint file is one clear error naming it (not a skipped checkpoint); the
safe loader acts exactly as plain stable-baselines3 on the shipped agents; a ship replaces the
whole agent directory and its manifest lines at once, or nothing.
"""
from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.files import CheckpointError, IntegrityError, sha256_file

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "terrainrun/LizardSolid-v5"
assert ENV_ID in ENV_IDS
TINY = {"n_timesteps": 512, "n_envs": 1, "vec_env": "dummy", "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "eval_freq": 256, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 256}
SHORT = ["--episodes", "1", "--seconds", "0.05"]
QUIET = {"log": lambda s: None}


class _Payload:
    """Unpickling it calls ``open(marker, "w")``: it creates the marker file."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _live(data: bytes, marker: Path) -> bytes:
    """``data``, after checking that a plain unpickle of it runs the payload (so the test can fail)."""
    import cloudpickle

    obj = cloudpickle.loads(data)
    getattr(obj, "old_reward", obj).close()                   # the file the payload opened
    assert marker.exists(), "the payload did not run under a plain unpickle"
    marker.unlink()
    return data


def _payload_pickle(marker: Path) -> bytes:
    return _live(pickle.dumps(_Payload(marker)), marker)


def _vecnormalize_with_payload(path: Path, marker: Path) -> bytes:
    """The VecNormalize of ``path`` with the payload in one of its fields (a planted file that
    still looks like statistics)."""
    from terrainrun.training.checkpoints import load_vecnormalize_stats

    vn = load_vecnormalize_stats(path)
    vn.class_attributes, vn.returns = {}, None
    vn.old_reward = _Payload(marker)
    return _live(pickle.dumps(vn), marker)


def _vecnormalize_changed(path: Path) -> bytes:
    """The VecNormalize of ``path`` with other statistics: a well-formed file, not the one the run wrote."""
    from terrainrun.training.checkpoints import load_vecnormalize_stats

    vn = load_vecnormalize_stats(path)
    vn.class_attributes, vn.returns = {}, None
    vn.obs_rms.mean = vn.obs_rms.mean + 1.0
    return pickle.dumps(vn)


def _zip_with(path: Path, member: str, data: bytes) -> None:
    """Rewrite the zip at ``path`` with ``member`` replaced by ``data``."""
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    members[member] = data
    with zipfile.ZipFile(path, "w") as zf:
        for n, d in members.items():
            zf.writestr(n, d)


def _plant_in_zip_data(path: Path, marker: Path, field: str = "lr_schedule") -> None:
    """A cloudpickled field of the zip's 'data' replaced by the payload (what PPO.load deserializes)."""
    with zipfile.ZipFile(path) as zf:
        data = json.loads(zf.read("data"))
    data[field] = {":type:": "<class 'function'>",
                   ":serialized:": base64.b64encode(_payload_pickle(marker)).decode()}
    _zip_with(path, "data", json.dumps(data).encode())


def _plant_in_policy_pth(path: Path, marker: Path) -> None:
    import io

    import torch

    buf = io.BytesIO()
    torch.save({"weights": _Payload(marker)}, buf)
    torch.load(io.BytesIO(buf.getvalue()), weights_only=False)       # live under a plain torch.load
    assert marker.exists()
    marker.unlink()
    _zip_with(path, "policy.pth", buf.getvalue())


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished 512-step run (best/ at 256 or 512, checkpoints at 256 and 512)."""
    from terrainrun.training.train import train

    return train(ENV_ID, dict(TINY), 0, tmp_path_factory.mktemp("runs"), command=["terrainrun", "train"])


@pytest.fixture
def run(finished_run, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(finished_run, dst)
    return dst


@pytest.fixture
def agents(run, tmp_path):
    """``<tmp>/agents/`` with the run shipped as LizardSolid-v5 (covered by its SHA256SUMS), a card
    and a GIF beside it."""
    from terrainrun.training.ship import ship

    dest = ship(run, tmp_path / "agents", "final", **QUIET)
    (dest / "README.md").write_text("# the old card\n")
    (dest / "play_solid.gif").write_bytes(b"GIF89a old")
    return dest.parent


@pytest.fixture
def marker(tmp_path):
    return tmp_path / "PAYLOAD_RAN"


# ---------------------------------------------------------------- the restricted unpickler
def test_restricted_unpickler_refuses_names_calls_and_class_changes(marker):
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import VecNormalize

    from terrainrun.training.safeload import restricted_loads

    with pytest.raises(IntegrityError, match=r"x\.pkl: not loaded: it names (io|builtins)\.open"):
        restricted_loads(_payload_pickle(marker), "x.pkl")
    assert not marker.exists()

    class CallsAClass:
        def __reduce__(self):
            return (VecNormalize, (None,))

    with pytest.raises(IntegrityError, match="it calls VecNormalize"):
        restricted_loads(pickle.dumps(CallsAClass()), "x.pkl")
    update = RunningMeanStd.update
    sets_class_attr = (b"cstable_baselines3.common.running_mean_std\nRunningMeanStd\n"
                       b"(N}S'update'\nI1\nstb.")
    with pytest.raises(IntegrityError, match="it sets attributes of a class"):
        restricted_loads(sets_class_attr, "x.pkl")
    assert RunningMeanStd.update is update
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        restricted_loads(pickle.dumps({"a": np.arange(3)})[:-5], "x.pkl")
    got = restricted_loads(pickle.dumps({"a": np.arange(3.0), "r": np.random.default_rng(1)}), "x.pkl")
    assert got["a"].tolist() == [0.0, 1.0, 2.0] and got["r"].integers(100) == np.random.default_rng(1).integers(100)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "agents").iterdir() if (p / "model.zip").is_file()))
def test_shipped_agents_read_as_data_equal_plain_sb3(name):
    """The safe loader (policy from the zip's saved spaces and keywords, weights by
    torch.load(weights_only=True), statistics from normalization.json) gives bit-identical actions
    to PPO.load + VecNormalize.load, and the same statistics; normalization.json was written from
    the agent's (manifest-checked) vecnormalize.pkl."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from terrainrun.training.agents import load_agent

    d = ROOT / "agents" / name
    notices = []
    agent = load_agent(d, log=notices.append)
    assert not any("SHA256SUMS" in n for n in notices)             # covered by agents/SHA256SUMS
    assert json.loads((d / "normalization.json").read_text())["source_sha256"] == sha256_file(d / "vecnormalize.pkl")
    venv = VecNormalize.load(str(d / "vecnormalize.pkl"),
                             DummyVecEnv([lambda: gym.make(agent.env_id, **agent.env_kwargs)]))
    venv.training, venv.norm_reward = False, False
    np.testing.assert_array_equal(agent.obs_rms.mean, venv.obs_rms.mean)
    np.testing.assert_array_equal(agent.obs_rms.var, venv.obs_rms.var)
    assert (agent.clip_obs, agent.epsilon) == (venv.clip_obs, venv.epsilon)
    model = PPO.load(d / "model.zip", device="cpu")
    assert model.observation_space == agent.model.observation_space and model.action_space == agent.model.action_space
    venv.seed(7)
    obs = venv.reset()
    for _ in range(30):
        expected, _ = model.predict(obs, deterministic=True)
        np.testing.assert_array_equal(agent.act(venv.get_original_obs()[0]), expected[0])   # tolerance 0
        obs, _, _, _ = venv.step(expected)
    venv.close()


# ---------------------------------------------------------------- agents: load, evaluate, play, init-from
PLANTS = {
    "vecnormalize.pkl replaced": lambda d, m: (d / "vecnormalize.pkl").write_bytes(_payload_pickle(m)),
    "vecnormalize.pkl field": lambda d, m: (d / "vecnormalize.pkl").write_bytes(
        _vecnormalize_with_payload(d / "vecnormalize.pkl", m)),
    "model.zip data field": lambda d, m: _plant_in_zip_data(d / "model.zip", m),
    "model.zip policy.pth": lambda d, m: _plant_in_policy_pth(d / "model.zip", m),
}


@pytest.fixture
def loose_agent(agents, tmp_path):
    """A copy of the shipped agent that no manifest covers, without normalization.json (so the
    pickle itself is what terrainrun reads)."""
    d = tmp_path / "loose" / "LizardSolid-v5"
    shutil.copytree(agents / "LizardSolid-v5", d)
    (d / "normalization.json").unlink()
    return d


@pytest.mark.parametrize("plant", list(PLANTS))
def test_planted_payload_in_an_agent_never_runs(loose_agent, marker, plant, tmp_path, capsys):
    from terrainrun.cli.main import main
    from terrainrun.training.agents import inspect_agent, load_agent
    from terrainrun.training.train import train

    PLANTS[plant](loose_agent, marker)
    planted = "vecnormalize.pkl" if "vecnormalize" in plant else "model.zip"
    with pytest.raises(IntegrityError, match=rf"{planted}.*: not loaded"):
        inspect_agent(loose_agent, **QUIET)                # what distill, sweep and the Zoo layout check first
    with pytest.raises(IntegrityError, match=rf"{planted}.*: not loaded"):
        load_agent(loose_agent, **QUIET)                   # evaluate, play, report, experiments, distill's teachers
    assert not marker.exists()
    for argv in (["evaluate", str(loose_agent), *SHORT], ["play", str(loose_agent), "--no-video", "--seconds", "0.05"]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert planted in err[-1] and ": not loaded" in err[-1] and err[-1].startswith(f"terrainrun {argv[0]}: error:")
        assert not marker.exists()
    out = tmp_path / "finetune"
    with pytest.raises(IntegrityError, match=planted):
        train(ENV_ID, dict(TINY), 0, out, init_from=loose_agent)
    assert not marker.exists() and not out.exists()          # refused before the run directory


def test_statistics_json_must_come_from_the_pickle_beside_it(agents):
    from terrainrun.training.agents import load_agent
    from terrainrun.training.manifest import write_manifest

    d = agents / "LizardSolid-v5"
    (d / "vecnormalize.pkl").write_bytes(_vecnormalize_changed(d / "vecnormalize.pkl"))
    write_manifest(agents)                                # a manifest that agrees does not make them belong together
    with pytest.raises(IntegrityError, match=r"normalization.json' was written from another vecnormalize.pkl"):
        load_agent(d, **QUIET)


# ---------------------------------------------------------------- ship
def _leftovers(agents: Path) -> list[str]:
    return [p.name for p in agents.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("which, planted, recorded", [
    ("best", "best/best_vecnormalize.pkl", False),
    ("best", "best/best_vecnormalize.pkl", True),           # best.json with the run's hashes (the run records them)
    ("best", "best/best_model.zip", False),
    ("best", "best/best_model.zip", True),
    ("checkpoint_256", "checkpoints/checkpoint_256_vecnormalize.pkl", True),
    ("final", "vecnormalize.pkl", False),
    ("final", "vecnormalize.pkl", True),
    ("final", "model.zip:policy.pth", False),
    ("final", "model.zip:policy.pth", True),
])
def test_ship_of_a_planted_run_file_never_runs_it_and_keeps_the_old_agent(run, agents, marker, which, planted,
                                                                          recorded, capsys):
    from terrainrun.cli.main import main
    from terrainrun.training.checkpoints import file_hashes

    planted, _, member = planted.partition(":")
    path = run / planted
    record = {"best": run / "best" / "best.json", "final": run / "status.json"}.get(which)
    if record is not None:
        doc = json.loads(record.read_text())
        if recorded:                                      # the hashes the run records
            assert doc["sha256"] == file_hashes(*sorted(p for p in record.parent.iterdir()
                                                        if p.name in doc["sha256"]))
        else:                                             # a run made before runs recorded them
            doc.pop("sha256")
        record.write_text(json.dumps(doc))
    if member:
        _plant_in_policy_pth(path, marker)
    elif path.suffix == ".zip":
        _plant_in_zip_data(path, marker)
    else:
        path.write_bytes(_vecnormalize_with_payload(path, marker))
    before = _snapshot(agents)
    capsys.readouterr()
    assert main(["evaluate", "--ship", str(run), "--which", which, "--out", str(agents), *SHORT]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert path.name in err[-1] and err[-1].startswith("terrainrun evaluate: error:")
    assert ("has sha256" in err[-1]) if recorded else (": not loaded" in err[-1])
    assert not marker.exists()
    assert _snapshot(agents) == before                    # the old agent, its card, GIF and SHA256SUMS
    assert _leftovers(agents) == []


def test_failed_evaluation_of_the_candidate_leaves_the_old_agent_byte_identical(run, agents, monkeypatch, capsys):
    import terrainrun.analysis.evaluation as E
    from terrainrun.cli.main import main

    def fails(*args, **kwargs):
        raise RuntimeError("the candidate's evaluation failed")

    before = _snapshot(agents)
    monkeypatch.setattr(E, "evaluate_agent", fails)
    assert main(["evaluate", "--ship", str(run), "--which", "best", "--out", str(agents), *SHORT]) == 2
    err = capsys.readouterr().err
    assert "not shipped" in err and "evaluation failed" in err
    assert _snapshot(agents) == before and _leftovers(agents) == []


def test_failed_manifest_write_puts_the_old_agent_back(run, agents, monkeypatch):
    import terrainrun.training.files as F
    from terrainrun.training.ship import ship

    before = _snapshot(agents)

    def disk_full(path, data):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(F, "atomic_write_bytes", disk_full)
    with pytest.raises(OSError, match="No space left"):
        ship(run, agents, "best", **QUIET)
    assert _snapshot(agents) == before and _leftovers(agents) == []
    (agents / "SHA256SUMS").write_text("not a manifest line\n")           # unreadable: refused before any move
    monkeypatch.undo()
    before = _snapshot(agents)
    with pytest.raises(CheckpointError, match="malformed line"):
        ship(run, agents, "best", **QUIET)
    assert _snapshot(agents) == before and _leftovers(agents) == []


def test_ship_replaces_the_agent_with_every_file_beside_it(run, agents, capsys):
    from terrainrun.cli.main import main
    from terrainrun.training.agents import load_agent
    from terrainrun.training.manifest import read_manifest

    dest = agents / "LizardSolid-v5"
    (dest / "stale.txt").write_text("from the old agent")
    assert main(["evaluate", "--ship", str(run), "--which", "best", "--out", str(agents), *SHORT]) == 0
    names = sorted(p.name for p in dest.iterdir())
    assert "README.md" not in names and "play_solid.gif" not in names and "stale.txt" not in names
    assert {"model.zip", "vecnormalize.pkl", "normalization.json", "config.yaml", "shipped.json"} <= set(names)
    assert (dest / "model.zip").read_bytes() == (run / "best" / "best_model.zip").read_bytes()
    assert json.loads((dest / "shipped.json").read_text())["which"] == "best"
    listed = read_manifest(agents / "SHA256SUMS")
    assert {k: v for k, v in listed.items() if k.startswith("LizardSolid-v5/")} == {
        f"LizardSolid-v5/{n}": sha256_file(dest / n)
        for n in ("config.yaml", "model.zip", "vecnormalize.pkl", "normalization.json")}
    notices = []
    load_agent(dest, log=notices.append)
    assert not any("SHA256SUMS" in n for n in notices)
    # with --write-readme: the card is the new one, written before the swap, naming the agent's own path
    capsys.readouterr()
    assert main(["evaluate", "--ship", str(run), "--which", "final", "--out", str(agents), "--write-readme",
                 *SHORT]) == 0
    card = (dest / "README.md").read_text()
    assert f"terrainrun evaluate {dest} " in card and ".ship-" not in card and "the old card" not in card
    assert f'agent, env_id = "{dest}"' in card
    assert _leftovers(agents) == []


def test_ship_with_recorded_hashes_checks_them(run, agents):
    """A run that records its files' sha256 (checkpoints do; best.json / status.json where the run
    writes them) has them compared before anything is copied; a well-formed changed file is an
    error naming it."""
    from terrainrun.training.ship import ship

    meta = json.loads((run / "checkpoints" / "checkpoint_256.json").read_text())
    assert set(meta["sha256"]) == {"checkpoint_256.zip", "checkpoint_256_vecnormalize.pkl"}
    dest = ship(run, agents, "checkpoint_256", **QUIET)
    assert sha256_file(dest / "model.zip") == meta["sha256"]["checkpoint_256.zip"]
    vn = run / "checkpoints" / "checkpoint_256_vecnormalize.pkl"
    vn.write_bytes(_vecnormalize_changed(vn))
    before = _snapshot(agents)
    with pytest.raises(IntegrityError, match=r"checkpoint_256_vecnormalize.pkl' has sha256 .*checkpoint_256.json"
                                             r" \(written by the run\) records"):
        ship(run, agents, "checkpoint_256", **QUIET)
    assert _snapshot(agents) == before


# ---------------------------------------------------------------- checkpoints and resume
def test_checkpoints_record_hashes_and_old_ones_get_a_notice(run):
    from terrainrun.training.checkpoints import check_checkpoint, checkpoint_candidates

    candidates, _ = checkpoint_candidates(run / "checkpoints")
    meta = candidates[0]
    assert meta["sha256"] == {Path(meta["model"]).name: sha256_file(meta["model"]),
                              Path(meta["vecnormalize"]).name: sha256_file(meta["vecnormalize"])}
    said = []
    check_checkpoint(meta, True, log=said.append)
    assert said == []
    check_checkpoint({k: v for k, v in meta.items() if k != "sha256"}, True, log=said.append)
    assert len(said) == 1 and "records no sha256" in said[0]


@pytest.mark.parametrize("plant", ["payload", "changed", "zip"])
def test_resume_refuses_a_planted_checkpoint_instead_of_skipping_it(run, marker, plant, capsys):
    from terrainrun.cli.main import main
    from terrainrun.training.train import resume

    ckpt = run / "checkpoints"
    path = ckpt / ("checkpoint_512.zip" if plant == "zip" else "checkpoint_512_vecnormalize.pkl")
    if plant == "payload":
        path.write_bytes(_vecnormalize_with_payload(path, marker))
    elif plant == "changed":
        path.write_bytes(_vecnormalize_changed(path))
    else:
        _plant_in_zip_data(path, marker)
    before = _snapshot(run / "checkpoints")
    msgs = []
    with pytest.raises(IntegrityError, match=path.name):
        resume(run, n_timesteps=768, log=msgs.append)
    assert not marker.exists()
    assert not any("skipping broken checkpoint" in m for m in msgs)
    capsys.readouterr()
    assert main(["train", "--resume", str(run), "--n-timesteps", "768"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert path.name in err[-1] and err[-1].startswith("terrainrun train: error:")
    assert not any("skipping broken checkpoint" in line for line in err)
    assert not marker.exists()
    assert _snapshot(run / "checkpoints") == before               # nothing loaded, nothing trained
