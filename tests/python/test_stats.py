"""The statistics of the Python door (hipode.welch_t_test, common/stats through the C ABI) and
tests/python/cross_check.py's verdict, on run folders made here (no DDS: the full check runs the
learners for half an hour, by hand; its figures are in docs/results.md)."""
import os
import subprocess
import sys
import tempfile
import unittest

import hipode

BIN = os.environ.get("HIPODE_BIN_DIR", "build/bin")
CROSS_CHECK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cross_check.py")


def write_run(root, scores):
    """A torch-cross-check run folder: scores[kind][seed] = the normalized scores at steps 2000, 4000, ..."""
    for kind, per_seed in scores.items():
        for seed, curve in enumerate(per_seed):
            folder = os.path.join(root, "learn", f"{kind}-s{seed}")
            os.makedirs(folder)
            with open(os.path.join(folder, "evaluations.csv"), "w") as f:
                f.write("step,return_mean,return_std,normalized,best_normalized,real_seen,synthetic_seen\n")
                for i, score in enumerate(curve):
                    f.write(f"{2000 * (i + 1)},0,0,{score},{score},80000,0\n")


def cross_check(run):
    return subprocess.run([sys.executable, CROSS_CHECK, "--from", run, "--bin-dir", BIN], capture_output=True,
                          text=True, timeout=60)


class Stats(unittest.TestCase):
    def test_welch_t_test_is_common_stats_and_checks_its_input(self):
        # {1,2,3} vs {4,5,6}: t = -3 / sqrt(2/3), dof 4; 95% interval -3 -+ t(0.975, 4) sqrt(2/3).
        test = hipode.welch_t_test([1, 2, 3], [4, 5, 6])
        self.assertAlmostEqual(test.mean_difference, -3.0, places=12)
        self.assertAlmostEqual(test.dof, 4.0, places=12)
        self.assertAlmostEqual(test.ci_low, -3 - 2.7764451051977987 * (2 / 3) ** 0.5, places=8)
        self.assertAlmostEqual(test.ci_high, -3 + 2.7764451051977987 * (2 / 3) ** 0.5, places=8)
        self.assertAlmostEqual(test.p_value, 0.0213116411287566, places=10)
        with self.assertRaisesRegex(hipode.HipodeError, "a has 1 values, needs at least 2"):
            hipode.welch_t_test([1], [1, 2])
        with self.assertRaisesRegex(hipode.HipodeError, "confidence"):
            hipode.welch_t_test([1, 2], [2, 1], confidence=1.5)


class CrossCheck(unittest.TestCase):
    def test_the_verdict_follows_the_welch_interval_of_the_last_evaluations(self):
        with tempfile.TemporaryDirectory() as root:
            cpp = [[20, 27, 29, 30, 31], [18, 25, 30, 28, 29], [22, 26, 27, 31, 30]]
            same = os.path.join(root, "same")
            write_run(same, {"cpp": cpp, "torch": [[19, 28, 28, 31, 29], [21, 24, 31, 30, 30], [17, 27, 29, 27, 32]]})
            result = cross_check(same)
            self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
            self.assertIn("AGREE", result.stdout)
            # Means of the last 3: cpp 30, 29, 29.33 (29.44 +- 0.51); torch 29.33, 30.33, 29.33 (29.67 +- 0.58).
            self.assertIn("| mean_last_3 | 29.4 +- 0.5 | 29.7 +- 0.6 |", result.stdout)
            # A learner 10 points better at every seed, with the same spread: the interval excludes 0.
            apart = os.path.join(root, "apart")
            write_run(apart, {"cpp": cpp, "torch": [[score + 10 for score in curve] for curve in cpp]})
            result = cross_check(apart)
            self.assertEqual(result.returncode, 1, result.stdout + result.stderr)
            self.assertIn("DISAGREE", result.stdout)

    def test_a_missing_or_broken_learner_run_is_named(self):
        with tempfile.TemporaryDirectory() as root:
            write_run(root, {"cpp": [[1, 2], [1, 2], [1, 2]], "torch": [[1, 2], [1, 2]]})
            result = cross_check(root)
            self.assertEqual(result.returncode, 2)
            self.assertIn(os.path.join(root, "learn", "torch-s2", "evaluations.csv") + ": no evaluations", result.stderr)
            write_run(os.path.join(root, "more"), {"cpp": [[1, 2], [1, 2], [1, 2]], "torch": [[1, 2], [1, 2], [1, 2, 3]]})
            result = cross_check(os.path.join(root, "more"))
            self.assertEqual(result.returncode, 2)
            self.assertIn("evaluated at different steps", result.stderr)
            with open(os.path.join(root, "more", "learn", "cpp-s0", "evaluations.csv"), "w") as f:
                f.write("step,score\n2000,1\n")
            result = cross_check(os.path.join(root, "more"))
            self.assertEqual(result.returncode, 2)
            self.assertIn("cpp-s0/evaluations.csv: not an evaluations.csv with step and normalized columns", result.stderr)
            # No hipode package where --bin-dir points (and none on the path): said before anything runs.
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
            result = subprocess.run([sys.executable, CROSS_CHECK, "--from", root, "--bin-dir",
                                     os.path.join(root, "no-build", "bin")], capture_output=True, text=True,
                                    timeout=60, env=env)
            self.assertEqual(result.returncode, 2, result.stderr)
            self.assertIn("No module named 'hipode'", result.stderr)
            self.assertNotIn("Traceback", result.stderr)


if __name__ == "__main__":
    unittest.main()
