#!/usr/bin/env python3
"""PyTorch peer of hipode-bench-train: the training steps of common/python/hipode_torch/learners.py (CORL's
TD3+BC, IQL and CQL, BCQ's VAE; --variant corl) or the same math tuned as a careful user would
(torch_tuned_steps.py; --variant tuned) on batches of random transitions already on the CPU,
timed as the C++ side times its own: warm-up, then the median of several timed repeats,
batch sampling included. Prints one JSON object.

With --serve it instead reads commands from stdin, one per line, so hipode-bench-train can
alternate its own repeats with the peer's (fair when other processes load the cores):
  time <algo> <seconds>   -> {"algo": ..., "steps_per_s": ...}   (warm-up on first use)
  quit

Run with one thread and OpenBLAS (Debian torch links libblas.so.3; with the reference BLAS
it is ~20x slower; OpenBLAS picks its kernels from CPUID, and the report says which: "blas"), e.g.
  LD_PRELOAD=/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0 \\
  OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \\
  /usr/bin/python3 torch_td3bc_step.py --algo td3_bc,iql --seconds 2
"""
import argparse
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "common", "python"))
from hipode_torch.learners import TD3_BC, VAE, ContinuousCQL, ImplicitQLearning  # noqa: E402
from blas_probe import blas_in_use  # noqa: E402  (beside this script)
from torch_tuned_steps import make_tuned_step  # noqa: E402  (beside this script)


def make_step(algo, args):
    """A callable doing one training step on a batch."""
    if args.variant == "tuned":
        if algo not in ("td3_bc", "iql", "cql", "cvae"):
            raise SystemExit(f"unknown --algo {algo}")
        return make_tuned_step(algo, args.obs, args.act, args.hidden)
    if algo == "td3_bc":
        learner = TD3_BC(args.obs, args.act, args.hidden)
        return learner.train
    if algo == "iql":
        learner = ImplicitQLearning(args.obs, args.act, args.hidden, max_steps=1000000)
        return learner.train
    if algo == "cql":
        learner = ContinuousCQL(args.obs, args.act, args.hidden, n_hidden=3)
        return learner.train
    if algo == "cvae":
        learner = VAE(args.obs, args.act, 2 * args.act)
        return learner.train_step
    raise SystemExit(f"unknown --algo {algo}")


def time_steps(step, sample, warmup, seconds, repeats):
    for _ in range(warmup):
        step(sample())
    rates = []
    for _ in range(repeats):
        steps, start = 0, time.perf_counter()
        while True:
            step(sample())
            steps += 1
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        rates.append(steps / elapsed)
    return statistics.median(rates), rates


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", default="td3_bc", help="comma-separated: td3_bc, iql, cql, cvae")
    parser.add_argument("--variant", choices=("corl", "tuned"), default="corl",
                        help="CORL's code as written, or the same math tuned (torch_tuned_steps.py)")
    parser.add_argument("--obs", type=int, default=11)
    parser.add_argument("--act", type=int, default=3)
    parser.add_argument("--hidden", type=int, default=256)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--seconds", type=float, default=2.0, help="seconds per timed repeat")
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dataset", type=int, default=100000, help="random transitions to sample from")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--serve", action="store_true", help="answer 'time <algo> <seconds>' lines on stdin")
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    n = args.dataset
    data = (torch.randn(n, args.obs), torch.rand(n, args.act) * 2 - 1, torch.randn(n, 1),
            torch.randn(n, args.obs), (torch.rand(n, 1) < 0.01).float())

    def sample():
        idx = torch.randint(0, n, (args.batch,))
        return [t[idx] for t in data]

    info = {
        "implementation": "pytorch",
        "variant": args.variant,
        "torch_version": torch.__version__,
        "threads": torch.get_num_threads(),
        "preloaded": os.environ.get("LD_PRELOAD", ""),
        "blas": blas_in_use(),
    }
    if args.serve:
        print(json.dumps(info), flush=True)
        steps = {}
        for line in sys.stdin:
            words = line.split()
            if not words or words[0] == "quit":
                break
            algo, seconds = words[1], float(words[2])
            if algo not in steps:
                steps[algo] = make_step(algo, args)
                time_steps(steps[algo], sample, args.warmup if algo != "cql" else 2, 0.0, 1)
            rate, _ = time_steps(steps[algo], sample, 0, seconds, 1)
            print(json.dumps({"algo": algo, "steps_per_s": rate}), flush=True)
        return

    results = {}
    for algo in args.algo.split(","):
        step = make_step(algo, args)
        warmup = args.warmup if algo != "cql" else 2
        rate, rates = time_steps(step, sample, warmup, args.seconds, args.repeats)
        results[algo] = {"steps_per_s": rate, "steps_per_s_all": rates}
    info["results"] = results
    print(json.dumps(info))


if __name__ == "__main__":
    main()
