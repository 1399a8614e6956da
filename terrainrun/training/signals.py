"""The signals that end a training, and a console that may have gone away.

``terrainrun train`` takes SIGINT (Ctrl-C, which the terminal sends to the whole foreground
process group, subprocess env workers included), SIGTERM (kill, systemd, a batch scheduler) and
SIGHUP (a closed terminal, a dropped ssh connection) from its start: each only records that it
came (``SignalStop``), the training stops at its next environment step, writes a checkpoint and
``status.json`` and exits 130 with the resume line. The env workers ignore all three
(``ignore_stop_signals``), so only the main process decides, and they are started with the
signals blocked (``stop_signals_blocked``) so that none can reach a worker before it ignores them.

After SIGHUP the terminal is gone: a write to it fails with EIO (a pty whose other end closed) or
EPIPE. ``say`` prints a line and, when that fails, points stdout and stderr at /dev/null, so the
command neither dies on its message nor fails its exit-time flush; the run directory's
``status.json`` and ``train.log`` carry the same line. This module imports nothing heavy, so the
command can take the signals before it imports torch.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_INTERRUPTED = 130


def signal_name(signum) -> str:
    try:
        return signal.Signals(signum).name
    except (ValueError, TypeError):
        return f"signal {signum}"


class TrainingInterrupted(KeyboardInterrupt):
    """A stop signal came before the command had anything to save (the message says what was
    written: nothing, or a run directory to restart)."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum
        self.message = message


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class SignalStop:
    """While entered, SIGINT, SIGTERM and SIGHUP only record that they came (the first one's
    number in ``received``); the training polls it at each step (``callbacks.StopOnSignal``).
    Later signals change nothing (SIGKILL is the hard stop; so is SIGQUIT, Ctrl-\\, left at its
    default on purpose: an immediate exit with a core dump, keeping only the periodic
    checkpoints). A signal this process was started ignoring stays ignored (``nohup`` ignores
    SIGHUP, so a closed terminal does not stop such a run). Outside the main thread, where
    Python cannot set handlers, it takes no signals.
    Entering an instance that is already entered is a no-op, so one instance can span the
    command and the training it runs."""

    def __init__(self):
        self.received: int | None = None
        self._old: dict = {}
        self._depth = 0

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signum

    def __enter__(self) -> "SignalStop":
        self._depth += 1
        if self._depth == 1 and _in_main_thread():
            for sig in STOP_SIGNALS:
                if signal.getsignal(sig) == signal.SIG_IGN:
                    continue          # nohup (SIGHUP), a background job of a script (SIGINT): stays ignored
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth == 0:
            for sig, old in self._old.items():
                signal.signal(sig, old)
            self._old = {}


@contextmanager
def stop_signals_blocked():
    """Block the stop signals in this thread while subprocesses are started: a child (the
    multiprocessing forkserver and resource tracker, a SubprocVecEnv worker) inherits the blocked
    mask, so a Ctrl-C to the process group cannot kill it before it ignores the signals; here they
    are delivered, and recorded, when the block ends. The resource tracker is started first, inside
    the block: starting it unblocks SIGINT and SIGTERM in this thread (multiprocessing does not
    restore the mask), so they are blocked again before the forkserver is started."""
    if not _in_main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        try:
            from multiprocessing import resource_tracker
            resource_tracker.ensure_running()
        except Exception:  # noqa: BLE001  no tracker here: the workers' own ignoring still holds
            pass
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def ignore_stop_signals() -> None:
    """In an env worker process: the stop signals are the main process's to handle (it closes
    the workers after its checkpoint); a worker whose main process dies exits on the closed pipe."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def silence_console() -> None:
    """Point stdout and stderr at /dev/null (their terminal or reader is gone)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        return
    try:
        for stream in (sys.stdout, sys.stderr):
            try:
                os.dup2(devnull, stream.fileno())
            except (OSError, ValueError, AttributeError):
                pass
    finally:
        os.close(devnull)


def say(text: str, stream=None) -> bool:
    """Print one line (stderr by default) and flush; False, with the console silenced, when the
    terminal has gone (EIO, EPIPE) or the stream is closed."""
    stream = stream if stream is not None else sys.stderr
    try:
        print(text, file=stream, flush=True)
        return True
    except (OSError, ValueError):
        silence_console()
        return False
