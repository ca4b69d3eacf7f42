#!/usr/bin/python3
"""How long each run's evaluation episodes last, per dataset, learner and condition.

A learner's evaluation is the mean over its episodes; where a policy either lasts the whole episode
or falls early (hopper-random: stand still for 1000 steps, or hop and fall), the mean of its last
evaluations mostly counts how many of them caught the lasting mode. From every finished run of an
experiment (work/<experiment>/runs/<dataset>/<learner>/<condition>/<seed>/metrics.jsonl; finished:
its record is in results/<experiment>/), the number of evaluations in which every episode lasted the
time limit (mean length = the limit), over all evaluations and over the last 5, and the score range
of both kinds.

    deploy/experiments/episode-lengths.py                               # evidence, every dataset
    deploy/experiments/episode-lengths.py --dataset hopper-random
"""
import argparse
import json
import pathlib
import sys


def evaluations(metrics: pathlib.Path):
    """The eval lines of a run's metrics.jsonl, in step order."""
    with metrics.open() as lines:
        rows = [json.loads(line) for line in lines if '"eval"' in line]
    return sorted((r for r in rows if r.get("kind") == "eval"), key=lambda r: r["step"])


def score_range(scores):
    return f"{min(scores):.1f} to {max(scores):.1f}" if scores else "-"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--experiment", default="evidence")
    parser.add_argument("--work", default="work", help="the experiments' work folder")
    parser.add_argument("--results", default="results",
                        help="the experiments' records (a run counts once its record is there)")
    parser.add_argument("--dataset", default=None, help="this dataset only")
    parser.add_argument("--limit", type=float, default=1000, help="the episodes' time limit in steps")
    parser.add_argument("--last", type=int, default=5, help="the last evaluations the summary averages")
    args = parser.parse_args()
    runs = pathlib.Path(args.work) / args.experiment / "runs"
    if not runs.is_dir():
        sys.exit(f"{runs}: no such folder (run the experiment first: hipode-experiment run ...)")
    results = pathlib.Path(args.results) / args.experiment
    print(f"| dataset | learner | condition | runs | evaluations lasting {args.limit:.0f} steps | of the last {args.last} | "
          "their scores | the others' scores | the others' mean length |")
    print("|---|---|---|---:|---:|---:|---|---|---|")
    for dataset in sorted(p.name for p in runs.iterdir() if p.is_dir()):
        if args.dataset and dataset != args.dataset:
            continue
        for learner in sorted(p.name for p in (runs / dataset).iterdir() if p.is_dir()):
            conditions = sorted((p.name for p in (runs / dataset / learner).iterdir() if p.is_dir()),
                                key=lambda c: (c != "real", c))
            for condition in conditions:
                count = lasting = lasting_last = total_last = 0
                lasting_scores, other_scores, other_lengths = [], [], []
                for run in sorted((runs / dataset / learner / condition).iterdir()):
                    if not (results / dataset / learner / condition / f"{run.name}.json").exists():
                        continue  # running, stopped or never finished
                    rows = evaluations(run / "metrics.jsonl")
                    count += 1
                    for i, r in enumerate(rows):
                        full = r["length_mean"] >= args.limit
                        lasting += full
                        if i >= len(rows) - args.last:
                            lasting_last += full
                            total_last += 1
                        (lasting_scores if full else other_scores).append(r["normalized"])
                        if not full:
                            other_lengths.append(r["length_mean"])
                if count == 0:
                    continue
                total = len(lasting_scores) + len(other_scores)
                lengths = f"{min(other_lengths):.1f} to {max(other_lengths):.1f}" if other_lengths else "-"
                print(f"| {dataset} | {learner} | {condition} | {count} | {lasting} of {total} | "
                      f"{lasting_last} of {total_last} | {score_range(lasting_scores)} | {score_range(other_scores)} | "
                      f"{lengths} |")


if __name__ == "__main__":
    main()
