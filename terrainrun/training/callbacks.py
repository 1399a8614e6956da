"""Training callbacks: evaluation with gait energetics, progress bar, checkpoints, signals."""
from __future__ import annotations

import csv
import signal
import time
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from terrainrun.training.checkpoints import save_checkpoint

EVAL_FIELDS = ("timesteps", "wall_clock_s", "mean_reward", "std_reward", "mean_forward_speed_m_per_s",
               "muscle_positive_power_W", "muscle_work_per_distance_J_per_m", "mean_episode_length",
               "falls")


class LizardEvalCallback(EvalCallback):
    """SB3's EvalCallback (deterministic episodes on a separate env with frozen VecNormalize
    statistics, ``best_model.zip``) that also records forward speed and muscle work from the
    episodes' ``info`` and appends a row to ``evaluations.csv``. The VecNormalize statistics are
    saved beside ``best_model.zip`` whenever it is replaced."""

    def __init__(self, eval_env, csv_path: Path, best_dir: Path, **kwargs):
        super().__init__(eval_env, best_model_save_path=str(best_dir), **kwargs)
        self.csv_path = Path(csv_path)
        self.t0 = time.time()
        self.last_speed = float("nan")
        self._reset_episode_stats()
        if not self.csv_path.exists():
            with open(self.csv_path, "w", newline="") as fh:
                csv.writer(fh).writerow(EVAL_FIELDS)

    def _reset_episode_stats(self):
        self._dist = self._work = self._time = 0.0
        self._falls = 0

    def _log_success_callback(self, locals_, globals_):
        super()._log_success_callback(locals_, globals_)
        info = locals_["info"]
        if "x_velocity" in info:
            dt = info["control_dt_s"]
            self._dist += info["x_velocity"] * dt
            self._work += info["work_muscle_positive_J"]
            self._time += dt
            if info.get("flipped") or info.get("sim_unstable"):
                self._falls += 1

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self._reset_episode_stats()
            best_before = self.best_mean_reward
        cont = super()._on_step()
        if evaluating:
            speed = self._dist / self._time if self._time else float("nan")
            self.last_speed = speed
            row = [self.num_timesteps, round(time.time() - self.t0, 1), self.last_mean_reward,
                   float(np.std(self.evaluations_results[-1])) if self.evaluations_results else float("nan"),
                   speed, self._work / self._time if self._time else float("nan"),
                   self._work / self._dist if self._dist > 0 else float("nan"),
                   float(np.mean(self.evaluations_length[-1])) if self.evaluations_length else float("nan"),
                   self._falls]
            with open(self.csv_path, "a", newline="") as fh:
                csv.writer(fh).writerow(row)
            self.logger.record("eval/forward_speed_m_per_s", speed)
            if self.best_mean_reward > best_before:
                vn = self.model.get_vec_normalize_env()
                if vn is not None:
                    vn.save(str(Path(self.best_model_save_path) / "best_vecnormalize.pkl"))
        return cont


class CheckpointEvery(BaseCallback):
    """Atomic checkpoint (model + VecNormalize + timesteps) every ``freq`` environment steps."""

    def __init__(self, directory: Path, freq: int):
        super().__init__()
        self.directory = Path(directory)
        self.freq = freq
        self._last = 0

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last >= self.freq:
            self._last = self.num_timesteps
            save_checkpoint(self.model, self.model.get_vec_normalize_env(), self.directory,
                            f"checkpoint_{self.num_timesteps}")
        return True


class StopOnSignal(BaseCallback):
    """SIGINT / SIGTERM stop training cleanly at the next step (the caller then checkpoints)."""

    def __init__(self):
        super().__init__()
        self.received: int | None = None
        self._old = {}

    def _on_training_start(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum, frame):
        self.received = signum

    def _on_step(self) -> bool:
        return self.received is None

    def _on_training_end(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class ProgressBar(BaseCallback):
    """A tqdm bar over timesteps showing the latest evaluation speed."""

    def __init__(self, total: int, eval_cb: LizardEvalCallback | None):
        super().__init__()
        self.total = total
        self.eval_cb = eval_cb
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm
        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step", dynamic_ncols=True)

    def _on_step(self) -> bool:
        self.bar.n = self.num_timesteps
        if self.n_calls % 50 == 0:
            speed = self.eval_cb.last_speed if self.eval_cb else float("nan")
            self.bar.set_postfix_str(f"eval speed {speed:.2f} m/s", refresh=False)
            self.bar.refresh()
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.n = self.num_timesteps
            self.bar.close()
