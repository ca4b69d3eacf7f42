#!/usr/bin/env python3
"""Cross-check of hipode-learn's TD3+BC against the PyTorch one (consumers/python/td3bc_learner.py,
CORL's) at the level of scores: runs deploy/pipelines/torch-cross-check.yaml (both learners on the same
real stream, seeds 0-2 each, the same evaluation episodes), then compares the two learners' scores over
seeds with a Welch t test (hipode.welch_t_test, common/stats). The two draw different batches, so they
can only agree in distribution: the check passes when the 95% interval of the difference of the
statistic chosen beforehand (the mean of the last 3 evaluations) contains 0.

    /usr/bin/python3 tests/python/cross_check.py                       # the full check (~17 min on 2 cores)
    /usr/bin/python3 tests/python/cross_check.py --from runs/torch-cross-check-...   # a finished run folder
    /usr/bin/python3 tests/python/cross_check.py --record results/torch-cross-check/<date>.json

Exit code 0 if they agree, 1 if they do not, 2 on errors (a learner's evaluations missing, the launch
failing). Needs Debian's python3, python3-numpy and python3-torch, and a build (build/bin, build/python).
"""
import argparse
import csv
import datetime
import json
import os
import platform
import subprocess
import sys
import time

SOURCE = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
DESCRIPTION = os.path.join(SOURCE, "deploy", "pipelines", "torch-cross-check.yaml")
LEARNERS = {"cpp": "hipode-learn (C++)", "torch": "td3bc_learner.py (PyTorch)"}
LAST_K = 3  # evaluations averaged in the primary statistic


def read_evaluations(path):
    """[(step, normalized score)] of one learner's evaluations.csv (hipode-learn's columns; the PyTorch
    stage writes the same)."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no evaluations (did the learner run? see the run folder's logs/)")
    with open(path) as f:
        rows = list(csv.DictReader(f))
    try:
        curve = [(int(r["step"]), float(r["normalized"])) for r in rows]
    except (KeyError, ValueError) as e:
        raise ValueError(f"{path}: not an evaluations.csv with step and normalized columns ({e})") from None
    if not curve:
        raise ValueError(f"{path}: no evaluation rows")
    return curve


def load(run_dir, seeds):
    """{learner: {seed: curve}} from a torch-cross-check run folder; every curve must have the same steps."""
    curves = {kind: {s: read_evaluations(os.path.join(run_dir, "learn", f"{kind}-s{s}", "evaluations.csv"))
                     for s in seeds} for kind in LEARNERS}
    steps = {tuple(step for step, _ in c) for per_seed in curves.values() for c in per_seed.values()}
    if len(steps) != 1:
        raise ValueError(f"{run_dir}: the learners evaluated at different steps: {sorted(steps)}")
    return curves


def summarize(values):
    import numpy as np
    v = np.asarray(values, float)
    return {"values": [float(x) for x in v], "mean": float(v.mean()), "std": float(v.std(ddof=1))}


def compare(curves, confidence=0.95):
    """Per statistic (last, mean of the last LAST_K evaluations, best): each learner's mean +- std over
    seeds and the Welch test of torch - cpp; the verdict on the primary statistic."""
    import hipode
    statistics = {
        "last": lambda c: c[-1][1],
        f"mean_last_{LAST_K}": lambda c: sum(score for _, score in c[-LAST_K:]) / len(c[-LAST_K:]),
        "best": lambda c: max(score for _, score in c),
    }
    out = {}
    for name, f in statistics.items():
        per = {kind: summarize([f(curves[kind][s]) for s in sorted(curves[kind])]) for kind in LEARNERS}
        test = hipode.welch_t_test(per["torch"]["values"], per["cpp"]["values"], confidence)
        out[name] = {**per, "torch_minus_cpp": {"mean": test.mean_difference, "ci_low": test.ci_low,
                                                 "ci_high": test.ci_high, "dof": test.dof, "p_value": test.p_value}}
    primary = out[f"mean_last_{LAST_K}"]["torch_minus_cpp"]
    agree = primary["ci_low"] <= 0 <= primary["ci_high"]
    return out, agree


def curve_table(curves):
    import numpy as np
    steps = [step for step, _ in next(iter(curves["cpp"].values()))]
    lines = ["| step | " + " | ".join(f"{LEARNERS[k]} mean +- std" for k in LEARNERS) + " |",
             "|---:|" + "---:|" * len(LEARNERS)]
    for i, step in enumerate(steps):
        cells = []
        for kind in LEARNERS:
            v = np.array([c[i][1] for c in curves[kind].values()])
            cells.append(f"{v.mean():.1f} +- {v.std(ddof=1):.1f}")
        lines.append(f"| {step} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def report(curves, stats, agree, confidence):
    lines = [f"TD3+BC, hipode-learn vs PyTorch, seeds {sorted(curves['cpp'])} each (normalized D4RL score)", "",
             curve_table(curves), "",
             f"| statistic | {LEARNERS['cpp']} | {LEARNERS['torch']} | torch - cpp [{confidence:.0%} Welch CI] | p |",
             "|---|---:|---:|---:|---:|"]
    for name, s in stats.items():
        d = s["torch_minus_cpp"]
        lines.append(f"| {name} | {s['cpp']['mean']:.1f} +- {s['cpp']['std']:.1f} | {s['torch']['mean']:.1f} +- "
                     f"{s['torch']['std']:.1f} | {d['mean']:+.1f} [{d['ci_low']:+.1f}, {d['ci_high']:+.1f}] | "
                     f"{d['p_value']:.2f} |")
    lines += ["", f"verdict ({'mean_last_%d' % LAST_K}, chosen beforehand): " +
              ("AGREE: the interval contains 0" if agree else "DISAGREE: the interval excludes 0")]
    return "\n".join(lines)


def launch(args):
    """Runs the description; returns the run folder."""
    bin_dir = os.path.abspath(args.bin_dir)
    run_dir = args.run_dir or os.path.join(SOURCE, "runs", "torch-cross-check-" +
                                           datetime.datetime.utcnow().strftime("%Y%m%d-%H%M%S"))
    command = [os.path.join(bin_dir, "hipode-launch"), DESCRIPTION, "--run-dir", run_dir,
               "--set", "source_dir=" + SOURCE, "--set", f"steps={args.steps}",
               "--set", f"eval_every={args.eval_every}", "--set", f"eval_episodes={args.eval_episodes}"]
    if args.domain is not None:
        command += ["--set", f"domain={args.domain}"]
    print("cross_check: " + " ".join(command), file=sys.stderr, flush=True)
    code = subprocess.call(command, cwd=SOURCE)
    if code != 0:
        raise RuntimeError(f"hipode-launch exited {code}; its run folder {run_dir} has every stage's logs")
    return run_dir


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--from", dest="from_dir", help="compare a finished run folder instead of running one")
    parser.add_argument("--run-dir", help="the new run's folder (default runs/torch-cross-check-<UTC time>)")
    parser.add_argument("--bin-dir", default=os.path.join(SOURCE, "build", "bin"), help="the build's executables")
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--eval-every", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--domain", type=int, help="DDS domain (default: the description's)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per learner in the run folder (0..N-1)")
    parser.add_argument("--confidence", type=float, default=0.95)
    parser.add_argument("--record", help="write the result as JSON here (e.g. results/torch-cross-check/<date>.json)")
    args = parser.parse_args()
    sys.path.insert(0, os.path.join(os.path.abspath(args.bin_dir), "..", "python"))  # the build's hipode package
    try:
        import hipode  # noqa: F401  (compare() uses it: fail here, before a run of a quarter of an hour)
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"cross_check: {e}: needs Debian's python3-numpy and the build's hipode package "
              f"({os.path.join(os.path.abspath(args.bin_dir), '..', 'python')}; build with deploy/build.sh, "
              f"or give --bin-dir)", file=sys.stderr)
        return 2

    start = time.monotonic()
    try:
        run_dir = args.from_dir or launch(args)
        curves = load(run_dir, range(args.seeds))
        stats, agree = compare(curves, args.confidence)
    except (OSError, ValueError, RuntimeError) as e:
        print(f"cross_check: {e}", file=sys.stderr)
        return 2
    print(report(curves, stats, agree, args.confidence))
    if args.record:
        git = lambda *a: subprocess.run(["git", "-C", SOURCE, *a], capture_output=True, text=True).stdout.strip()
        commit, changed = git("rev-parse", "HEAD"), git("status", "--porcelain", "--untracked-files=no")
        record = {"check": "torch-cross-check", "description": os.path.relpath(DESCRIPTION, SOURCE),
                  "run_dir": os.path.relpath(os.path.abspath(run_dir), SOURCE), "commit": commit,
                  "changed_files": changed.splitlines(),  # uncommitted changes to tracked files when it ran
                  "date": datetime.datetime.utcnow().strftime("%Y-%m-%dT%H:%M:%SZ"), "machine": platform.processor()
                  or platform.machine(), "wall_seconds": None if args.from_dir else time.monotonic() - start,
                  "primary_statistic": f"mean_last_{LAST_K}", "confidence": args.confidence, "agree": agree,
                  "statistics": stats,
                  "curves": {k: {str(s): c for s, c in per.items()} for k, per in curves.items()}}
        os.makedirs(os.path.dirname(os.path.abspath(args.record)), exist_ok=True)
        with open(args.record, "w") as f:
            json.dump(record, f, indent=1)
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
