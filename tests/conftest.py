import os

os.environ.setdefault("MUJOCO_GL", "egl")

import signal  # noqa: E402

# A test run started as a background job of a script (``cmd &``) inherits SIGINT ignored, which
# training.signals rightly leaves ignored; the signal tests exercise the handlers of a run that
# receives Ctrl-C, so the run starts from Python's own SIGINT handler.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
