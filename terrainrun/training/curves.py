"""Learning curves (evaluation speed, reward, muscle power, episode length) from evaluations.csv."""
from __future__ import annotations

from pathlib import Path

import pandas as pd


def plot_learning_curves(runs: dict[str, Path], out_png: Path, title: str = "") -> Path:
    from terrainrun.validation.output import new_figure, save_figure

    fig, axes = new_figure(4, width_in=4.0, height_in=3.4)
    for label, run in runs.items():
        df = pd.read_csv(Path(run) / "evaluations.csv")
        x = df["timesteps"] / 1e6
        axes[0].plot(x, df["mean_forward_speed_m_per_s"], label=label)
        axes[1].plot(x, df["mean_reward"], label=label)
        axes[2].plot(x, df["muscle_positive_power_W"] * 1e3, label=label)
        axes[3].plot(x, df["mean_episode_length"], label=label)
    for ax, ylabel in zip(axes, ("eval forward speed (m/s)", "eval return", "muscle positive power (mW)",
                                 "eval episode length (steps)")):
        ax.set_xlabel("timesteps (millions)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].axhline(0.8, color="k", ls="--", lw=0.8)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, Path(out_png))
