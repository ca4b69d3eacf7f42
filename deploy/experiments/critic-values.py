#!/usr/bin/python3
"""How high TD3+BC's critic values its data, per dataset and condition, paired by seed.

From every finished TD3+BC run of an experiment (work/<experiment>/runs/, the bulky files the
records summarize: these figures are not in the records; finished: its record is in
results/<experiment>/):
- by default, the mean over seeds of q1_mean (the first critic's mean Q over a training batch, 230
  real and 26 synthetic samples with synthetic data) over the last steps, from metrics.jsonl;
- with --probe, the final critic on the same real rows in every condition, Q1(s, a) and
  Q1(s, pi(s)), and on the run's own synthetic rows (hipode-critic-probe); with --true-states N
  also the true discounted return of the run's actor from N of those states, rolled out in the
  task, and the critic's error on it;
each beside its paired difference to real only and its value on every seed.

    deploy/experiments/critic-values.py                       # evidence, steps after 150 000
    deploy/experiments/critic-values.py --probe               # the final critics on the data's rows
    deploy/experiments/critic-values.py --probe --true-states 200   # and against their policies' true returns
                                                              # (records: results/evidence/critic-probe/;
                                                              # a run's record newer than its policy is reused)
    deploy/experiments/critic-values.py --experiment diagnosis-hopper-medium --after 100000
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import sys


def batch_q(run: pathlib.Path, after: int):
    """{"batch Q": mean of q1_mean over the train lines after step `after`}, or {} if none."""
    values = []
    with (run / "metrics.jsonl").open() as lines:
        for line in lines:
            m = json.loads(line)
            if m.get("kind") == "train" and m["step"] > after and "q1_mean" in m:
                values.append(m["q1_mean"])
    return {"batch Q": statistics.mean(values)} if values else {}


def earlier_probe(record: pathlib.Path, command, policy: pathlib.Path):
    """The probe's JSON in `record` if it was made by the same arguments after `policy` was written,
    else None. The probe is deterministic, so its record of a run's final policy stands until the
    run is made again (a remade synthetic file, a rerun)."""
    if not record.exists() or record.stat().st_mtime < policy.stat().st_mtime:
        return None
    report = json.loads(record.read_text())
    return report if report.get("command", [])[1:] == command[1:] else None


def probed_q(run: pathlib.Path, probe: str, max_rows: int, true_states: int, records: pathlib.Path, reuse: bool):
    """The final critic on the run's real rows and on its synthetic rows (hipode-critic-probe), and
    with true_states > 0 its error on its own policy's true return from real states. The probe's
    JSON goes to records/<dataset>-td3bc-<condition>-<seed>.json (hipode-experiment report's table);
    with `reuse`, a record of the same probe made after the run's policy is read instead."""
    command = [probe, "--run", str(run), "--max-rows", str(max_rows), "--json"]
    if true_states > 0:
        command += ["--true-states", str(true_states)]
    seed, condition, dataset = run.name, run.parent.name, run.parent.parent.parent.name
    record = records / f"{dataset}-td3bc-{condition}-{seed}.json"
    report = earlier_probe(record, command, run / "policy.ckpt") if reuse else None
    if report is None:
        out = subprocess.run(command, capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(f"{probe} --run {run}: exit {out.returncode}: {out.stderr.strip()}")
        report = json.loads(out.stdout)
        if report.get("step") != report.get("steps"):
            sys.exit(f"{probe} --run {run}: its checkpoint is at step {report.get('step')} of {report.get('steps')}, "
                     "but the run has a record: was it started again? (hipode-experiment status)")
        records.mkdir(parents=True, exist_ok=True)
        report.update({"dataset": dataset, "learner": "td3bc", "condition": condition, "seed": int(seed[1:])})
        record.write_text(json.dumps(report, indent=1) + "\n")
    files = report["files"]
    values = {"Q1(s, a), real rows": files[0]["q_data_action"], "Q1(s, pi(s)), real rows": files[0]["q_policy_action"]}
    if len(files) > 1:
        values["Q1(s, a), its synthetic rows"] = statistics.mean(f["q_data_action"] for f in files[1:])
    if "truth" in report:
        values["true return of pi from real states"] = report["truth"]["true_return"]
        values["Q1(s, pi(s)) - true return"] = report["truth"]["error"]
        values["Q1(s, pi(s)) - true return with the target noise"] = report["truth"]["smoothed_error"]
    return values


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--experiment", default="evidence")
    parser.add_argument("--work", default="work", help="the experiments' work folder")
    parser.add_argument("--results", default="results",
                        help="the experiments' records (a run counts once its record is there)")
    parser.add_argument("--after", type=int, default=150000, help="average the batch Q of the steps after this one")
    parser.add_argument("--probe", action="store_true", help="probe the final critics (hipode-critic-probe)")
    parser.add_argument("--probe-bin", default="build/bin/hipode-critic-probe")
    parser.add_argument("--max-rows", type=int, default=100000, help="rows per file the probe values")
    parser.add_argument("--records", default=None,
                        help="with --probe: where each probe's JSON goes (default: results/<experiment>/critic-probe)")
    parser.add_argument("--true-states", type=int, default=0,
                        help="with --probe: real states each run's actor is also rolled out from (the critic's error)")
    parser.add_argument("--again", action="store_true",
                        help="with --probe: probe every run, even one whose record of the same probe is newer than its policy")
    args = parser.parse_args()
    runs = pathlib.Path(args.work) / args.experiment / "runs"
    if not runs.is_dir():
        sys.exit(f"{runs}: no such folder (run the experiment first: hipode-experiment run ...)")
    results = pathlib.Path(args.results) / args.experiment
    records = pathlib.Path(args.records or results / "critic-probe")
    print("| dataset | condition | figure | mean over seeds | - real only, paired | by seed |")
    print("|---|---|---|---:|---:|---|")
    for dataset in sorted(p.name for p in runs.iterdir() if (p / "td3bc").is_dir()):
        by_condition = {}  # condition -> figure -> seed -> value
        conditions = sorted((p.name for p in (runs / dataset / "td3bc").iterdir()), key=lambda c: (c != "real", c))
        for condition in conditions:
            for run in sorted((runs / dataset / "td3bc" / condition).iterdir()):
                # A run is finished once the runner wrote its record; a stopped or running one has a
                # policy.ckpt too (where it stopped) and a checkpoint the learner is still replacing.
                finished = results / dataset / "td3bc" / condition / f"{run.name}.json"
                if not finished.exists() or not (run / "metrics.jsonl").exists():
                    continue
                if args.probe:
                    values = probed_q(run, args.probe_bin, args.max_rows, args.true_states, records, not args.again)
                else:
                    values = batch_q(run, args.after)
                for figure, value in values.items():
                    by_condition.setdefault(condition, {}).setdefault(figure, {})[run.name] = value
        real = by_condition.get("real", {})
        for condition, figures in by_condition.items():
            for figure, q in figures.items():
                paired = {s: q[s] - real[figure][s] for s in sorted(q) if s in real.get(figure, {})}
                shown = condition != "real" and paired
                difference = f"{statistics.mean(paired.values()):+.1f}" if shown else ""
                seeds = ", ".join(f"{s} {d:+.1f}" for s, d in paired.items()) if shown else ""
                print(f"| {dataset} | {condition} | {figure} | {statistics.mean(q.values()):.1f} ({len(q)} seeds) | "
                      f"{difference} | {seeds} |")


if __name__ == "__main__":
    main()
