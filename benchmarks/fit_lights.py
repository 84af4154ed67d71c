"""
Benchmark: fit_illuminants at 1 Mpx
===================================

Times ``trinodes.method.lights.fit_illuminants`` on a 1 Mpx scene of spheres under two lights
(``tests/lights_scenes.py``; 1224 x 816, noise 0.001): with the lights estimated and with them
given, next to ``fit_structure`` (k = 6) on the same frame and ``balance`` / ``relight``, all in one
run. The target of issue 16: ``fit_illuminants`` within 1 s at 1 Mpx on the 2-core development
machine. It also prints the accuracy of the estimate (light errors in degrees, weights MAE over
pixels receiving at least 1 % of the largest irradiance).

Usage::

    .venv/bin/python benchmarks/fit_lights.py [--repeat 3] [--threads 2]

Timings are the best of ``--repeat`` runs after a warm-up (numba compiled and cached).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))

LIMIT_S = 1.0


def best_of(fn, repeat):
    """Best wall time of ``repeat`` calls, and the CPU time (all threads) of that call: on a
    shared machine the CPU time bounds what the call takes on two free cores."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best = min(best, (wall, cpu))
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)
    if args.threads:
        import numba

        numba.set_num_threads(args.threads)

    from lights_scenes import render_lit_spheres

    from trinodes.method.fit import fit_structure
    from trinodes.method.lights import balance, fit_illuminants, relight

    scene = render_lit_spheres(size=408, noise=0.001, seed=1)
    image = scene.image
    mpx = image.shape[0] * image.shape[1] / 1e6
    fit = fit_illuminants(image)  # warm-up: numba kernels compiled (or loaded from the cache)
    fit_illuminants(image, given_lights=fit.lights)
    fit_structure(image, k=6)

    rows = [
        ("fit_illuminants, lights estimated", lambda: fit_illuminants(image)),
        ("fit_illuminants, lights given", lambda: fit_illuminants(image, given_lights=fit.lights)),
        ("fit_structure k=6 (reference)", lambda: fit_structure(image, k=6)),
        ("balance", lambda: balance(image, fit.lights, fit.weights)),
        ("relight", lambda: relight(image, fit.lights, fit.weights)),
    ]
    times = {name: best_of(fn, args.repeat) for name, fn in rows}
    ref = times["fit_structure k=6 (reference)"][0]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{image.shape[1]}x{image.shape[0]} ({mpx:.2f} Mpx), best of {args.repeat}, "
          f"{os.cpu_count()} cores, load average {load:.1f}")
    for name, _ in rows:
        t, cpu = times[name]
        verdict = ""
        if name.startswith("fit_illuminants"):
            verdict = f"  limit {LIMIT_S:.1f} s  {'PASS' if t <= LIMIT_S else 'FAIL'}"
        print(f"  {name:36s} {t:7.3f} s (cpu {cpu:6.3f} s)  {t / ref:5.2f}x fit_structure"
              f"{verdict}")

    cos = (fit.lights.colors * scene.lights).sum(-1) / (
        np.linalg.norm(fit.lights.colors, axis=-1) * np.linalg.norm(scene.lights, axis=-1))
    errors = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    total = scene.irradiance.sum(-1)
    lit = total >= 0.01 * total.max()
    mae = np.abs(fit.weights[lit] - scene.weights[lit]).mean()
    print(f"  accuracy: light errors {errors[0]:.3f} / {errors[1]:.3f} deg, weights MAE {mae:.4f}")


if __name__ == "__main__":
    main()
