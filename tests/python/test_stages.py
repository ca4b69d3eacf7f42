"""A Python stage in a pipeline: augmenters/python/noise_augmenter.py started by hipode-launch from
tests/python/pipelines/noise.yaml (exe /usr/bin/python3, its script first), between hipode-produce
and hipode-learn, which mixes its synthetic stream in. DDS domain 138.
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


class PythonStage(unittest.TestCase):
    def test_a_python_generators_stream_is_mixed_in_by_hipode_learn(self):
        logs = os.path.join(LOGS, "Python.PythonStage")
        n = 1
        while os.path.exists(logs if n == 1 else f"{logs}.attempt{n}"):
            n += 1
        logs = logs if n == 1 else f"{logs}.attempt{n}"
        os.makedirs(logs)
        run = os.path.join(logs, "run")
        with open(os.path.join(logs, "launch.out"), "w") as out, open(os.path.join(logs, "launch.err"), "w") as err:
            code = subprocess.call([os.path.join(BIN, "hipode-launch"), os.path.join(SOURCE, "tests/python/pipelines/noise.yaml"),
                                    "--run-dir", run, "--set", "source_dir=" + SOURCE, "--progress", "lines"],
                                   stdout=out, stderr=err, timeout=300)
        launch_log = open(os.path.join(logs, "launch.err")).read()
        self.assertEqual(code, 0, launch_log[-4000:])
        summary = json.load(open(os.path.join(run, "summary.json")))
        noise = stage(summary, "augment/noise")["result"]
        self.assertEqual(noise["real_received"], 3000)
        self.assertEqual(noise["synthetic_published"], 1500)
        self.assertEqual(noise["complete_readers"], 1)
        self.assertEqual(stage(summary, "augment/noise")["command"][1], os.path.join(SOURCE, "augmenters/python/noise_augmenter.py"),
                         "the script comes before the bus options")
        mixed = stage(summary, "learn/noise")["result"]
        self.assertEqual(mixed["real_received"], 3000)
        self.assertEqual(mixed["synthetic_received"], 1500)
        self.assertTrue(mixed["complete"], mixed)
        self.assertEqual(stage(summary, "learn/real")["result"]["synthetic_received"], 0)
        # The launcher followed the Python stage on the bus like any other.
        self.assertEqual(stage(summary, "augment/noise")["last_status"]["state"], "done", launch_log[-2000:])


if __name__ == "__main__":
    unittest.main()
