#!/usr/bin/env python3
"""A PyTorch learner stage: CORL's TD3+BC (common/python/hipode_torch/learners.py) trained on
hipode's real + synthetic streams with hipode-learn's rules, evaluated in the project's own MuJoCo
task (hipode.Episode), reporting on the bus as the C++ learners do (hipode/status,
hipode/learner_report), so hipode-launch and hipode-dashboard show it beside them.

hipode-learn's rules kept here:
  - it waits until every stream is done (every writer complete, aborted or lost), then trains in
    an order fixed by the data alone (each side's rows sorted by their bytes): the same data and
    seed give the same run whatever vendors, shards or arrival order brought them;
  - every batch holds round(share x B) synthetic samples and the rest real, each drawn uniformly
    with replacement (0 synthetic without synthetic data);
  - states are normalized by the real stream's description (its obs_mean, obs_std), else by the
    real data's own mean and std; rewards are not scaled;
  - evaluation: deterministic actions, episode i reset with hipode.evaluation_seed(seed, i).

In a pipeline description:
    - name: learn/torch-td3bc
      role: consumer
      exe: /usr/bin/python3
      script: consumers/python/td3bc_learner.py
      args: [--name, "${stage}", --synthetic-stream, synthetic, --steps, "30000"]

Prints "ready" once subscribed, a JSON summary as its last stdout line (last_score, best_score,
evaluations, as hipode-learn's --json). Exit code: 0 trained on complete, clean streams; 1 a stream
incomplete or with rejected batches; 2 an error.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

_here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(_here, "..", "..", "common", "python"))  # hipode_torch, from the source tree
sys.path.insert(0, os.path.join(_here, "..", "..", "build", "python"))   # hipode, from the build beside it
import hipode  # noqa: E402
from hipode_torch.learners import TD3_BC  # noqa: E402

FIELDS = ("obs", "actions", "rewards", "next_obs", "terminals")


def canonical(rows):
    """Rows (a dict of arrays) sorted by their bytes: an order of the multiset of rows only."""
    n = len(rows["rewards"])
    if n == 0:
        return rows
    packed = np.concatenate([np.ascontiguousarray(rows[k]).reshape(n, -1).view(np.uint8) for k in FIELDS], axis=1)
    order = np.lexsort(packed.T[::-1])
    return {k: v[order] for k, v in rows.items()}


def read_streams(bus, name, streams, timeout_s, status):
    """Every stream until done; returns ({stream: rows}, {stream: report})."""
    readers = {s: hipode.Reader(bus, s, name=name) for s in streams}
    parts = {s: [] for s in streams}
    print("ready", flush=True)
    deadline = time.monotonic() + timeout_s
    received = 0
    while time.monotonic() < deadline and not all(r.done() for r in readers.values()):
        for s, r in readers.items():
            b = r.poll(0.02)
            if b is not None:
                parts[s].append(b)
                received += len(b)
        status.update(hipode.RUNNING, f"waiting for data: {received} transitions", received, 0)
    reports = {}
    for s, r in readers.items():
        r.settle(5)
        reports[s] = r.report()
    rows = {}
    for s in streams:
        if parts[s]:
            rows[s] = {k: np.concatenate([getattr(b, k) for b in parts[s]]) for k in FIELDS}
        else:
            rows[s] = None
    return rows, reports


def main():
    parser = hipode.add_bus_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                                              formatter_class=argparse.RawDescriptionHelpFormatter))
    parser.add_argument("--name", default="learn/torch-td3bc", help="this learner's name on the bus")
    parser.add_argument("--stream", default="real", help="the real data's stream")
    parser.add_argument("--synthetic-stream", action="append", default=[], help="a synthetic stream (repeat)")
    parser.add_argument("--synthetic-share", type=float, default=0.1, help="synthetic samples per batch")
    parser.add_argument("--steps", type=int, default=30000, help="gradient steps")
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--hidden", type=int, default=256)
    parser.add_argument("--eval-every", type=int, default=5000, help="steps between evaluations (and after the last)")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--task", default="", help="evaluation task (default: the real stream's description)")
    parser.add_argument("--timeout", type=float, default=600, help="seconds to wait for every stream to be done")
    parser.add_argument("--run-dir", default="", help="evaluations.csv and result.json go here ('' none)")
    args = parser.parse_args()

    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # one thread: the same floats every run
    start = time.monotonic()
    with hipode.participant_from(args, name=args.name) as bus:
        streams = [args.stream] + args.synthetic_stream
        status = hipode.Status(bus, args.name, "consumer", reads=streams)
        rows, reports = read_streams(bus, args.name, streams, args.timeout, status)
        clean = all(r["complete"] and r["batches_rejected"] == 0 for r in reports.values())
        real = rows[args.stream]
        if real is None:
            status.update(hipode.FAILED, f"no real transition on '{args.stream}'")
            print(json.dumps({"name": args.name, "error": "no real data", "streams": reports}), flush=True)
            return 2
        real = canonical(real)
        synthetic = [canonical(rows[s]) for s in args.synthetic_stream if rows[s] is not None]
        synthetic = {k: np.concatenate([r[k] for r in synthetic]) for k in FIELDS} if synthetic else None
        description = reports[args.stream].get("description", {})
        task = args.task or description.get("task", "")
        mean = np.asarray(description.get("obs_mean") or real["obs"].mean(0), np.float32)
        std = np.asarray(description.get("obs_std") or real["obs"].std(0), np.float32) + 1e-3
        obs_dim, action_dim = real["obs"].shape[1], real["actions"].shape[1]

        def tensors(side):
            return [torch.from_numpy((side["obs"] - mean) / std), torch.from_numpy(side["actions"]),
                    torch.from_numpy(side["rewards"].astype(np.float32)).unsqueeze(1),
                    torch.from_numpy((side["next_obs"] - mean) / std),
                    torch.from_numpy(side["terminals"].astype(np.float32)).unsqueeze(1)]

        real_t = tensors(real)
        synth_t = tensors(synthetic) if synthetic is not None else None
        k = int(round(args.synthetic_share * args.batch)) if synth_t is not None else 0
        learner = TD3_BC(obs_dim, action_dim, args.hidden)
        generator = torch.Generator().manual_seed(args.seed)

        def policy(obs):
            with torch.no_grad():
                x = torch.from_numpy(((obs - mean) / std).astype(np.float32)).unsqueeze(0)
                return learner.actor(x).squeeze(0).numpy()

        evaluations, best = [], -float("inf")
        n_real, n_synth = len(real["rewards"]), 0 if synthetic is None else len(synthetic["rewards"])
        for step in range(1, args.steps + 1):
            ri = torch.randint(0, n_real, (args.batch - k,), generator=generator)
            batch = [t[ri] for t in real_t]
            if k:
                si = torch.randint(0, n_synth, (k,), generator=generator)
                batch = [torch.cat([b, t[si]]) for b, t in zip(batch, synth_t)]
            learner.train(batch)
            if step % 250 == 0:
                status.metric("step", step)
                status.metric("steps", args.steps)
                status.update(hipode.RUNNING, f"step {step}/{args.steps}", n_real + n_synth, step)
            if step % args.eval_every == 0 or step == args.steps:
                ret, ret_std, score = hipode.evaluate(policy, task, args.eval_episodes, args.seed)
                best = max(best, score)
                evaluations.append({"step": step, "return_mean": ret, "return_std": ret_std, "score": score})
                bus.learner_report(args.name, "td3bc", step, score, best, real_seen=n_real, synthetic_seen=n_synth,
                                   return_mean=ret, return_std=ret_std)
        last = evaluations[-1]
        summary = {"name": args.name, "algo": "td3bc", "implementation": "pytorch " + torch.__version__,
                   "task": task, "steps": args.steps, "seed": args.seed, "real_received": n_real,
                   "synthetic_received": n_synth, "synthetic_share": args.synthetic_share if k else 0,
                   "complete": clean, "canonical_order": True, "last_score": last["score"], "best_score": best,
                   "last_return_mean": last["return_mean"], "last_return_std": last["return_std"],
                   "evaluations": evaluations, "seconds": time.monotonic() - start, "run_dir": args.run_dir,
                   "streams": reports}
        if args.run_dir:
            os.makedirs(args.run_dir, exist_ok=True)
            # As hipode-learn's run folder has them: hipode-launch draws every learner's curve from these.
            with open(os.path.join(args.run_dir, "evaluations.csv"), "w") as f:
                f.write("step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n")
                best_so_far = -float("inf")
                for e in evaluations:
                    best_so_far = max(best_so_far, e["score"])
                    f.write(f"{e['step']},{e['return_mean']},{e['return_std']},{e['score']},{best_so_far},{n_real},{n_synth}\n")
            with open(os.path.join(args.run_dir, "config.json"), "w") as f:
                json.dump({"algo": "td3bc", "implementation": "pytorch", "task": task, "real_stream": args.stream,
                           "synthetic_streams": args.synthetic_stream, "synthetic_share": args.synthetic_share,
                           "steps": args.steps, "batch": args.batch, "hidden": args.hidden, "seed": args.seed,
                           "eval_every": args.eval_every, "eval_episodes": args.eval_episodes}, f, indent=1)
            with open(os.path.join(args.run_dir, "result.json"), "w") as f:
                json.dump(summary, f, indent=1)
        status.update(hipode.DONE if clean else hipode.FAILED,
                      f"done: {args.steps} steps, score {last['score']:.1f} (best {best:.1f})", n_real + n_synth,
                      args.steps)
        print(json.dumps(summary), flush=True)
        return 0 if clean else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except hipode.HipodeError as e:
        print(f"td3bc_learner: {e}", file=sys.stderr)
        sys.exit(2)
