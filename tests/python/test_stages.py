"""A Python stage in a pipeline: augmenters/python/noise_augmenter.py started by hipode-launch from
tests/python/pipelines/noise.yaml (exe /usr/bin/python3, its script first), between hipode-produce
and hipode-learn, which mixes its synthetic stream in, and the PyTorch TD3+BC learner stage. DDS
domains 138 and 139.
"""
import json
import os
import subprocess
import sys
import unittest

import numpy as np

BIN = os.environ.get("HIPODE_BIN_DIR", "build/bin")
LOGS = os.environ.get("HIPODE_TEST_LOG_DIR", os.path.join(os.path.dirname(BIN), "test-logs"))
SOURCE = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def stage(summary, name):
    return next(s for s in summary["stages"] if s["name"] == name)


def test_logs(test):
    """This test's own log folder (Python.<test>, .attempt2 ... when ctest runs it again)."""
    logs = os.path.join(LOGS, f"Python.{test}")
    n = 1
    while os.path.exists(logs if n == 1 else f"{logs}.attempt{n}"):
        n += 1
    logs = logs if n == 1 else f"{logs}.attempt{n}"
    os.makedirs(logs)
    return logs


def launch(logs, label, domain):
    """hipode-launch on noise.yaml on `domain` into logs/label; (exit code, summary, its stderr).
    Tests run side by side: each has its own domain."""
    run = os.path.join(logs, label)
    out_path, err_path = (os.path.join(logs, f"launch-{label}.{ext}") for ext in ("out", "err"))
    with open(out_path, "w") as out, open(err_path, "w") as err:
        code = subprocess.call([os.path.join(BIN, "hipode-launch"), os.path.join(SOURCE, "tests/python/pipelines/noise.yaml"),
                                "--run-dir", run, "--set", "source_dir=" + SOURCE, "--set", f"domain={domain}",
                                "--progress", "lines"],
                               stdout=out, stderr=err, timeout=300)
    with open(err_path) as f:
        launch_log = f.read()
    summary = {}
    if os.path.exists(os.path.join(run, "summary.json")):
        with open(os.path.join(run, "summary.json")) as f:
            summary = json.load(f)
    return code, summary, launch_log


try:
    import torch  # noqa: F401  (Debian's python3-torch: the PyTorch learner stage)
    HAVE_TORCH = True
except ImportError:
    HAVE_TORCH = False


class PythonStage(unittest.TestCase):
    @unittest.skipUnless(HAVE_TORCH, "python3-torch is not installed")
    def test_a_python_generators_stream_is_mixed_in_by_hipode_learn(self):
        code, summary, launch_log = launch(test_logs("PythonStage"), "run", 138)
        self.assertEqual(code, 0, launch_log[-4000:])
        noise = stage(summary, "augment/noise")["result"]
        self.assertEqual(noise["real_received"], 3000)
        self.assertEqual(noise["synthetic_published"], 1500)
        self.assertEqual(noise["complete_readers"], 2)  # hipode-learn and the PyTorch learner
        self.assertEqual(stage(summary, "augment/noise")["command"][1], os.path.join(SOURCE, "augmenters/python/noise_augmenter.py"),
                         "the script comes before the bus options")
        mixed = stage(summary, "learn/noise")["result"]
        self.assertEqual(mixed["real_received"], 3000)
        self.assertEqual(mixed["synthetic_received"], 1500)
        self.assertTrue(mixed["complete"], mixed)
        self.assertEqual(stage(summary, "learn/real")["result"]["synthetic_received"], 0)
        # The launcher followed the Python stages on the bus like any other.
        self.assertEqual(stage(summary, "augment/noise")["last_status"]["state"], "done", launch_log[-2000:])
        # The PyTorch learner trained on both streams, evaluated in the task and reported each evaluation.
        torch_learner = stage(summary, "learn/torch")
        result = torch_learner["result"]
        self.assertEqual((result["real_received"], result["synthetic_received"]), (3000, 1500))
        self.assertTrue(result["complete"], result)
        self.assertEqual([e["step"] for e in result["evaluations"]], [100, 200])
        self.assertEqual(torch_learner["last_report"]["step"], 200)
        self.assertAlmostEqual(torch_learner["last_report"]["normalized_score"], result["last_score"], places=3)
        self.assertIn("learn/torch", [l for l in summary["learning_curves"]["learners"]] if summary.get("learning_curves") else [],
                      "its curve is on the run's chart")

    @unittest.skipUnless(HAVE_TORCH, "python3-torch is not installed")
    def test_the_pytorch_learner_gives_the_same_scores_for_the_same_seed(self):
        logs = test_logs("PythonStageTwice")
        runs = [launch(logs, label, 139) for label in ("first", "second")]
        for code, _, log in runs:
            self.assertEqual(code, 0, log[-3000:])
        # The generator's stream first (its description's moments): the learner can only repeat itself
        # on the same data.
        synthetic = [stage(s, "learn/torch")["result"]["streams"]["synthetic"]["description"] for _, s, _ in runs]
        self.assertEqual(synthetic[0], synthetic[1])
        first, second = (stage(s, "learn/torch")["result"]["evaluations"] for _, s, _ in runs)
        self.assertEqual(first, second)

    def test_the_noise_generator_draws_from_the_rows_not_their_arrival_order(self):
        # A repaired batch arrives after later ones: the same rows in another order make the same stream.
        sys.path.insert(0, os.path.join(SOURCE, "augmenters", "python"))
        import noise_augmenter
        rng = np.random.default_rng(0)
        n = 600
        real = {"obs": rng.standard_normal((n, 11), dtype=np.float32), "actions": rng.standard_normal((n, 3), dtype=np.float32),
                "rewards": rng.standard_normal(n, dtype=np.float32), "next_obs": rng.standard_normal((n, 11), dtype=np.float32),
                "terminals": np.zeros(n, np.uint8), "timeouts": np.zeros(n, np.uint8),
                "episode_ids": np.repeat(np.arange(6), 100).astype(np.int64), "step_ids": np.tile(np.arange(100), 6).astype(np.int32)}
        in_order = noise_augmenter.canonical(real)
        for k in real:
            np.testing.assert_array_equal(in_order[k], real[k], err_msg=f"{k}: a producer's order is kept")
        arrived = {k: np.concatenate([v[100:200], v[:100], v[200:]]) for k, v in real.items()}  # batch 0 repaired late
        made = [noise_augmenter.generate(noise_augmenter.canonical(rows), 0.5, 0.01, 3) for rows in (real, arrived)]
        for k in made[0]:
            np.testing.assert_array_equal(made[0][k], made[1][k], err_msg=k)
        unordered = noise_augmenter.generate(arrived, 0.5, 0.01, 3)
        self.assertFalse(np.array_equal(unordered["obs"], made[0]["obs"]), "the check can fail: order matters without it")


if __name__ == "__main__":
    unittest.main()
