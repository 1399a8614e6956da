import os

os.environ.setdefault("MUJOCO_GL", "egl")

import signal  # noqa: E402

# A test run started as a background job of a script (``cmd &``) inherits SIGINT ignored, and one
# started under nohup SIGHUP ignored, which training.signals rightly leaves ignored; the signal
# tests exercise the handlers of a run that receives them, so the run starts from the defaults.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) == signal.SIG_IGN:
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
