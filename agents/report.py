"""``report.png``: the gait, convergence from every checked initial state, space-time plot, learning
curves, and (envs with context ranges) the held-out contexts.

Links are drawn as their deviation from the rest length (links that differ by a fraction of a
millimetre stay apart), links and grips in distinct colours, legends outside the curves, every
initial state of the convergence check over the ``[alpha, beta]`` band, the learning curves like
for like (best so far against gait evaluations), rewards with their unit, the context in the title.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

LINK_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive")
GRIP_COLOURS = ("tab:green", "tab:red", "tab:cyan", "tab:gray", "gold", "navy")


def _below(ax, ncol: int = 3) -> None:
    """A legend under the axes, off the curves (none for a panel without labelled curves)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=ncol, fontsize=7, frameon=False)


def _gait_panels(ax, fig, gait) -> None:
    if hasattr(gait, "links"):  # a chain: links around their rest length, grips on their own axis
        links, grips = gait.links[0], gait.grips[0]
        rest = links.mean(axis=0)
        for j in range(links.shape[1]):
            ax.plot(gait.t, 1e3 * (links[:, j] - rest[j]), color=LINK_COLOURS[j % 6], lw=1.6, label=f"link {j + 1}")
        for j in range(links.shape[1] - 1):  # what tells nearly equal strokes apart: their difference
            diff = 1e3 * (links[:, j + 1] - links[:, j])
            ax.plot(gait.t, diff, color="k", lw=0.9, ls=":", label=f"link {j + 2} - link {j + 1}")
        ax.set(title="gait over one period", xlabel="t (s)", ylabel="link length - its mean (mm)")
        ax2 = ax.twinx()
        tm = 0.5 * (gait.t[1:] + gait.t[:-1])
        for i in range(grips.shape[1]):
            ax2.plot(tm, grips[:, i], ls="--", color=GRIP_COLOURS[i % 6], lw=1.2, label=f"grip {i + 1}")
        ax2.set_ylim(-0.05, 1.05)
        ax2.set_ylabel("grip (fraction of full friction)")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=5, fontsize=7, frameon=False)
    else:  # a body: the stretch over the body and the period
        im = ax.imshow(
            gait.stretch[0].T,
            aspect="auto",
            origin="lower",
            cmap="RdBu_r",
            extent=(gait.t[0], gait.t[-1], 1e3 * gait.xi[0], 1e3 * gait.xi[-1]),
        )
        fig.colorbar(im, ax=ax, label="stretch dx/dxi (1: rest)")
        ax.set(title="stretch wave over one period", xlabel="t (s)", ylabel="material point xi (mm)")


def _open_loop_panel(ax, fig, sampled, chk) -> None:
    """Every checked initial state's Poincare orbit (velocity at each period start) over [alpha, beta]."""
    import matplotlib.cm as cm
    from matplotlib.colors import Normalize

    from crawler_env import simulate

    norm = Normalize(float(chk.v0.min()), float(chk.v0.max()))
    periods = int(min(max(8, 2 * np.max(chk.periods) + 2), 40))
    for v0 in chk.v0:
        orbit = simulate(sampled, float(v0), periods).period_velocities
        ax.plot(np.arange(orbit.size), orbit, lw=0.9, color=cm.viridis(norm(v0)))
    ax.axhspan(chk.alpha, chk.beta, color="k", alpha=0.15, label=f"[alpha, beta] = [{chk.alpha:.4g}, {chk.beta:.4g}] m/s")
    ax.axhline(chk.alpha, color="k", lw=0.8)
    ax.axhline(chk.beta, color="k", lw=0.8)
    verdict = chk.verdict.split(":")[0]  # the verdict's words, without the details after them
    ax.set(title=f"{chk.v0.size} initial states: {verdict}", xlabel="period", ylabel="v at period start (m/s)")
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, label="initial velocity v0 (m/s)")
    _below(ax, 1)


def _closed_loop_panel(ax, cl) -> None:
    for j in range(cl.v0.size):
        r = int(cl.regimes[j])
        ax.plot(np.arange(cl.velocities.shape[1]), cl.velocities[j], lw=0.8, color=f"C{max(r, 0) % 10}" if r >= 0 else "k")
    for r in sorted(set(cl.regimes.tolist())):
        runs = cl.regimes == r
        label = "no periodic regime" if r < 0 else f"regime {r}: {1e3 * cl.average_velocity[runs][0]:.2f} mm/s"
        ax.plot([], [], color=f"C{r % 10}" if r >= 0 else "k", label=f"{label} ({int(runs.sum())} runs)")
    short = "one regime from every state" if cl.converges_regardless else "depends on the initial state"
    ax.set(title=f"closed loop, {cl.v0.size} initial states: {short}", xlabel="period", ylabel="v at period start (m/s)")
    ax.set_xlim(0, min(cl.velocities.shape[1] - 1, max(10, 3 * int(cl.settled_after.max()) + 5)))
    _below(ax, 1)


def _space_time_panel(ax, sampled, learned) -> None:
    from crawler_env import simulate

    traj = simulate(sampled, float(learned.check.alpha), 4)
    q = traj.points.shape[1]
    picks = range(q) if q <= 8 else np.unique(np.linspace(0, q - 1, 6).astype(int))
    for k, i in enumerate(picks):
        name = f"mass {i + 1}" if q <= 8 else f"node {i} of {q - 1}"
        ax.plot(traj.t, 1e3 * traj.points[:, i], lw=1.2, color=LINK_COLOURS[k % 6], label=name)
    ax.plot(traj.t, 1e3 * traj.position, "k--", lw=1, label="barycentre")
    ax.set(
        title=f"space-time on the slowest cycle (guaranteed {1e3 * learned.guaranteed_velocity:.2f} mm/s)",
        xlabel="t (s)",
        ylabel="x (mm)",
    )
    _below(ax, 4)


def _curve_panel(ax, opts, curve, baselines, unit: float) -> None:
    """Like for like: every method's best reward so far against gait evaluations."""
    if curve:
        c = np.array(curve)
        ax.plot(
            c[:, 0], np.maximum.accumulate(c[:, 1]), "o-", ms=3, color="C0", label=f"{opts.algo}: best deterministic gait so far"
        )
        ax.plot(c[:, 0], c[:, 1], ":", color="C0", lw=0.8, label=f"{opts.algo}: current deterministic gait")
    for k, (name, b) in enumerate(baselines.items()):
        bc = np.array(b["curve"])
        ax.plot(bc[:, 0], bc[:, 1], lw=1.2, color=f"C{k + 1}", label=f"{name}: best so far")
    ax.set(
        title="learning curves",
        xlabel="gait evaluations (env steps)",
        ylabel=f"reward (velocity in units of {1e3 * unit:.3g} mm/s)",
    )
    _below(ax, 2)


def _context_ticks(contexts: np.ndarray) -> list[str]:
    """Each held-out context by the quantities that vary over the grid (slope s in rad, friction f, mass m)."""
    ctx = np.asarray(contexts)
    vary = [i for i in range(3) if np.ptp(ctx[:, i]) > 0] or [0]
    return ["\n".join(f"{'sfm'[i]}={row[i]:.3g}" for i in vary) for row in ctx]


def _context_panels(ax_reward, ax_score, c) -> None:
    k = np.arange(len(c.contexts))
    ticks = _context_ticks(c.contexts)
    series = (("policy", c.policy), ("CMA-ES at the context", c.optimum), ("blind gait", c.blind), ("random mean", c.random_mean))
    for off, (name, vals) in enumerate(series):
        ax_reward.bar(k + 0.2 * off - 0.3, vals, 0.2, label=name, color=f"C{off}")
    ax_reward.set(title="held-out contexts: reward", ylabel="reward")
    ax_reward.set_xticks(k, ticks, fontsize=7)
    _below(ax_reward, 4)
    ax_score.bar(k, c.score, color="C0")
    ax_score.axhline(1.0, color="k", lw=0.8, ls="--")
    ax_score.set(
        title=f"normalised score: mean {c.mean_score:.2f}, worst {c.worst_score:.2f}",
        ylabel="(r - r_random) / (r_opt - r_random)",
    )
    ax_score.set_xticks(k, ticks, fontsize=7)


def _context_words(task, context) -> str:
    r = task.ranges
    names = ("slope (rad)", "friction scale", "mass scale")
    ranges = (r.slope, r.friction_scale, r.mass_scale)
    if r.randomised:
        drawn = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, (lo, hi) in zip(names, ranges) if lo != hi)
        here = ", ".join(f"{v:.3g}" for v in context)
        return f"contexts randomised: {drawn}; gait shown at the context drawn with the seed [{here}]"
    return "context: " + ", ".join(f"{n} {v:g}" for n, v in zip(names, context))


def write_report(path: Path, opts, learned, curve, baselines: dict, contextual=None) -> None:
    """Draw ``report.png`` for a run's learned gait (``learned``: a ``GaitReport``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = gym.make(opts.env, **opts.env_kwargs).unwrapped
    env.reset(seed=opts.seed)
    task = env.task
    cols = 3 if contextual is not None else 2
    fig, ax = plt.subplots(2, cols, figsize=(6.2 * cols, 9.0), dpi=90)
    sampled = task.sample(learned.action, env.context)
    _gait_panels(ax[0, 0], fig, task.decode(learned.action))
    if learned.closed_loop is not None:
        _closed_loop_panel(ax[0, 1], learned.closed_loop)
    else:
        _open_loop_panel(ax[0, 1], fig, sampled, learned.check)
    _space_time_panel(ax[1, 0], sampled, learned)
    _curve_panel(ax[1, 1], opts, curve, baselines, task.space.velocity_unit)
    if contextual is not None:
        _context_panels(ax[0, 2], ax[1, 2], contextual)
    fig.suptitle(f"{opts.env} ({opts.algo}, seed {opts.seed}); {_context_words(task, env.context)}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, format="png")
    plt.close(fig)
