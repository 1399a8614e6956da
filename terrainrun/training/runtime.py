"""How a PPO run uses the CPU: torch threads of the rollout and of the update, the vec env class and
the subprocess envs' start method. Training (``training.train``) and ``terrainrun bench`` both take
them from here, so bench measures what training does. None of it changes what is computed: the
same PPO, on the same numbers (docs/performance.md, "PPO", has the measurements behind each choice).

- **Rollout: 1 torch thread** (``ROLLOUT_THREADS``). The rollout's forward pass is a batch of
  n_envs observations through two 256x256 MLPs: a second thread only adds synchronization, and on a
  shared 2-core machine each forward then waits for a descheduled thread (median +7%, outliers of
  10-15 ms per forward, measured), and it takes the core a subprocess env needs.
- **Update: ``torch_threads`` of the config** (``RolloutUpdateThreads``, set at the end of each
  rollout, back to 1 at the start of the next). Two update threads are faster only on an idle
  machine; while the machine is shared (other trainings, tests) they made the update several times
  slower, so the default stays 1.
- **No argument validation in torch.distributions while learning** (the Normal of the Gaussian
  policy checks ``loc``/``scale`` on every construction, ~20% of a rollout forward): validation
  only raises, it never changes a number. A non-finite policy output still stops the run, in the
  env's action check (``LizardEnv.step`` raises on NaN or infinite actions). Restored at the end
  of ``learn``.
- **Up to ``IN_PROCESS_MAX_ENVS`` (2) envs step in this process** (``uses_subprocesses``), whatever
  ``vec_env`` says: on the 2-core machine two in-process envs gave 1.3x one env's PPO steps/s
  (one batched policy forward per two env steps) and two subprocess envs 0.7-1.0x (two pipe round
  trips and three processes on two cores for every step, measured idle and shared). The envs,
  their seeds and the reward dtype (``SubprocEquivalentVecEnv``) are the same either way, so the
  numbers are.
- **In-process envs: ``InfoCopyDummyVecEnv``**, SB3's DummyVecEnv without the deepcopy of the info
  dicts on every step (40 us of the lizard's 44-key info against 5 us of HalfCheetah's): each
  step's info is a new dict from the env (its arrays are views of a per-step copy), so a shallow
  copy of each dict gives the same values.
- **More envs, with ``vec_env: subproc``, in subprocesses: start method ``forkserver``** (SB3's
  default; ``fork`` copies a process that already runs torch), with terrainrun's training module
  preloaded in the fork server, so each worker is a fork of a process that has imported torch,
  SB3 and the env instead of importing them itself (2 workers ready in ~4 s instead of 6-14 s on
  the shared machine; ``fork``: ~2 s). The workers run no torch or BLAS thread of their own (their
  extra threads used 0-3 of 370 CPU ticks, measured), so they need no thread pinning.
"""
from __future__ import annotations

import multiprocessing

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

ROLLOUT_THREADS = 1
IN_PROCESS_MAX_ENVS = 2
SUBPROC_START_METHOD = "forkserver"
FORKSERVER_PRELOAD = ("terrainrun.training.train",)


class InfoCopyDummyVecEnv(DummyVecEnv):
    """SB3's ``DummyVecEnv`` (2.x) whose ``step_wait`` returns a shallow copy of each info dict
    instead of ``deepcopy`` of the list: the same values, as every env returns a new info dict per
    step (``tests/test_runtime.py`` compares the two over episode ends)."""

    def step_wait(self):
        for i in range(self.num_envs):
            obs, self.buf_rews[i], terminated, truncated, self.buf_infos[i] = self.envs[i].step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            self.buf_infos[i]["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                self.buf_infos[i]["terminal_observation"] = obs
                obs, self.reset_infos[i] = self.envs[i].reset()
            self._save_obs(i, obs)
        return (self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones),
                [dict(info) for info in self.buf_infos])


class SubprocEquivalentVecEnv(InfoCopyDummyVecEnv):
    """``InfoCopyDummyVecEnv`` that returns the rewards as float64, as ``SubprocVecEnv`` does
    (DummyVecEnv's buffer is float32): envs a config gives ``vec_env: subproc`` that step in this
    process give the same numbers as in subprocesses, VecNormalize's return statistics included."""

    def __init__(self, env_fns):
        super().__init__(env_fns)
        self.buf_rews = np.zeros((self.num_envs,), dtype=np.float64)


def in_process_vec_env_cls(cfg: dict):
    """The vec env class of a training block whose envs step in this process."""
    return SubprocEquivalentVecEnv if cfg["vec_env"] == "subproc" and cfg["n_envs"] > 1 else InfoCopyDummyVecEnv


def uses_subprocesses(cfg: dict) -> bool:
    """Whether a training block's envs step in subprocesses (``SubprocVecEnv``) or in this process."""
    return cfg["vec_env"] == "subproc" and cfg["n_envs"] > IN_PROCESS_MAX_ENVS


def subproc_vec_env_kwargs() -> dict:
    """``vec_env_kwargs`` of a ``SubprocVecEnv`` of training: the start method, with the fork
    server's preload set (it takes effect when this process starts its fork server, once)."""
    if SUBPROC_START_METHOD == "forkserver":
        multiprocessing.set_forkserver_preload(list(FORKSERVER_PRELOAD))
    return {"start_method": SUBPROC_START_METHOD}


class RolloutUpdateThreads(BaseCallback):
    """``ROLLOUT_THREADS`` torch threads while collecting a rollout, ``update_threads`` while PPO
    updates on it (SB3 calls ``train`` right after the rollout ends), and torch.distributions'
    argument validation off while learning; the thread count and validation are restored at the
    end of ``learn``."""

    def __init__(self, update_threads: int = 1, rollout_threads: int = ROLLOUT_THREADS):
        super().__init__(verbose=0)
        self.update_threads, self.rollout_threads = int(update_threads), int(rollout_threads)
        self._saved = None

    def _on_training_start(self) -> None:
        self._saved = (torch.get_num_threads(), torch.distributions.Distribution._validate_args)
        torch.distributions.Distribution.set_default_validate_args(False)

    def _on_rollout_start(self) -> None:
        torch.set_num_threads(self.rollout_threads)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        torch.set_num_threads(self.update_threads)

    def _on_training_end(self) -> None:
        if self._saved is not None:
            threads, validate = self._saved
            torch.set_num_threads(threads)
            torch.distributions.Distribution.set_default_validate_args(validate)
            self._saved = None
