#!/usr/bin/env python3
"""A generator stage in Python: Gaussian state noise, the smallest augmenter, as the template of a
user's own method (a SynthER-style model, a PyTorch generator) on hipode's bus.

It reads the whole real stream (every writer, proven complete), makes `--amount` x real synthetic
transitions by taking real ones and adding noise to the state and next state, sigma x the state's
standard deviation per dimension (actions and rewards kept), and publishes them as an accounted
synthetic stream that hipode-learn mixes in (--synthetic-stream). Same seed and the same rows in,
the same stream out, whatever order they arrived in.

In a pipeline description (deploy/README.md):
    - name: augment/noise
      role: augmenter
      exe: /usr/bin/python3
      script: augmenters/python/noise_augmenter.py
      args: [--name, "${stage}", --expect-readers, "2"]

Prints "ready" once it reads the stream, then a JSON summary as its last stdout line. Exit code:
0 published and every expected reader complete, 1 input incomplete or readers missing, 2 an error.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "python"))
import hipode  # noqa: E402  (PYTHONPATH=build/python, or the build tree beside the source)


FIELDS = ("obs", "actions", "rewards", "next_obs", "terminals", "timeouts", "episode_ids", "step_ids")


def canonical(real):
    """The rows in an order of their contents alone: by episode and step (the dataset's order for a
    producer's stream), ties by the rows' bytes. Arrival order is not one: a batch lost and repaired
    comes after later ones, so drawing rows by arrival position made another stream for the same
    seed (seen under load in Python.PythonStage.test_the_pytorch_learner_gives_the_same_scores_...)."""
    n = len(real["rewards"])
    packed = np.concatenate([np.ascontiguousarray(real[k]).reshape(n, -1).view(np.uint8) for k in FIELDS], axis=1)
    order = np.lexsort([*packed.T[::-1], real["step_ids"], real["episode_ids"]])  # the last key sorts first
    return {k: v[order] for k, v in real.items()}


def generate(real, amount, sigma, seed):
    """Synthetic transitions from `real` (a dict of arrays): a random draw of rows (with
    replacement past 1 x), states and next states moved by independent Gaussian noise."""
    rng = np.random.default_rng(seed)
    n = len(real["rewards"])
    m = int(round(amount * n))
    rows = rng.integers(0, n, m) if m > n else rng.permutation(n)[:m]
    rows.sort()  # the stream keeps the dataset's order: a reader can tell which rows were used
    scale = sigma * real["obs"].std(axis=0, dtype=np.float64).astype(np.float32)
    obs = real["obs"][rows] + rng.standard_normal((m, scale.size), dtype=np.float32) * scale
    next_obs = real["next_obs"][rows] + rng.standard_normal((m, scale.size), dtype=np.float32) * scale
    return {"obs": obs, "actions": real["actions"][rows], "rewards": real["rewards"][rows], "next_obs": next_obs,
            "terminals": real["terminals"][rows], "timeouts": real["timeouts"][rows],
            "episode_ids": real["episode_ids"][rows], "step_ids": real["step_ids"][rows]}


def main():
    parser = hipode.add_bus_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                                              formatter_class=argparse.RawDescriptionHelpFormatter))
    parser.add_argument("--name", default="augment/noise", help="this stage's name on the bus")
    parser.add_argument("--stream", default="real", help="the dataset stream to read")
    parser.add_argument("--out-stream", default="synthetic", help="the synthetic stream to publish")
    parser.add_argument("--amount", type=float, default=0.5, help="synthetic transitions per real one")
    parser.add_argument("--sigma", type=float, default=0.01, help="noise, in units of each state dimension's std")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=256, help="transitions per batch")
    parser.add_argument("--input-timeout", type=float, default=600, help="seconds to wait for the whole real stream")
    parser.add_argument("--expect-readers", type=int, default=0, help="wait until this many readers have it all")
    parser.add_argument("--linger", type=float, default=600, help="seconds to wait for them")
    args = parser.parse_args()

    start = time.monotonic()
    with hipode.participant_from(args, name=args.name) as bus:
        status = hipode.Status(bus, args.name, "augmenter", reads=[args.stream], writes=[args.out_stream])
        status.update(hipode.STARTING, "starting")
        reader = hipode.Reader(bus, args.stream, name=args.name, writer_timeout_s=10)
        print("ready", flush=True)
        parts = []
        received = 0
        for b in reader.batches(timeout_s=args.input_timeout):
            parts.append(b)
            received += len(b)
            status.update(hipode.RUNNING, f"receiving '{args.stream}': {received} transitions", received, 0)
        reader.settle(10)
        report = reader.report()
        if not report["complete"] or not parts:
            status.update(hipode.FAILED, f"input incomplete: {report.get('errors', [])[:3]}", received, 0)
            print(json.dumps({"name": args.name, "real_received": received, "input_complete": False,
                              "input": report}), flush=True)
            return 1
        real = canonical({k: np.concatenate([getattr(b, k) for b in parts]) for k in FIELDS})
        synth = generate(real, args.amount, args.sigma, args.seed)
        m, obs_dim, action_dim = len(synth["rewards"]), real["obs"].shape[1], real["actions"].shape[1]
        status.metric("candidates", m)
        status.metric("accepted", m)
        status.metric("rejected", 0)
        status.metric("acceptance_rate", 1.0)

        # The writer is made once the input is in, as hipode-augment makes its own (docs/bus.md):
        # its heartbeats tell the synthetic stream's readers a writer is coming.
        description = report.get("description", {})
        writer = hipode.Writer(bus, args.out_stream, name=args.name, obs_dim=obs_dim, action_dim=action_dim,
                               synthetic=True, generator_id=f"{args.name}/v1")
        writer.describe(task=description.get("task", ""), dataset=description.get("dataset", "data") + "-noise",
                        source="noise_augmenter.py", transition_count=m,
                        episode_count=len(np.unique(synth["episode_ids"])), writer_count=1,
                        obs_mean=synth["obs"].mean(axis=0), obs_std=synth["obs"].std(axis=0),
                        reward_mean=float(synth["rewards"].mean()), reward_std=float(synth["rewards"].std()))
        for first in range(0, m, args.batch):
            rows = slice(first, min(m, first + args.batch))
            writer.publish(**{k: v[rows] for k, v in synth.items()})
            status.update(hipode.RUNNING, f"publishing '{args.out_stream}': {rows.stop}/{m}", received, rows.stop)
        writer.finish()
        complete_readers = 0
        if args.expect_readers:
            status.update(hipode.RUNNING, f"published {m}; waiting for {args.expect_readers} reader(s)", received, m)
            complete_readers = writer.wait_for_complete_readers(args.expect_readers, args.linger)
        ok = complete_readers >= args.expect_readers
        status.update(hipode.DONE if ok else hipode.FAILED,
                      f"published {m} to {complete_readers} reader(s)" + ("" if ok else ", readers missing"), received, m)
        print(json.dumps({"name": args.name, "method": "noise", "real_received": received, "synthetic": m,
                          "synthetic_published": m, "accepted": m, "rejected": 0, "sigma": args.sigma,
                          "batches_published": writer.batches_published, "batches_resent": writer.batches_resent,
                          "complete_readers": complete_readers, "input_complete": True,
                          "seconds": time.monotonic() - start}), flush=True)
        return 0 if ok else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except hipode.HipodeError as e:
        print(f"noise_augmenter: {e}", file=sys.stderr)
        sys.exit(2)
