"""``report.png``: schedules, convergence from several initial states, space-time plot, learning curve."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np


def write_report(path: Path, opts, learned, curve, baselines: dict, contextual=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crawler_env import simulate

    env = gym.make(opts.env, **opts.env_kwargs).unwrapped
    env.reset(seed=opts.seed)
    cols = 3 if contextual is not None else 2
    fig, ax = plt.subplots(2, cols, figsize=(5.5 * cols, 7.5), dpi=90)
    space, n = env.task.space, env.task.n_steps
    gait = space.decode(learned.action, n)
    sampled = env.task.sample(learned.action, env.context)
    if hasattr(gait, "links"):  # a chain: link lengths and grips
        for j in range(gait.links.shape[2]):
            ax[0, 0].plot(gait.t, 1e3 * gait.links[0, :, j], label=f"link {j + 1} (mm)")
        ax2 = ax[0, 0].twinx()
        tm = 0.5 * (gait.t[1:] + gait.t[:-1])
        for i in range(gait.grips.shape[2]):
            ax2.plot(tm, gait.grips[0, :, i], ls="--", label=f"grip {i + 1}")
        ax2.set_ylim(-0.05, 1.05)
        ax2.set_ylabel("grip")
        ax[0, 0].legend(loc="upper left", fontsize=7)
        ax2.legend(loc="upper right", fontsize=7)
    else:  # a body: the stretch over the period at the body's ends and middle
        for c in sorted({0, gait.xi.size // 2, gait.xi.size - 1}):
            ax[0, 0].plot(gait.t, gait.stretch[0, :, c], label=f"stretch at xi = {gait.xi[c] * 1e3:.0f} mm")
        ax[0, 0].legend(loc="upper left", fontsize=7)
    ax[0, 0].set(title="gait over one period", xlabel="t (s)")
    chk = learned.check
    if learned.closed_loop is not None:  # the policy's own loop: velocity at each period start
        cl = learned.closed_loop
        for j in range(cl.v0.size):
            ax[0, 1].plot(np.arange(cl.velocities.shape[1]), cl.velocities[j], lw=0.8, color=f"C{max(cl.regimes[j], 0) % 10}")
        short = "one regime" if cl.converges_regardless else cl.verdict.split(":")[0]
        ax[0, 1].set(title=f"closed loop, {cl.v0.size} initial states: {short}", xlabel="period", ylabel="v at start (m/s)")
        ax[0, 1].set_xlim(0, min(cl.velocities.shape[1] - 1, max(10, 3 * int(cl.settled_after.max()) + 5)))
    else:
        picks = np.unique(np.linspace(0, chk.v0.size - 1, 6).astype(int))
        for j in picks:
            traj = simulate(sampled, float(chk.v0[j]), 6)
            ax[0, 1].plot(traj.t, traj.velocity, lw=0.9, label=f"v0 = {chk.v0[j]:+.3f}")
        verdict = "one cycle from every state" if chk.converges_regardless else "depends on the initial state"
        ax[0, 1].set(title=f"v from several initial states: {verdict}", xlabel="t (s)", ylabel="v (m/s)")
        ax[0, 1].legend(fontsize=7)
    traj = simulate(sampled, float(chk.alpha), 4)
    for q in range(traj.points.shape[1]):
        ax[1, 0].plot(traj.t, 1e3 * traj.points[:, q], lw=1)
    ax[1, 0].set(
        title=f"space-time of every mass (guaranteed {learned.guaranteed_velocity * 1e3:.2f} mm/s)",
        xlabel="t (s)",
        ylabel="x (mm)",
    )
    if curve:
        c = np.array(curve)
        ax[1, 1].plot(c[:, 0], c[:, 1], "o-", ms=3, label=opts.algo)
    for name, b in baselines.items():
        bc = np.array(b["curve"])
        ax[1, 1].plot(bc[:, 0], bc[:, 1], lw=1, label=f"{name} (best so far)")
    ax[1, 1].set(title="learning curve", xlabel="gait evaluations", ylabel="reward")
    ax[1, 1].legend(fontsize=7)
    if contextual is not None:  # held-out contexts: the policy against the per-context optimum
        c = contextual
        k = np.arange(len(c.contexts))
        for off, (name, vals) in enumerate(
            (("policy", c.policy), ("CMA-ES at the context", c.optimum), ("blind gait", c.blind), ("random mean", c.random_mean))
        ):
            ax[0, 2].bar(k + 0.2 * off - 0.3, vals, 0.2, label=name)
        ax[0, 2].set(title="held-out contexts: reward", xlabel="context (index in metrics.json)", ylabel="reward")
        ax[0, 2].legend(fontsize=7)
        ax[1, 2].bar(k, c.score, color="C0")
        ax[1, 2].axhline(1.0, color="k", lw=0.8, ls="--")
        ax[1, 2].set(
            title=f"normalised score: mean {c.mean_score:.2f}, worst {c.worst_score:.2f}", xlabel="context", ylabel="score"
        )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
