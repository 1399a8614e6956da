"""Every signal that ends a training (SIGINT to the whole process group, SIGTERM, SIGHUP with the
terminal gone), with subprocess envs too, leaves a checkpoint and status.json and exits 130 with
the resume line; a signal during the setup still gets a checkpoint; a run without any checkpoint
is started again in place by --resume."""
import json
import os
import pty
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from terrainrun.envs.registration import ENV_IDS
from terrainrun.training.checkpoints import latest_checkpoint
from terrainrun.training.signals import STOP_SIGNALS, SignalStop, TrainingInterrupted
from terrainrun.training.train import read_status, resume, train

ENV_ID = next(iter(ENV_IDS))
TINY = {"n_timesteps": 256, "n_envs": 1, "vec_env": "dummy", "normalize": {"gamma": 0.98},
        "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
        "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
        "eval_freq": 100000, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 128}


def _quiet(_line):
    pass


# ---------------------------------------------------------------- in this process
def test_signal_stop_records_the_first_signal_and_restores_the_handlers():
    before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    stop = SignalStop()
    with stop:
        with stop:                                       # re-entering is a no-op
            os.kill(os.getpid(), signal.SIGHUP)
            os.kill(os.getpid(), signal.SIGTERM)
        assert signal.getsignal(signal.SIGINT) == stop._handle   # still taken after the inner exit
    assert stop.received == signal.SIGHUP
    assert {s: signal.getsignal(s) for s in STOP_SIGNALS} == before


def test_a_signal_ignored_at_start_stays_ignored():
    """``nohup terrainrun train ...`` ignores SIGHUP: a closed terminal must not stop that run."""
    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with SignalStop() as stop:
            os.kill(os.getpid(), signal.SIGHUP)
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
        assert stop.received is None and signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)


def test_signal_before_the_run_directory_writes_nothing(tmp_path, monkeypatch):
    import terrainrun.training.train as tr

    monkeypatch.setattr(tr, "warn_no_evaluation", lambda *a, **k: os.kill(os.getpid(), signal.SIGHUP))
    out = tmp_path / "runs"
    with pytest.raises(TrainingInterrupted, match="SIGHUP before the run directory was created; nothing was written"):
        train(ENV_ID, dict(TINY), 0, out)
    assert not out.exists()


def test_signal_during_setup_checkpoints_the_untrained_model_and_resume_completes(tmp_path, monkeypatch):
    import terrainrun.training.train as tr

    new_model = tr._new_model

    def signalled(*args):
        os.kill(os.getpid(), signal.SIGTERM)           # arrives while the model is being made
        return new_model(*args)
    monkeypatch.setattr(tr, "_new_model", signalled)
    run = train(ENV_ID, dict(TINY), 0, tmp_path / "runs")
    status = read_status(run)
    assert status["interrupted_by_signal"] == signal.SIGTERM and status["num_timesteps"] == 0
    assert status["checkpoint"] == "checkpoint_0.zip" and latest_checkpoint(run / "checkpoints")["num_timesteps"] == 0
    assert status["resume_command"] == f"terrainrun train --resume {run}"
    assert "before training began; checkpoint written" in status["message"]
    assert status["message"] in (run / "train.log").read_text()
    monkeypatch.setattr(tr, "_new_model", new_model)
    resume(run, log=_quiet)
    status = read_status(run)
    assert status["num_timesteps"] == 256 and status["interrupted_by_signal"] is None
    assert (run / "model.zip").is_file() and status["resume_command"] is None


def test_run_without_any_checkpoint_says_how_to_restart_and_restarts_in_place(tmp_path, monkeypatch, capsys):
    import terrainrun.training.train as tr
    from terrainrun.cli.main import main

    make_envs = tr.make_envs

    def broken(*args):
        raise ConnectionResetError(104, "Connection reset by peer")     # e.g. a worker killed during setup
    monkeypatch.setattr(tr, "make_envs", broken)
    with pytest.raises(ConnectionResetError):
        train(ENV_ID, dict(TINY), 0, tmp_path / "runs")
    run = tmp_path / "runs" / "ppo" / f"{ENV_ID.split('/')[-1]}_1"
    status = read_status(run)
    assert status["checkpoint"] is None and status["resume_command"] == f"terrainrun train --resume {run}"
    assert "stopped before its first checkpoint" in status["message"] and "restart it with" in status["message"]
    assert "ConnectionResetError" in status["error"]
    monkeypatch.setattr(tr, "make_envs", make_envs)
    # a run killed (SIGKILL) before its first checkpoint has no status.json at all: the same
    (run / "status.json").unlink()
    (run / "best").mkdir()
    (run / "best" / "best.json").write_text("{}")
    assert main(["train", "--resume", str(run)]) == 0
    err = capsys.readouterr().err
    assert "has no checkpoint (it stopped before its first one): starting it again from step 0" in err
    assert read_status(run)["num_timesteps"] == 256 and (run / "model.zip").is_file()
    assert list(run.glob("best.before-restart-*"))                   # the stopped attempt's files are kept
    assert json.loads((run / "meta.json").read_text())["resumes"][0]["restarted"] is True


def test_exception_during_training_leaves_a_checkpoint_and_the_resume_line(tmp_path, monkeypatch):
    from terrainrun.training.callbacks import CheckpointEvery

    def broken(self):
        if self.num_timesteps >= 200:
            raise OSError(28, "No space left on device")
        return True
    monkeypatch.setattr(CheckpointEvery, "_on_step", broken)
    with pytest.raises(OSError, match="No space left"):
        train(ENV_ID, dict(TINY), 0, tmp_path / "runs")
    run = tmp_path / "runs" / "ppo" / f"{ENV_ID.split('/')[-1]}_1"
    status = read_status(run)
    assert status["error"] == "OSError: [Errno 28] No space left on device"
    assert status["checkpoint"] == "checkpoint_200.zip"
    assert status["message"].startswith("terrainrun train: failed at 200 of 256 timesteps")
    assert status["resume_command"] in status["message"] and status["message"] in (run / "train.log").read_text()
    monkeypatch.undo()
    resume(run, log=_quiet)
    assert read_status(run)["num_timesteps"] >= 256 and "error" not in read_status(run)
    assert (run / "model.zip").is_file()


def test_run_that_trained_but_lost_its_checkpoints_is_not_restarted(tmp_path):
    from terrainrun.training.checkpoints import CheckpointError

    run = train(ENV_ID, dict(TINY), 0, tmp_path / "runs")
    for p in (run / "checkpoints").iterdir():
        p.unlink()
    with pytest.raises(CheckpointError, match="final model.zip: it is not started again from step 0"):
        resume(run, n_timesteps=512, log=_quiet)


@pytest.mark.integration
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")
def test_subprocess_env_workers_ignore_the_stop_signals():
    from terrainrun.training.train import make_envs

    # 3 envs: up to training.runtime.IN_PROCESS_MAX_ENVS (2) step in this process whatever vec_env says
    cfg = {**TINY, "n_envs": 3, "vec_env": "subproc", "env_kwargs": {}, "episode_steps": None}
    venv, eval_env = make_envs(ENV_ID, cfg, 0)
    try:
        for proc in venv.venv.processes:
            fields = dict(line.split(":\t", 1) for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines())
            ignored = int(fields["SigIgn"], 16)
            assert all(ignored >> (s - 1) & 1 for s in STOP_SIGNALS), fields["SigIgn"]
        assert not signal.pthread_sigmask(signal.SIG_BLOCK, [])      # this process's mask is restored
    finally:
        venv.close()
        eval_env.close()


# ---------------------------------------------------------------- a real training process
# 3 envs, so that they run in subprocesses (training.runtime.IN_PROCESS_MAX_ENVS)
BLOCK = {"n_timesteps": 1024, "n_envs": 3, "vec_env": "subproc", "normalize": {"gamma": 0.98},
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}},
         "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
         "eval_freq": 100000, "n_eval_episodes": 1, "eval_episode_steps": 5, "checkpoint_freq": 256}


def _start(tmp_path, block, **popen):
    """A `terrainrun train` process leading its own process group (started with start_new_session), and
    its run dir."""
    from terrainrun.training.config import zoo_hyperparameters

    cfg = tmp_path / "tiny.yaml"
    own = {k: v for k, v in block.items() if k in ("vec_env", "eval_freq", "n_eval_episodes", "eval_episode_steps",
                                                   "checkpoint_freq")}
    cfg.write_text(yaml.safe_dump({ENV_ID: zoo_hyperparameters(block), "terrainrun": {ENV_ID: own}}))
    out = tmp_path / "runs"
    cmd = [sys.executable, "-m", "terrainrun.cli.main", "train", "--env", ENV_ID, "--config", str(cfg),
           "--out", str(out)]
    # as started from an interactive terminal: the stop signals at their defaults (a test run in a
    # script's background job would otherwise pass on SIGINT ignored, which the command keeps)
    proc = subprocess.Popen(cmd, start_new_session=True, preexec_fn=_default_stop_signals, **popen)
    return proc, out / "ppo" / f"{ENV_ID.split('/')[-1]}_1"


def _default_stop_signals():
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)


def _wait_for_training(proc, run, timeout=120):
    deadline = time.time() + timeout
    while not (run / "checkpoints" / "latest_checkpoint.json").exists():
        assert proc.poll() is None, f"train exited {proc.returncode} before its first checkpoint"
        assert time.time() < deadline, "no checkpoint in time"
        time.sleep(0.05)


def _check_interrupted(run, sig):
    status = json.loads((run / "status.json").read_text())
    assert status["interrupted_by_signal"] == sig
    assert status["resume_command"] == f"terrainrun train --resume {run}"
    meta = latest_checkpoint(run / "checkpoints")
    assert 0 < meta["num_timesteps"] == status["num_timesteps"] < BLOCK["n_timesteps"]
    assert Path(meta["model"]).is_file() and Path(meta["vecnormalize"]).is_file()
    assert not (run / "model.zip").exists()           # not finished: no final model
    assert status["message"] in (run / "train.log").read_text()
    return status


def _resume_to_completion(run):
    from terrainrun.cli.main import main

    assert main(["train", "--resume", str(run)]) == 0
    status = read_status(run)
    assert status["num_timesteps"] >= BLOCK["n_timesteps"] and status["interrupted_by_signal"] is None
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()


@pytest.mark.integration
def test_ctrl_c_to_the_process_group_with_subprocess_envs(tmp_path):
    """The terminal's Ctrl-C reaches the workers too: they ignore it, and the main process stops
    with a checkpoint, status.json and exit 130, without KeyboardInterrupt or EOFError tracebacks."""
    proc, run = _start(tmp_path, BLOCK, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_training(proc, run)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert not any(word in err for word in ("Traceback", "EOFError", "KeyboardInterrupt", "BrokenPipe")), err
    assert f"terrainrun train: interrupted, resume with: terrainrun train --resume {run}  (SIGINT at" in err
    _check_interrupted(run, signal.SIGINT)        # (resuming it: the SIGTERM and SIGHUP tests)


@pytest.mark.integration
def test_sighup_with_the_terminal_gone(tmp_path):
    """A closed terminal still gives exit 130, a checkpoint and status.json: the process's terminal
    is a pty whose other end is closed before SIGHUP, so every write fails with EIO."""
    master, slave = pty.openpty()
    proc, run = _start(tmp_path, {**BLOCK, "n_envs": 1, "vec_env": "dummy"}, stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    gone = threading.Event()
    drain = threading.Thread(target=_drain, args=(master, gone), daemon=True)
    drain.start()
    _wait_for_training(proc, run)
    gone.set()
    drain.join(timeout=10)                            # the terminal goes away (its master end closed)
    os.killpg(proc.pid, signal.SIGHUP)
    assert proc.wait(timeout=120) == 130
    status = _check_interrupted(run, signal.SIGHUP)
    assert "SIGHUP at" in status["message"]
    _resume_to_completion(run)


def _drain(fd, gone):
    """Read the pty like a terminal until ``gone``, then close it."""
    import select

    try:
        while not gone.is_set():
            if select.select([fd], [], [], 0.05)[0] and not os.read(fd, 4096):
                break
    except OSError:
        pass
    finally:
        os.close(fd)


def test_a_sweep_training_job_stopped_early_has_no_result(monkeypatch, tmp_path):
    """A training a signal (e.g. Ray stopping the worker) cut short returns normally: the sweep
    job must fail, not report the partial run's last evaluation as its result."""
    import json

    from terrainrun.experiments import sweep
    from terrainrun.training import train as train_module

    def stopped(env_id, block, seed, out, command=None):
        run = out / "run"
        run.mkdir()
        (run / "status.json").write_text(json.dumps({"num_timesteps": 256, "interrupted_by_signal": "SIGTERM"}))
        (run / "evaluations.csv").write_text("mean_forward_speed_m_per_s,falls\n0.5,0\n")
        return run

    monkeypatch.setattr(train_module, "train", stopped)
    monkeypatch.setattr(sweep, "_train_block", lambda cfg, job: cfg)
    job = {"terrain": "solid", "config": "configs/ppo/lizard.yaml", "seed": 0}
    with pytest.raises(RuntimeError, match="stopped early .SIGTERM. at 256 timesteps"):
        sweep._train_job(job)
