#!/usr/bin/python3
"""How large a gain an experiment's seeds can see, from its own paired differences.

For each condition of one dataset and learner, the paired differences to real only (same seed) of
the mean of the last 5 evaluations, read from the committed records (results/<experiment>/); their
standard deviation over the seeds; and, at the median of those standard deviations, the power of a
two-sided paired t-test at 0.05: the fraction of simulated experiments (normal differences of that
spread) that find a true gain of --effect points, at the experiment's seed count and at more, and the
gain the experiment's seed count finds 80% of the time. No correction for many contrasts.

    deploy/experiments/paired-power.py --experiment diagnosis-hopper-medium --dataset hopper-medium
    deploy/experiments/paired-power.py --experiment evidence --dataset hopper-medium-replay --learner iql
"""
import argparse
import json
import math
import pathlib
import random
import statistics
import sys

# Two-sided 0.975 quantiles of Student's t by degrees of freedom (the standard tables), so the
# script needs nothing beyond Python.
T_975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262,
         14: 2.145, 19: 2.093, 24: 2.064, 29: 2.045, 39: 2.023, 49: 2.010}


def scores(folder: pathlib.Path):
    """seed -> mean of the last 5 evaluations, for every record in a condition's folder."""
    out = {}
    for record in sorted(folder.glob("s*.json")):
        r = json.loads(record.read_text())
        out[r["seed"]] = r["summary"]["last_k_mean"]
    return out


def power(seeds: int, effect: float, spread: float, trials: int, rng: random.Random) -> float:
    critical = T_975[seeds - 1]
    found = 0
    for _ in range(trials):
        x = [rng.gauss(effect, spread) for _ in range(seeds)]
        t = statistics.mean(x) / (statistics.stdev(x) / math.sqrt(seeds))
        found += abs(t) > critical
    return found / trials


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiment", default="diagnosis-hopper-medium", help="results/<experiment>/")
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--learner", default="td3bc")
    parser.add_argument("--control", default="real")
    parser.add_argument("--effect", type=float, default=3.0, help="the true gain to find (normalized points)")
    parser.add_argument("--trials", type=int, default=20000, help="simulated experiments per figure")
    parser.add_argument("--results", default="results", help="the results folder")
    args = parser.parse_args()

    cell = pathlib.Path(args.results) / args.experiment / args.dataset / args.learner
    if not (cell / args.control).is_dir():
        print(f"paired-power: no records in {cell / args.control}", file=sys.stderr)
        return 2
    control = scores(cell / args.control)
    spreads = []
    print("| condition | pairs | mean difference | sd of the differences |\n|---|---:|---:|---:|")
    for folder in sorted(p for p in cell.iterdir() if p.is_dir() and p.name != args.control):
        treated = scores(folder)
        differences = [treated[s] - control[s] for s in sorted(treated) if s in control]
        if len(differences) < 2:
            continue
        spreads.append(statistics.stdev(differences))
        print(f"| {folder.name} | {len(differences)} | {statistics.mean(differences):+.1f} | {spreads[-1]:.1f} |")
    if not spreads:
        print(f"paired-power: no condition in {cell} has two pairs with {args.control}", file=sys.stderr)
        return 2
    spread = statistics.median(spreads)
    seeds = len(control)
    if seeds - 1 not in T_975:
        print(f"paired-power: no t quantile for {seeds} seeds in this script's table", file=sys.stderr)
        return 2
    rng = random.Random(0)  # the same records give the same figures
    print(f"\nmedian sd {spread:.2f} over {len(spreads)} conditions; paired t-test at 0.05, "
          f"{args.trials} simulated experiments per figure:")
    for n in sorted({seeds, 10, 20, 30, 40}):
        print(f"  {n} seeds find a gain of {args.effect:g}: {power(n, args.effect, spread, args.trials, rng):.2f}")
    effect = args.effect
    while power(seeds, effect, spread, args.trials, rng) < 0.8:
        effect += 0.5
    print(f"  at {seeds} seeds a gain is found 80% of the time from about {effect:g} points")
    return 0


if __name__ == "__main__":
    sys.exit(main())
