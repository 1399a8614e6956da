"""Videos of rollouts: GIF (Pillow) or MP4 (ffmpeg from the imageio-ffmpeg package).

Frame timing is real time unless a slow-motion factor is given; a GIF states its timing in its
comment block. imageio 2.28+ reads a GIF's ``duration`` in milliseconds per frame, and GIF
stores centiseconds, so the frame rate is kept at 50 frames per simulated second (20 ms), which
viewers honour (most treat delays under 20 ms as 100 ms).

imageio and imageio_ffmpeg are imported inside ``check_writer`` / ``write_video``: ``terrainrun
play`` imports this module (and ``terrainrun --help`` with it), and whether ffmpeg is there is
asked when an MP4 is to be written.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

SUFFIXES = (".gif", ".mp4")
VIDEO_FPS = 50.0          # frames per simulated second written to the file


class VideoError(RuntimeError):
    """The video cannot be written in the requested format."""


def check_writer(path: str | Path) -> None:
    """Fail before any work when ``path``'s format cannot be written here."""
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise VideoError(f"video {str(path)!r} has suffix {suffix!r}; allowed: {', '.join(SUFFIXES)}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg
            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError) as err:
            raise VideoError(f"video {str(path)!r}: MP4 needs ffmpeg from the imageio-ffmpeg package"
                             f" (pip install imageio-ffmpeg; {type(err).__name__}: {err}); or write a .gif") from err


def resample(frames: list, fps: float, target_fps: float = VIDEO_FPS) -> tuple[list, float]:
    """Every k-th frame so the rate is at most ``target_fps``; returns (frames, their fps)."""
    step = max(1, int(round(fps / target_fps)))
    return list(frames[::step]), fps / step


def timing_text(fps: float, slow_motion: float) -> str:
    speed = "real time" if slow_motion == 1 else f"{slow_motion:g}x slow motion"
    return (f"terrainrun play: {speed}; {1000.0 / fps:g} ms of simulated time per frame,"
            f" {1000.0 * slow_motion / fps:g} ms per frame on playback")


def write_video(path: str | Path, frames: list, fps: float, slow_motion: float = 1.0) -> dict:
    """Write ``frames`` (simulated at ``fps`` frames per simulated second) to a GIF or MP4 that
    plays ``slow_motion`` times slower than real time. Returns what was written."""
    check_writer(path)
    if not slow_motion > 0:
        raise VideoError(f"slow motion factor {slow_motion!r}; allowed: a number > 0 (1 = real time)")
    import imageio.v2 as imageio

    path = Path(path)
    frames, fps = resample(frames, fps)
    if not frames:
        raise VideoError(f"video {str(path)!r}: no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    playback_fps = fps / slow_motion
    text = timing_text(fps, slow_motion)
    if path.suffix.lower() == ".gif":
        # milliseconds per frame (imageio >= 2.28); GIF keeps whole centiseconds
        duration_ms = 10.0 * round(100.0 / playback_fps)
        imageio.mimsave(path, [np.asarray(f) for f in frames], duration=duration_ms, loop=0,
                        comment=text.encode("ascii"))
    else:
        imageio.mimsave(path, [np.asarray(f) for f in frames], fps=playback_fps, macro_block_size=8)
    return {"path": str(path), "frames": len(frames), "playback_fps": playback_fps, "timing": text}
