"""The benchmarks' tuned PyTorch peer (tests/bench/torch_tuned_steps.py) is CORL's math: its --check
trains both side by side from the same start on the same batches and draws, and fails on a change of
math. hipode-bench-train states its speed-up against the faster peer, so a tuned peer that did less
work would flatter PyTorch and hide a regression of ours."""
import os
import subprocess
import sys
import unittest

TUNED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "bench", "torch_tuned_steps.py")


def check(*extra):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, TUNED, "--check", *extra], capture_output=True, text=True, timeout=240,
                          env=env)


class BenchPeer(unittest.TestCase):
    def test_the_tuned_steps_are_corls_math(self):
        result = check()
        self.assertEqual(result.returncode, 0, result.stdout + result.stderr)
        for algo in ("td3_bc", "iql", "cql", "cvae"):
            self.assertRegex(result.stdout, rf"{algo} +after 30 steps: .*: same math")
        # A change of math (alpha 2.6 where CORL has 2.5) is caught.
        result = check("--algo", "td3_bc", "--perturb-alpha", "2.6")
        self.assertEqual(result.returncode, 1, result.stdout + result.stderr)
        self.assertIn("DIFFERENT", result.stdout)


if __name__ == "__main__":
    unittest.main()
