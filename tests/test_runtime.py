"""training.runtime: the vec env without the info deepcopy gives what SB3's DummyVecEnv gives, and
PPO's rollout and update run with the torch threads and distribution validation it sets."""
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from terrainrun.training import runtime

ENV_ID = "terrainrun/LizardSolid-v5"


def _same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            if k != "t":                # Monitor's episode wall time: the two vec envs run apart
                _same(a[k], b[k])
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b or (a != a and b != b), (a, b)       # NaN == NaN here


def test_info_copy_dummy_vec_env_steps_as_sb3_dummy_vec_env_over_episode_ends():
    """Two envs, episodes of 4 steps (truncated): obs, rewards, dones and every info value equal,
    terminal_observation included; the returned infos are new dicts, not the buffer's."""
    kw = {"env_kwargs": {"max_episode_steps": 4}, "n_envs": 2, "seed": 3}
    ref, fast = make_vec_env(ENV_ID, vec_env_cls=DummyVecEnv, **kw), make_vec_env(
        ENV_ID, vec_env_cls=runtime.InfoCopyDummyVecEnv, **kw)
    try:
        np.testing.assert_array_equal(ref.reset(), fast.reset())
        actions = np.random.default_rng(0).uniform(-0.3, 0.3, (9, 2) + ref.action_space.shape).astype(np.float32)
        ends = 0
        for a in actions:
            (o1, r1, d1, i1), (o2, r2, d2, i2) = ref.step(a), fast.step(a)
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            for x, y, buf, done in zip(i1, i2, fast.buf_infos, d2):
                _same(x, y)
                assert y is not buf and ("terminal_observation" in y) == done
            ends += int(d1.sum())
        assert ends == 4
    finally:
        ref.close()
        fast.close()


class _Probe(BaseCallback):
    def __init__(self):
        super().__init__()
        self.rollout_threads, self.validate = set(), set()

    def _on_step(self) -> bool:
        self.rollout_threads.add(torch.get_num_threads())
        self.validate.add(torch.distributions.Distribution._validate_args)
        return True


def test_rollout_runs_on_one_thread_and_the_update_on_the_configured_threads():
    venv = make_vec_env("HalfCheetah-v5", n_envs=1, seed=0, vec_env_cls=runtime.InfoCopyDummyVecEnv)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    update_threads, train = [], model.train

    def recording_train():
        update_threads.append(torch.get_num_threads())
        train()

    model.train = recording_train
    probe, before = _Probe(), (torch.get_num_threads(), torch.distributions.Distribution._validate_args)
    try:
        torch.set_num_threads(1)
        model.learn(128, callback=[runtime.RolloutUpdateThreads(update_threads=2), probe])
        assert probe.rollout_threads == {runtime.ROLLOUT_THREADS} and update_threads == [2, 2]
        assert probe.validate == {False}
        assert torch.get_num_threads() == 1                              # restored
        assert torch.distributions.Distribution._validate_args == before[1]
    finally:
        torch.set_num_threads(before[0])
        torch.distributions.Distribution.set_default_validate_args(before[1])
        venv.close()


def test_subprocess_envs_start_with_forkserver_and_the_training_module_preloaded(monkeypatch):
    import multiprocessing

    got = []
    monkeypatch.setattr(multiprocessing, "set_forkserver_preload", got.append)
    assert runtime.subproc_vec_env_kwargs() == {"start_method": runtime.SUBPROC_START_METHOD}
    assert got == ([list(runtime.FORKSERVER_PRELOAD)] if runtime.SUBPROC_START_METHOD == "forkserver" else [])


def test_up_to_two_envs_step_in_this_process():
    cfg = {"vec_env": "subproc", "n_envs": 1}
    assert [runtime.uses_subprocesses({**cfg, "n_envs": n}) for n in (1, 2, 3)] == [False, False, True]
    assert not runtime.uses_subprocesses({"vec_env": "dummy", "n_envs": 8})
    assert runtime.in_process_vec_env_cls({"vec_env": "subproc", "n_envs": 2}) is runtime.SubprocEquivalentVecEnv
    assert runtime.in_process_vec_env_cls({"vec_env": "subproc", "n_envs": 1}) is runtime.InfoCopyDummyVecEnv
    assert runtime.in_process_vec_env_cls({"vec_env": "dummy", "n_envs": 2}) is runtime.InfoCopyDummyVecEnv


@pytest.mark.integration
def test_two_envs_give_the_same_steps_in_this_process_as_in_subprocesses():
    """What training's subprocess workers make (train._worker_env) and the in-process envs that
    stand in for them, same seeds: equal observations, rewards (float64 both) and episode ends over
    resets (a drawn individual each)."""
    import functools

    from stable_baselines3.common.vec_env import SubprocVecEnv

    from terrainrun.training.train import _worker_env

    kw = {"env_kwargs": {"randomize_morphology": True, "max_episode_steps": 5}, "n_envs": 2, "seed": 7}
    sub = make_vec_env(functools.partial(_worker_env, ENV_ID), vec_env_cls=SubprocVecEnv,
                       vec_env_kwargs=runtime.subproc_vec_env_kwargs(), **kw)
    local = make_vec_env(ENV_ID, vec_env_cls=runtime.in_process_vec_env_cls({"vec_env": "subproc", "n_envs": 2}), **kw)
    try:
        np.testing.assert_array_equal(sub.reset(), local.reset())
        for a in np.random.default_rng(1).uniform(-0.3, 0.3, (12, 2) + sub.action_space.shape).astype(np.float32):
            (o1, r1, d1, _), (o2, r2, d2, _) = sub.step(a), local.step(a)
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            assert r1.dtype == r2.dtype == np.float64
    finally:
        sub.close()
        local.close()


def test_training_with_the_runtime_gives_the_same_policy_as_plain_sb3():
    """The runtime changes speed, not numbers: the same PPO on SB3's DummyVecEnv and on
    InfoCopyDummyVecEnv with RolloutUpdateThreads ends with identical parameters."""
    def trained(vec_cls, callback):
        venv = make_vec_env(ENV_ID, n_envs=1, seed=0, vec_env_cls=vec_cls, env_kwargs={"max_episode_steps": 40})
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [16]})
        model.learn(128, callback=callback)
        venv.close()
        return [p.detach().clone() for p in model.policy.parameters()]

    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        ref = trained(DummyVecEnv, None)
        fast = trained(runtime.InfoCopyDummyVecEnv, runtime.RolloutUpdateThreads(update_threads=1))
    finally:
        torch.set_num_threads(threads)
    assert all(torch.equal(a, b) for a, b in zip(ref, fast))
