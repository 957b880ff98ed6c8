"""Fuzz ``limit_cycle`` against the true orbits of ``converge`` on random crawlers over decades of scales.

Each crawler: 2-4 masses, links of a Fourier, triangle or constant schedule, each mass one of dry,
anisotropic dry, viscous, Bingham, anisotropic viscous or Stribeck friction, with the period over
10^[-2.5, 1] s, the friction over 10^[-3, 1] and the viscosity over 10^[-7, 0] (the weakly dissipative
corners where searches are tempted to extrapolate). A line is printed per crawler where the verdict and
the plain orbits from the bounds (4000 periods) disagree, where a search did not finish, or where a call
raised or ran past 60 s; the last line counts them. Not a test (minutes, and most lines are honest
"not converged" verdicts of maps that barely contract); what it finds becomes one.

    python benchmarks/fuzz_limit_cycles.py [--seed 1] [--crawlers 150]
"""

from __future__ import annotations

import argparse
import signal

import numpy as np

import crawler_env as ce


class _TimedOut(Exception):
    pass


def _alarm(*_):
    raise _TimedOut()


def _link(rng, period):
    mean = rng.uniform(0.02, 0.1)
    amp = rng.uniform(0.05, 0.8) * mean
    kind = rng.integers(3)
    if kind == 0:
        ph = rng.uniform(0, 2 * np.pi)
        return ce.Fourier(period, mean, cos=(amp * np.cos(ph), 0.2 * amp), sin=(amp * np.sin(ph),))
    if kind == 1:
        return ce.triangle_wave(period, mean - amp, mean + amp, rise=rng.uniform(0.1, 0.9), phase=rng.uniform())
    return mean


def _law(rng, scale_mu, scale_c):
    kind = int(rng.integers(6))
    mu, mu2, c = scale_mu * rng.uniform(0.1, 1), scale_mu * rng.uniform(0.1, 1), scale_c * rng.uniform(0.1, 1)
    laws = [
        lambda: ce.dry(mu),
        lambda: ce.anisotropic_dry(mu, mu2),
        lambda: ce.viscous(c),
        lambda: ce.bingham(mu, c),
        lambda: ce.anisotropic_viscous(c, 0.3 * c),
        lambda: ce.stribeck(mu, 0.5 * mu, 10 ** rng.uniform(-3, -0.5), c=0.1 * c),
    ]
    return laws[kind](), ("dry", "aniso_dry", "viscous", "bingham", "aniso_viscous", "stribeck")[kind]


def _check(crawler) -> str:
    lc = ce.limit_cycle(crawler)
    scale = float(crawler.sample(256).velocity_scale[0])
    lo, hi = lc.bounds
    v0 = np.array([lo, 0.5 * (lo + hi), hi]) if np.isfinite(lo) and np.isfinite(hi) else np.array([0.0])
    rep = ce.converge(crawler, v0, lc, tol=ce.Tolerances(max_periods=4000))
    ok = rep.converged
    if not lc.converged:
        return "not converged: " + lc.message[-60:]
    if lc.unique and ok.any():
        err = np.max(np.abs(rep.limit[ok] - lc.alpha)) / scale
        return f"unique at {lc.alpha:.6g} but the plain orbits end {err:.2e} of the scale away" if err > 1e-5 else ""
    if ok.any() and (np.any(rep.limit[ok] < lc.alpha - 1e-6 * scale) or np.any(rep.limit[ok] > lc.beta + 1e-6 * scale)):
        return f"plain orbits end at {rep.limit[ok]}, outside [{lc.alpha:.6g}, {lc.beta:.6g}]"
    return ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--crawlers", type=int, default=150)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    signal.signal(signal.SIGALRM, _alarm)
    flagged = 0
    for trial in range(args.crawlers):
        n = int(rng.integers(2, 5))
        period = 10 ** rng.uniform(-2.5, 1)
        smu, sc = 10 ** rng.uniform(-3, 1), 10 ** rng.uniform(-7, 0)
        laws, kinds = zip(*[_law(rng, smu, sc) for _ in range(n)])
        masses = tuple(rng.uniform(0.05, 1.0, n))
        try:
            links = [_link(rng, period) for _ in range(n - 1)]
            crawler = ce.DiscreteCrawler(masses=masses, friction=list(laws), period=period, links=links)
        except ValueError:  # the friction cannot hold the load: no attractor to compare
            continue
        signal.alarm(60)
        try:
            why = _check(crawler)
        except _TimedOut:
            why = "ran past 60 s"
        except Exception as err:  # noqa: BLE001  the point is to see every way a call can fail
            why = f"raised {type(err).__name__}: {err}"
        finally:
            signal.alarm(0)
        if why:
            flagged += 1
            print(f"[{trial}] n={n} T={period:.3g} mu~{smu:.2g} c~{sc:.2g} {kinds}: {why}")
    print(f"{flagged} of {args.crawlers} crawlers flagged")


if __name__ == "__main__":
    main()
