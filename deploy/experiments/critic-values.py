#!/usr/bin/python3
"""How high TD3+BC's critic values its training batches, per dataset and condition, paired by seed.

Reads the metrics.jsonl of every finished TD3+BC run of an experiment (work/<experiment>/runs/, the
bulky files the records summarize: these figures are not in the records) and prints, for each
dataset, the mean over seeds of q1_mean (the first critic's mean Q over a training batch, 230 real
and 26 synthetic samples with synthetic data) over the last steps, and each condition's paired
difference to real only with its value on every seed.

    deploy/experiments/critic-values.py                       # evidence, steps after 150 000
    deploy/experiments/critic-values.py --experiment diagnosis-hopper-medium --after 100000
"""
import argparse
import json
import pathlib
import statistics
import sys


def batch_q(metrics: pathlib.Path, after: int):
    """Mean of q1_mean over the train lines after step `after`; None if the run has none."""
    values = []
    with metrics.open() as lines:
        for line in lines:
            m = json.loads(line)
            if m.get("kind") == "train" and m["step"] > after and "q1_mean" in m:
                values.append(m["q1_mean"])
    return statistics.mean(values) if values else None


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--experiment", default="evidence")
    parser.add_argument("--work", default="work", help="the experiments' work folder")
    parser.add_argument("--after", type=int, default=150000, help="average the steps after this one")
    args = parser.parse_args()
    runs = pathlib.Path(args.work) / args.experiment / "runs"
    if not runs.is_dir():
        sys.exit(f"{runs}: no such folder (run the experiment first: hipode-experiment run ...)")
    print(f"| dataset | condition | mean Q of a batch, steps > {args.after} | - real only, paired | by seed |")
    print("|---|---|---:|---:|---|")
    for dataset in sorted(p.name for p in runs.iterdir() if (p / "td3bc").is_dir()):
        by_condition = {}
        conditions = sorted((p.name for p in (runs / dataset / "td3bc").iterdir()), key=lambda c: (c != "real", c))
        for condition in conditions:
            for seed_dir in (runs / dataset / "td3bc" / condition).iterdir():
                # A finished run has its policy; a running or stopped one has only a checkpoint.
                metrics = seed_dir / "metrics.jsonl"
                if not (seed_dir / "policy.ckpt").exists() or not metrics.exists():
                    continue
                q = batch_q(metrics, args.after)
                if q is not None:
                    by_condition.setdefault(condition, {})[seed_dir.name] = q
        real = by_condition.get("real", {})
        for condition, q in by_condition.items():
            paired = {s: q[s] - real[s] for s in sorted(q) if s in real}
            difference = f"{statistics.mean(paired.values()):+.1f}" if condition != "real" and paired else ""
            seeds = ", ".join(f"{s} {d:+.1f}" for s, d in paired.items()) if condition != "real" else ""
            print(f"| {dataset} | {condition} | {statistics.mean(q.values()):.1f} ({len(q)} seeds) | {difference} | "
                  f"{seeds} |")


if __name__ == "__main__":
    main()
