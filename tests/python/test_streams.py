"""The Python door (common/python/hipode) against the C++ executables, over real DDS processes:
the reader gets every bit of hipode-send-pattern's stream from each vendor, repairs a silent loss,
rejects a batch with a NaN and batches of the wrong size as the C++ reader does; a Python writer's
stream reconciles in hipode-record. DDS domains 130..137, one per test (ctest runs each test as
its own process: `python3 -m unittest test_streams.Streams.<test>`).

Run by ctest (label python) with PYTHONPATH=<build>/python and HIPODE_BIN_DIR set.
"""
import json
import os
import shutil
import subprocess
import time
import unittest
import urllib.request

import numpy as np

import hipode

BIN = os.environ.get("HIPODE_BIN_DIR", "build/bin")
LOGS = os.environ.get("HIPODE_TEST_LOG_DIR", os.path.join(os.path.dirname(BIN), "test-logs"))
OTHER = {"fastdds": "cyclone", "cyclone": "fastdds"}


class Process:
    """A C++ executable with its output in the test's log folder; killed if still running."""

    def __init__(self, log_dir, label, args):
        os.makedirs(log_dir, exist_ok=True)
        self.out_path, self.err_path = os.path.join(log_dir, label + ".out"), os.path.join(log_dir, label + ".err")
        self.p = subprocess.Popen(args, stdout=open(self.out_path, "w"), stderr=open(self.err_path, "w"),
                                  stdin=subprocess.DEVNULL)

    def wait(self, timeout_s):
        return self.p.wait(timeout=timeout_s)

    def text(self):
        return open(self.out_path).read() + open(self.err_path).read()

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


class Streams(unittest.TestCase):
    def setUp(self):
        self.logs = os.path.join(LOGS, "Python." + self._testMethodName)
        n = 1
        while os.path.exists(self.logs if n == 1 else f"{self.logs}.attempt{n}"):
            n += 1
        if n > 1:
            self.logs = f"{self.logs}.attempt{n}"
        os.makedirs(self.logs)
        print("logs:", self.logs)
        self.processes = []

    def tearDown(self):
        for p in self.processes:
            p.kill()

    def run(self, result=None):
        # As tests/support's make_log_dir: HIPODE_TEST_KEEP_LOGS=failed keeps a failed test's logs only.
        result = result or self.defaultTestResult()
        before = len(result.failures) + len(result.errors)
        super().run(result)
        if (os.environ.get("HIPODE_TEST_KEEP_LOGS") == "failed" and hasattr(self, "logs")
                and len(result.failures) + len(result.errors) == before):
            shutil.rmtree(self.logs, ignore_errors=True)
        return result

    def start(self, label, exe, *args):
        p = Process(self.logs, label, [os.path.join(BIN, exe), *args])
        self.processes.append(p)
        return p

    def send_pattern(self, vendor, domain, *more):
        return self.start("send-pattern-" + vendor, "hipode-send-pattern", "--dds", vendor, "--domain", str(domain),
                          "--network", "loopback", "--stream", "pattern", "--name", "pattern/0",
                          "--transitions", "5000", "--batch", "100", "--obs-dim", "11", "--action-dim", "3",
                          "--seed", "42", "--wait-readers", "1", "--expect-readers", "1", "--linger", "60",
                          *more)

    def read_all(self, vendor, domain, stream="pattern", obs_dim=11, action_dim=3, timeout_s=90):
        with hipode.Participant(vendor, domain, network="loopback", name="py-reader") as bus:
            reader = hipode.Reader(bus, stream, name="py/reader", obs_dim=obs_dim, action_dim=action_dim,
                                   expected_writers=1)
            batches = list(reader.batches(timeout_s=timeout_s))
            reader.settle(10)
            report = reader.report()
        return batches, report

    def test_reader_gets_every_bit_of_a_stream_from_each_vendor(self):
        for domain, writer_vendor in ((130, "fastdds"), (131, "cyclone")):
            for reader_vendor in ("fastdds", "cyclone"):
                with self.subTest(writer=writer_vendor, reader=reader_vendor):
                    sender = self.send_pattern(writer_vendor, domain)
                    batches, report = self.read_all(reader_vendor, domain)
                    self.assertEqual(sender.wait(60), 0, sender.text())
                    self.assertTrue(report["complete"], report)
                    got = {k: np.concatenate([getattr(b, k) for b in batches]) for k in
                           ("obs", "actions", "rewards", "next_obs", "terminals", "timeouts")}
                    self.assertEqual(len(got["rewards"]), 5000)
                    # In a writer's order: its batches are taken in seq order, one writer here.
                    want = dict(zip(("obs", "actions", "rewards", "next_obs", "terminals", "timeouts"),
                                    hipode.fill_pattern(42, 0, 5000, 11, 3)))
                    for k in want:
                        self.assertEqual(got[k].tobytes(), want[k].tobytes(), f"{k} differs in some bit")
                    self.assertEqual(set(w for b in batches for w in b.writers), {"pattern/0"})
                    self.assertFalse(any(b.synthetic.any() for b in batches))

    def test_a_silent_loss_is_repaired_for_the_python_reader(self):
        sender = self.send_pattern("fastdds", 132, "--drop-batch", "3", "--drop-batch", "17")
        batches, report = self.read_all("cyclone", 132)
        self.assertEqual(sender.wait(60), 0, sender.text())
        self.assertTrue(report["complete"], report)
        self.assertEqual(sum(len(b) for b in batches), 5000)
        writer = report["writers"][0]
        self.assertGreaterEqual(writer["retransmissions"], 2, report)

    def test_a_batch_with_a_nan_is_rejected_and_named_as_in_cpp(self):
        sender = self.send_pattern("cyclone", 133, "--nan-in-batch", "5")
        batches, report = self.read_all("fastdds", 133, timeout_s=60)
        sender.wait(90)
        # As hipode-verify-stream reports it (tests/bus/stream_process_test.cpp): delivery itself was
        # complete, one batch rejected, its rows never handed out.
        self.assertTrue(report["complete"], report)
        self.assertEqual(report["batches_rejected"], 1, report)
        self.assertEqual(report["batches_accepted"], 49, report)
        self.assertEqual(sum(len(b) for b in batches), 4900, "the rejected batch's rows are not handed out")
        self.assertTrue(any("batch 5 rejected: NaN in 'obs'" in e for e in report["errors"]), report["errors"])
        for b in batches:
            self.assertTrue(np.isfinite(b.obs).all() and np.isfinite(b.rewards).all())

    def test_batches_of_another_size_are_rejected(self):
        sender = self.send_pattern("fastdds", 134)
        batches, report = self.read_all("fastdds", 134, obs_dim=12, timeout_s=60)
        sender.kill()
        self.assertEqual(batches, [])
        self.assertGreater(report["batches_rejected"], 0, report)
        self.assertTrue(any("obs_dim" in e or "dims" in e or "dimension" in e for e in report["errors"]),
                        report["errors"])

    def test_a_python_writers_stream_reconciles_in_hipode_record(self):
        for domain, vendor in ((135, "fastdds"), (136, "cyclone")):
            with self.subTest(writer=vendor):
                out = os.path.join(self.logs, f"recorded-{vendor}.hdf5")
                recorder = self.start("record-" + vendor, "hipode-record", "--dds", OTHER[vendor], "--domain",
                                      str(domain), "--network", "loopback", "--stream", "py", "--out", out,
                                      "--json", "--timeout", "90")
                rng = np.random.default_rng(7)
                n, od, ad = 3000, 11, 3
                obs = rng.standard_normal((n, od)).astype(np.float32)
                with hipode.Participant(vendor, domain, network="loopback", name="py-writer") as bus:
                    writer = hipode.Writer(bus, "py", name="py/writer", obs_dim=od, action_dim=ad, synthetic=True,
                                           generator_id="py-noise/shard0/v1")
                    writer.describe(task="hopper", dataset="py-noise", transition_count=n, episode_count=3,
                                    obs_mean=obs.mean(0), obs_std=obs.std(0))
                    self.assertTrue(writer.wait_for_readers(1, 60))
                    for first in range(0, n, 256):
                        rows = slice(first, min(n, first + 256))
                        m = rows.stop - rows.start
                        writer.publish(obs[rows], rng.uniform(-1, 1, (m, ad)), rng.standard_normal(m),
                                       obs[rows] + 0.01, terminals=np.zeros(m), timeouts=(np.arange(first, rows.stop) % 1000) == 999,
                                       episode_ids=np.arange(first, rows.stop) // 1000,
                                       step_ids=np.arange(first, rows.stop) % 1000)
                    writer.finish()
                    self.assertEqual(writer.wait_for_complete_readers(1, 60), 1)
                    self.assertEqual(writer.batches_published, 12)
                self.assertEqual(recorder.wait(60), 0, recorder.text())
                summary = json.loads(open(recorder.out_path).read().strip().splitlines()[-1])
                self.assertEqual(summary["rows"], n)
                self.assertTrue(summary["ok"])
                self.assertTrue(summary["streams"][0]["complete"], summary)

    def test_a_python_stages_status_and_reports_reach_hipode_dashboard(self):
        for vendor in ("fastdds", "cyclone"):
            with self.subTest(vendor=vendor):
                board = self.start("dashboard-" + vendor, "hipode-dashboard", "--dds", OTHER[vendor], "--domain", "137",
                                   "--network", "loopback", "--port", "0")
                url = None
                for _ in range(600):
                    lines = [l for l in open(board.out_path).read().splitlines() if l.startswith("ready ")]
                    if lines:
                        url = lines[0][6:]
                        break
                    time.sleep(0.05)
                self.assertIsNotNone(url, board.text())
                with hipode.Participant(vendor, 137, network="loopback") as bus:
                    status = hipode.Status(bus, "py/stage", "consumer", reads=["real", "synthetic"])
                    status.metric("step", 10)
                    status.update(hipode.RUNNING, "step 10/100", 10, 0)
                    bus.learner_report("py/stage", "td3bc", 10, 1.5, 2.0, real_seen=100, synthetic_seen=7)
                    with self.assertRaises(hipode.HipodeError) as e:
                        status.update(7, "no such state")
                    self.assertIn("state 7", str(e.exception))
                    seen = None
                    for _ in range(200):
                        state = json.loads(urllib.request.urlopen(url + "api/state", timeout=5).read())
                        components = {c["name"]: c for c in state["components"]}
                        learners = {l["name"]: l for l in state["learners"]}
                        if "py/stage" in components and "py/stage" in learners:
                            seen = (components["py/stage"], learners["py/stage"])
                            break
                        time.sleep(0.05)
                    self.assertIsNotNone(seen, state)
                    component, learner = seen
                    self.assertEqual(component["reads"], ["real", "synthetic"])
                    self.assertEqual(component["metrics"]["step"], 10)
                    self.assertEqual(component["detail"], "step 10/100")
                    self.assertEqual(learner["score"], 1.5)
                    self.assertTrue(learner["augmented"])
                board.kill()


class Errors(unittest.TestCase):
    def test_errors_say_what_and_where(self):
        with self.assertRaises(hipode.HipodeError) as e:
            hipode.Participant("opendds", 0)
        self.assertIn("opendds", str(e.exception))
        with hipode.Participant("cyclone", 137, network="loopback") as bus:
            with self.assertRaises(hipode.HipodeError) as e:
                hipode.Writer(bus, "x", obs_dim=0, action_dim=3)
            self.assertIn("obs_dim", str(e.exception))
            with self.assertRaises(ValueError):
                w = hipode.Writer(bus, "x", obs_dim=4, action_dim=2)
                w.publish(np.zeros((3, 5)), np.zeros((3, 2)), np.zeros(3), np.zeros((3, 4)))


if __name__ == "__main__":
    unittest.main()
