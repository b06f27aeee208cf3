"""Sweep engine speed and plot the settled tracking error of a configuration.

    PYTHONPATH=build/python python3 examples/python/envelope.py \
        [--config configs/w20-exhaust-3p3.yaml] [--rpm 400 500 ... 1000] [--cycles 12] \
        [--out envelope.png]

Each speed is one closed-loop run with the override engine.rpm; the runs go to a thread pool
(digihyd releases the GIL). The plot shows the mean and the worst of the settled cycles'
max |tracking error| against the +-0.5 mm requirement. The plot needs matplotlib
(apt-get install python3-matplotlib); without it the script prints the table only.
"""

import argparse
import concurrent.futures
import os

import numpy as np

import digihyd


def sweep(config, rpms, cycles=12, workers=None):
    """Settled max |tracking error| [mm] per speed: (mean, worst) arrays, and the seating
    velocity [m/s] of the worst settled cycle."""
    cfg = digihyd.load_config(config) if not isinstance(config, digihyd.Config) else config

    def one(rpm):
        s = digihyd.simulate(cfg, cycles=cycles, overrides={"engine.rpm": rpm}).summary
        settled = s["settled"]
        return (1e3 * settled["max_abs_tracking_error_m"]["mean"],
                1e3 * settled["max_abs_tracking_error_m"]["worst"],
                settled["seating_velocity_m_s"]["worst"])

    with concurrent.futures.ThreadPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        results = list(pool.map(one, rpms))
    mean, worst, seating = (np.array(v, dtype=float) for v in zip(*results))
    return mean, worst, seating


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=digihyd.config_path("w20-exhaust-3p3.yaml"))
    parser.add_argument("--rpm", type=float, nargs="+", default=list(range(400, 1001, 100)))
    parser.add_argument("--cycles", type=int, default=12)
    parser.add_argument("--out", default="envelope.png")
    args = parser.parse_args()

    mean, worst, seating = sweep(args.config, args.rpm, args.cycles)
    for rpm, m, w, v in zip(args.rpm, mean, worst, seating):
        print("%6.0f rpm  settled max |e| mean %.3f mm, worst %.3f mm, seating %.3f m/s"
              % (rpm, m, w, v))

    try:
        import matplotlib
    except ImportError:
        print("matplotlib not found (apt-get install python3-matplotlib): plot skipped")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(args.rpm, worst, "o-", label="worst settled cycle")
    ax.plot(args.rpm, mean, "s--", label="mean of settled cycles")
    ax.axhline(0.5, color="r", lw=1, label="requirement 0.5 mm")
    ax.set_xlabel("engine speed [rpm]")
    ax.set_ylabel("max |tracking error| [mm]")
    ax.set_title(os.path.basename(args.config))
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print("plot:", args.out)


if __name__ == "__main__":
    main()
