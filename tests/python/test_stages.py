"""A Python stage in a pipeline: augmenters/python/noise_augmenter.py started by hipode-launch from
tests/python/pipelines/noise.yaml (exe /usr/bin/python3, its script first), between hipode-produce
and hipode-learn, which mixes its synthetic stream in, and the PyTorch TD3+BC learner stage. DDS
domains 138 and 139.
"""
import json
import os
import subprocess
import unittest

BIN = os.environ.get("HIPODE_BIN_DIR", "build/bin")
LOGS = os.environ.get("HIPODE_TEST_LOG_DIR", os.path.join(os.path.dirname(BIN), "test-logs"))
SOURCE = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def stage(summary, name):
    return next(s for s in summary["stages"] if s["name"] == name)


def launch(test, label, domain):
    """hipode-launch on noise.yaml on `domain` into a fresh folder; (exit code, summary, its stderr).
    Tests run side by side: each has its own domain."""
    logs = os.path.join(LOGS, f"Python.{test}")
    n = 1
    while os.path.exists(logs if n == 1 else f"{logs}.attempt{n}"):
        n += 1
    logs = logs if n == 1 else f"{logs}.attempt{n}"
    os.makedirs(logs)
    run = os.path.join(logs, label)
    with open(os.path.join(logs, "launch.out"), "w") as out, open(os.path.join(logs, "launch.err"), "w") as err:
        code = subprocess.call([os.path.join(BIN, "hipode-launch"), os.path.join(SOURCE, "tests/python/pipelines/noise.yaml"),
                                "--run-dir", run, "--set", "source_dir=" + SOURCE, "--set", f"domain={domain}",
                                "--progress", "lines"],
                               stdout=out, stderr=err, timeout=300)
    launch_log = open(os.path.join(logs, "launch.err")).read()
    summary = json.load(open(os.path.join(run, "summary.json"))) if os.path.exists(os.path.join(run, "summary.json")) else {}
    return code, summary, launch_log


try:
    import torch  # noqa: F401  (Debian's python3-torch: the PyTorch learner stage)
    HAVE_TORCH = True
except ImportError:
    HAVE_TORCH = False


class PythonStage(unittest.TestCase):
    @unittest.skipUnless(HAVE_TORCH, "python3-torch is not installed")
    def test_a_python_generators_stream_is_mixed_in_by_hipode_learn(self):
        code, summary, launch_log = launch("PythonStage", "run", 138)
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
        runs = [launch("PythonStageTwice", label, 139) for label in ("first", "second")]
        for code, _, log in runs:
            self.assertEqual(code, 0, log[-3000:])
        first, second = (stage(s, "learn/torch")["result"]["evaluations"] for _, s, _ in runs)
        self.assertEqual(first, second)


if __name__ == "__main__":
    unittest.main()
