"""``gait.gif``: the learned gait as a short animation (pillow), the masses moving along the line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crawler_env import simulate


def write_gait_gif(path: Path, sampled, v0: float, title: str, periods: int = 2, frames: int = 48) -> None:
    """Animate ``periods`` periods of the crawler from ``v0`` (its cycle when ``v0`` is on it).

    Masses (or body nodes) are discs joined by the links, filled black while they stick and white
    while they slip; the camera follows the barycentre, and the caption says how far it went.
    Needs pillow (matplotlib's dependency, so present wherever the report is drawn).

    Args:
        path: the ``.gif`` to write.
        sampled: a ``SampledCrawler`` of one gait.
        v0: initial barycentre velocity, m/s.
        title: the caption.
    """
    from PIL import Image, ImageDraw

    traj = simulate(sampled, v0, periods)
    pick = np.linspace(0, traj.t.size - 1, frames).astype(int)
    pts = traj.points[pick] - traj.position[pick, None]  # in the barycentre's frame
    span = max(float(np.ptp(pts)), 1e-9)
    w, h, margin = 480, 160, 40
    scale = (w - 2 * margin) / span
    x0 = margin - float(pts.min()) * scale
    images = []
    for k, i in enumerate(pick):
        im = Image.new("RGB", (w, h), "white")
        d = ImageDraw.Draw(im)
        xs = x0 + pts[k] * scale
        y = h // 2
        d.line([(margin // 2, y + 14), (w - margin // 2, y + 14)], fill=(120, 120, 120), width=2)  # the ground
        # ground marks fixed in the world slide back as the crawler advances: the motion is visible
        step = 10 ** np.floor(np.log10(span / 4))
        first = np.ceil((float(pts.min()) - span + traj.position[i]) / step) * step
        for mark in np.arange(first, first + 3 * span, step):
            gx = x0 + (mark - traj.position[i]) * scale
            if margin // 2 <= gx <= w - margin // 2:
                d.line([(gx, y + 14), (gx - 4, y + 22)], fill=(120, 120, 120), width=1)
        d.line([(float(xs.min()), y), (float(xs.max()), y)], fill=(40, 90, 200), width=3)
        stuck = traj.stuck[i] if traj.stuck.shape[1] == xs.size else np.zeros(xs.size, bool)
        r = 7 if xs.size <= 12 else 3
        for x, s in zip(xs, stuck):
            d.ellipse([x - r, y - r, x + r, y + r], fill="black" if s else "white", outline="black", width=2)
        d.text((6, 6), f"{title}   t = {traj.t[i]:.3f} s", fill="black")
        d.text((6, h - 18), f"barycentre travelled {1e3 * traj.position[i]:+.2f} mm (black: stuck)", fill="black")
        images.append(im)
    duration = int(1000 * traj.t[-1] / frames * 4)  # a quarter of real speed: a stroke is visible
    with open(path, "wb") as f:
        images[0].save(f, format="GIF", save_all=True, append_images=images[1:], duration=max(duration, 40), loop=0)
