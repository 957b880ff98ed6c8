"""Frames of a crawler over its limit cycle (matplotlib, Agg; imported only when rendering)."""

from __future__ import annotations

import numpy as np

from ..solver import simulate


def cycle_frame(sampled, v0: float, grips: np.ndarray | None, velocity: float, title: str, periods: int = 2) -> np.ndarray:
    """RGB frame (uint8, shape (H, W, 3)): space-time of every mass, velocity, grips."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    traj = simulate(sampled, v0, periods)
    fig, axes = plt.subplots(1, 3, figsize=(9.6, 3.2), dpi=80)
    for q in range(traj.points.shape[1]):
        axes[0].plot(traj.t, 1e3 * traj.points[:, q], lw=1.2)
        if q < traj.stuck.shape[1]:
            s = traj.stuck[:, q]
            axes[0].plot(traj.t[s], 1e3 * traj.points[s, q], "k.", ms=2)
    axes[0].set(xlabel="t (s)", ylabel="x (mm)", title="masses (dots: stuck)")
    axes[1].plot(traj.t, traj.velocity, "C3")
    axes[1].axhline(velocity, color="k", ls="--", lw=0.8)
    axes[1].set(xlabel="t (s)", ylabel="v (m/s)", title=f"velocity, mean {velocity:.4f} m/s")
    if grips is not None:
        tg = np.linspace(0, traj.period, grips.shape[0])
        axes[2].plot(tg, grips)
    axes[2].set(xlabel="t (s)", ylabel="grip", ylim=(-0.05, 1.05), title="grips")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.canvas.draw()
    frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return frame


def show(frame: np.ndarray) -> None:
    import matplotlib.pyplot as plt

    plt.figure("crawler_env")
    plt.clf()
    plt.imshow(frame)
    plt.axis("off")
    plt.pause(0.001)
