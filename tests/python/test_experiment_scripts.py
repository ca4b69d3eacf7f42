"""deploy/experiments' Python scripts on run folders made here (and recheck-report.py on the
committed results too)."""
import json
import os
import random
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SCRIPTS = os.path.join(ROOT, "deploy", "experiments")
BIN = os.environ.get("HIPODE_BIN_DIR", os.path.join(ROOT, "build", "bin"))


def write_run(root, dataset, condition, seed, q_by_step, finished=True):
    """A TD3+BC run folder of experiment `x` whose train lines have q1_mean q_by_step[step], and
    if finished its record under root/results."""
    folder = os.path.join(root, "x", "runs", dataset, "td3bc", condition, f"s{seed}")
    os.makedirs(folder)
    with open(os.path.join(folder, "metrics.jsonl"), "w") as f:
        for step, q in q_by_step.items():
            f.write(json.dumps({"kind": "train", "step": step, "q1_mean": q, "critic_loss": 1.0}) + "\n")
        f.write(json.dumps({"kind": "eval", "step": 300, "score": 50.0}) + "\n")
    # A stopped or running learner has a policy.ckpt too; the runner's record says it finished.
    open(os.path.join(folder, "policy.ckpt"), "w").close()
    if finished:
        record = os.path.join(root, "results", "x", dataset, "td3bc", condition)
        os.makedirs(record, exist_ok=True)
        open(os.path.join(record, f"s{seed}.json"), "w").close()


class CriticValues(unittest.TestCase):
    def test_the_batch_q_of_the_last_steps_is_paired_by_seed(self):
        with tempfile.TemporaryDirectory() as work:
            # Steps 100 and 200 are before --after 200; the means are over 300 and 400 alone.
            write_run(work, "hopper-random", "real", 0, {100: 1000.0, 300: 10.0, 400: 20.0})    # 15
            write_run(work, "hopper-random", "real", 1, {300: 30.0, 400: 30.0})                 # 30
            write_run(work, "hopper-random", "hipode", 0, {200: -1000.0, 300: 16.0, 400: 18.0})  # 17: +2
            write_run(work, "hopper-random", "hipode", 1, {300: 27.0, 400: 29.0})               # 28: -2
            write_run(work, "hopper-random", "hipode", 2, {300: 99.0}, finished=False)           # still running
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "critic-values.py"), "--work", work,
                                  "--experiment", "x", "--results", os.path.join(work, "results"), "--after", "200"],
                                 capture_output=True, text=True, timeout=60)
            self.assertEqual(out.returncode, 0, out.stderr)
            lines = out.stdout.splitlines()
            self.assertEqual(lines[2], "| hopper-random | real | batch Q | 22.5 (2 seeds) |  |  |")
            self.assertEqual(lines[3], "| hopper-random | hipode | batch Q | 22.5 (2 seeds) | +0.0 | s0 +2.0, s1 -2.0 |")
            self.assertEqual(len(lines), 4)

    def test_the_probed_critics_are_paired_by_seed_on_the_real_rows(self):
        with tempfile.TemporaryDirectory() as work:
            for condition, seed in (("real", 0), ("real", 1), ("hipode", 0), ("hipode", 1)):
                write_run(work, "hopper-random", condition, seed, {300: 1.0})
            # A stand-in for hipode-critic-probe: the critic values the real rows 10 x seed, plus 1 with
            # HIPODE (2 more with the policy's actions), and HIPODE's synthetic rows 100.
            probe = os.path.join(work, "probe")
            with open(probe, "w") as f:
                f.write(f"#!{sys.executable}\n"
                        "import json, pathlib, sys\n"
                        "run = pathlib.Path(sys.argv[sys.argv.index('--run') + 1])\n"
                        "hipode = run.parent.name == 'hipode'\n"
                        "q = 10 * int(run.name[1:]) + hipode\n"
                        "files = [{'q_data_action': q, 'q_policy_action': q + 2}]\n"
                        "files += [{'q_data_action': 100, 'q_policy_action': 0}] if hipode else []\n"
                        "truth = {'true_return': 50 + q, 'error': -50, 'smoothed_error': q} if '--true-states' in sys.argv else None\n"
                        "print(json.dumps({'step': 300, 'steps': 300, 'files': files, **({'truth': truth} if truth else {})}))\n")
            os.chmod(probe, 0o755)
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "critic-values.py"), "--work", work,
                                  "--experiment", "x", "--results", os.path.join(work, "results"),
                                  "--probe", "--probe-bin", probe, "--true-states", "3",
                                  "--records", os.path.join(work, "records")],
                                 capture_output=True,
                                 text=True, timeout=60)
            self.assertEqual(out.returncode, 0, out.stderr)
            lines = out.stdout.splitlines()
            self.assertIn("| hopper-random | real | Q1(s, a), real rows | 5.0 (2 seeds) |  |  |", lines)
            self.assertIn("| hopper-random | hipode | Q1(s, a), real rows | 6.0 (2 seeds) | +1.0 | s0 +1.0, s1 +1.0 |",
                          lines)
            self.assertIn("| hopper-random | hipode | Q1(s, pi(s)), real rows | 8.0 (2 seeds) | +1.0 | "
                          "s0 +1.0, s1 +1.0 |", lines)
            self.assertIn("| hopper-random | hipode | Q1(s, a), its synthetic rows | 100.0 (2 seeds) |  |  |", lines)
            self.assertIn("| hopper-random | hipode | true return of pi from real states | 56.0 (2 seeds) | +1.0 | "
                          "s0 +1.0, s1 +1.0 |", lines)
            self.assertIn("| hopper-random | hipode | Q1(s, pi(s)) - true return | -50.0 (2 seeds) | +0.0 | "
                          "s0 +0.0, s1 +0.0 |", lines)
            self.assertIn("| hopper-random | hipode | Q1(s, pi(s)) - true return with the target noise | 6.0 (2 seeds) | "
                          "+1.0 | s0 +1.0, s1 +1.0 |", lines)
            # Each probe's JSON, named, for hipode-experiment report.
            with open(os.path.join(work, "records", "hopper-random-td3bc-hipode-s1.json")) as f:
                record = json.load(f)
            self.assertEqual((record["dataset"], record["condition"], record["seed"]), ("hopper-random", "hipode", 1))
            self.assertEqual(record["files"][0]["q_data_action"], 11)
            self.assertEqual(len(os.listdir(os.path.join(work, "records"))), 4)

    def test_a_probe_newer_than_its_policy_is_reused_and_a_remade_run_probed_again(self):
        with tempfile.TemporaryDirectory() as work:
            for condition in ("real", "hipode"):
                write_run(work, "hopper-random", condition, 0, {300: 1.0})
            # A stand-in for hipode-critic-probe that logs each run it probes and values real 1, HIPODE 2.
            probe, log = os.path.join(work, "probe"), os.path.join(work, "probed")
            with open(probe, "w") as f:
                f.write(f"#!{sys.executable}\n"
                        "import json, pathlib, sys\n"
                        "run = pathlib.Path(sys.argv[sys.argv.index('--run') + 1])\n"
                        f"open({log!r}, 'a').write(run.parent.name + '\\n')\n"
                        "q = 2 if run.parent.name == 'hipode' else 1\n"
                        "steps = int(run.parent.parent.parent.name == 'stopped') + 300\n"
                        "print(json.dumps({'command': sys.argv, 'step': 300, 'steps': steps,\n"
                        "                  'files': [{'q_data_action': q, 'q_policy_action': q}]}))\n")
            os.chmod(probe, 0o755)

            def values(*extra):
                out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "critic-values.py"), "--work", work,
                                      "--experiment", "x", "--results", os.path.join(work, "results"),
                                      "--probe", "--probe-bin", probe,
                                      "--records", os.path.join(work, "records"), *extra],
                                     capture_output=True, text=True, timeout=60)
                self.assertEqual(out.returncode, 0, out.stderr)
                if not os.path.exists(log):
                    return out.stdout, []
                with open(log) as f:
                    probed = f.read().split()
                os.remove(log)
                return out.stdout, probed

            first, probed = values()
            self.assertEqual(probed, ["real", "hipode"])
            self.assertIn("| hopper-random | hipode | Q1(s, a), real rows | 2.0 (1 seeds) | +1.0 | s0 +1.0 |", first)
            again, probed = values()
            self.assertEqual((again, probed), (first, []))
            # Other arguments, a remade run and --again each probe anew.
            _, probed = values("--max-rows", "7")
            self.assertEqual(probed, ["real", "hipode"])
            policy = os.path.join(work, "x", "runs", "hopper-random", "td3bc", "hipode", "s0", "policy.ckpt")
            later = os.stat(os.path.join(work, "records", "hopper-random-td3bc-hipode-s0.json")).st_mtime + 10
            os.utime(policy, (later, later))
            _, probed = values("--max-rows", "7")
            self.assertEqual(probed, ["hipode"])
            _, probed = values("--max-rows", "7", "--again")
            self.assertEqual(probed, ["real", "hipode"])
            # A run with a record whose checkpoint is not at its last step was started again: said, not used.
            write_run(work, "stopped", "real", 0, {300: 1.0})
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "critic-values.py"), "--work", work,
                                  "--experiment", "x", "--results", os.path.join(work, "results"),
                                  "--probe", "--probe-bin", probe, "--records", os.path.join(work, "records")],
                                 capture_output=True, text=True, timeout=60)
            self.assertEqual(out.returncode, 1)
            self.assertIn("stopped/td3bc/real/s0: its checkpoint is at step 300 of 301", out.stderr)
            self.assertFalse(os.path.exists(os.path.join(work, "records", "stopped-td3bc-real-s0.json")))

    def test_a_missing_experiment_is_named(self):
        with tempfile.TemporaryDirectory() as work:
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "critic-values.py"), "--work", work,
                                  "--experiment", "none"], capture_output=True, text=True, timeout=60)
            self.assertEqual(out.returncode, 1)
            self.assertIn(os.path.join(work, "none", "runs") + ": no such folder", out.stderr)


class EpisodeLengths(unittest.TestCase):
    def test_evaluations_lasting_the_time_limit_are_counted_overall_and_in_the_last_ones(self):
        with tempfile.TemporaryDirectory() as work:
            # (length_mean, normalized) of each evaluation, in step order.
            runs = {("real", 0): [(1000, 31), (300, 8), (1000, 31.5)],
                    ("real", 1): [(120, 6), (999.5, 30), (1000, 32)],
                    ("hipode", 0): [(1000, 31), (1000, 31), (200, 7)]}
            for (condition, seed), evaluations in runs.items():
                write_run(work, "hopper-random", condition, seed, {300: 1.0})
                metrics = os.path.join(work, "x", "runs", "hopper-random", "td3bc", condition, f"s{seed}",
                                       "metrics.jsonl")
                with open(metrics, "w") as f:
                    for step, (length, score) in enumerate(evaluations, 1):
                        f.write(json.dumps({"kind": "eval", "step": step * 100, "length_mean": length,
                                            "normalized": score}) + "\n")
                        f.write(json.dumps({"kind": "train", "step": step * 100, "q1_mean": 1.0}) + "\n")
            write_run(work, "hopper-random", "hipode", 1, {300: 1.0}, finished=False)  # no record: left out
            out = subprocess.run([sys.executable, os.path.join(SCRIPTS, "episode-lengths.py"), "--work", work,
                                  "--experiment", "x", "--results", os.path.join(work, "results"), "--last", "2"],
                                 capture_output=True, text=True, timeout=60)
            self.assertEqual(out.returncode, 0, out.stderr)
            lines = out.stdout.splitlines()
            self.assertEqual(lines[2], "| hopper-random | td3bc | real | 2 | 3 of 6 | 2 of 4 | 31.0 to 32.0 | "
                                       "6.0 to 30.0 | 120.0 to 999.5 |")
            self.assertEqual(lines[3], "| hopper-random | td3bc | hipode | 1 | 2 of 3 | 1 of 2 | 31.0 to 31.0 | "
                                       "7.0 to 7.0 | 200.0 to 200.0 |")
            self.assertEqual(len(lines), 4)


class Acceptance(unittest.TestCase):
    def test_the_states_a_file_kept_are_split_by_whether_their_transition_falls(self):
        import h5py
        import numpy as np
        with tempfile.TemporaryDirectory() as work:
            real = os.path.join(work, "real.hdf5")
            states = np.arange(18, dtype=np.float32).reshape(6, 3)
            with h5py.File(real, "w") as f:
                f["observations"] = states
                f["terminals"] = np.array([1, 1, 0, 0, 0, 0], dtype=np.float32)
            synthetic = os.path.join(work, "synthetic.hdf5")
            with h5py.File(synthetic, "w") as f:
                # States 0 (a fall), 2, 3 and 4 kept, 3 twice; one row from no dataset state.
                f["observations"] = np.concatenate([states[[0, 2, 3, 3, 4]], [[0.5, 0.5, 0.5]]]).astype(np.float32)
            wrong = os.path.join(work, "wrong.hdf5")
            with h5py.File(wrong, "w") as f:
                f["observations"] = np.zeros((2, 4), dtype=np.float32)
            script = os.path.join(SCRIPTS, "acceptance.py")
            out = subprocess.run([sys.executable, script, "--real", real, synthetic], capture_output=True, text=True,
                                 timeout=60)
            self.assertEqual(out.returncode, 0, out.stderr)
            lines = out.stdout.splitlines()
            self.assertEqual(lines[0], f"{real}: 6 states, 2 of whose transitions end the episode (33.33%)")
            self.assertEqual(lines[3], f"| {synthetic} | 6 | 1 | 0.667 | 0.500 | 0.750 |")
            out = subprocess.run([sys.executable, script, "--real", real, wrong], capture_output=True, text=True,
                                 timeout=60)
            self.assertEqual(out.returncode, 1)
            self.assertIn(f"{wrong}: observations of shape (2, 4), the dataset's have 3 dimensions", out.stderr)
            out = subprocess.run([sys.executable, script, "--real", os.path.join(work, "none.hdf5"), synthetic],
                                 capture_output=True, text=True, timeout=60)
            self.assertEqual(out.returncode, 1)
            self.assertIn("none.hdf5: not a readable HDF5 file", out.stderr)




class PairedPower(unittest.TestCase):
    def write_records(self, root, condition, scores):
        folder = os.path.join(root, "x", "hopper-medium", "td3bc", condition)
        os.makedirs(folder)
        for seed, score in enumerate(scores):
            with open(os.path.join(folder, f"s{seed}.json"), "w") as f:
                json.dump({"seed": seed, "summary": {"last_k_mean": score}}, f)

    def run_script(self, results, *extra):
        return subprocess.run([sys.executable, os.path.join(SCRIPTS, "paired-power.py"), "--results", results,
                               "--experiment", "x", "--dataset", "hopper-medium", "--trials", "1000", *extra],
                              capture_output=True, text=True)

    def test_the_spread_of_the_paired_differences_sets_the_power(self):
        with tempfile.TemporaryDirectory() as results:
            self.write_records(results, "real", [10, 20, 30, 40, 50])
            self.write_records(results, "a", [11, 22, 33, 44, 55])  # +1..+5: mean +3, sd 1.58
            self.write_records(results, "b", [10, 20, 30, 40, 60])  # 0, 0, 0, 0, +10: mean +2, sd 4.47
            out = self.run_script(results)
            self.assertEqual(out.returncode, 0, out.stderr)
            self.assertIn("| a | 5 | +3.0 | 1.6 |", out.stdout)
            self.assertIn("| b | 5 | +2.0 | 4.5 |", out.stdout)
            self.assertIn("median sd 3.03 over 2 conditions", out.stdout)
            power = {int(line.split()[0]): float(line.split(": ")[1]) for line in out.stdout.splitlines()
                     if line.startswith("  ") and " seeds find a gain of 3: " in line}
            self.assertEqual(sorted(power), [5, 10, 20, 30, 40])
            # A gain of 3 at an sd of 3.03: about 0.40 at 5 seeds (t-test, normal differences), near 1 at 40.
            self.assertGreater(power[5], 0.3)
            self.assertLess(power[5], 0.5)
            self.assertGreater(power[40], 0.99)
            self.assertEqual(out.stdout, self.run_script(results).stdout, "the same records, the same figures")

    def test_missing_records_are_named(self):
        with tempfile.TemporaryDirectory() as results:
            out = self.run_script(results)
            self.assertEqual(out.returncode, 2)
            self.assertIn("no records in", out.stderr)


class RecheckReport(unittest.TestCase):
    """recheck-report.py recomputes hipode-experiment report's figures: both must agree on every
    report, and it must name a figure or record that was changed."""
    DESCRIPTION = """name: x
datasets: [hopper-random, walker2d-medium-replay, halfcheetah-random]
conditions:
  real: {}
  hipode: {augment: []}
  nov: {augment: [--selection, random]}
  repeat: {augment: [--method, repeat]}
learners:
  td3bc: {algo: td3bc}
  iql: {algo: iql, datasets: [walker2d-medium-replay]}
seeds: [0, 1, 2, 3, 4]
budget: {learn_steps: 1000, eval_every: 100, augment_steps: 100}
more_seeds:
  seeds: [5, 6, 7, 8, 9]
  augment_seeds: [1]
  conditions: [real, hipode, nov]
  cells:
    - {learner: td3bc, dataset: hopper-random}
    - {learner: iql, dataset: walker2d-medium-replay}
goal: {treatment: hipode, control: real, mean_gain: 3, ci_above_zero: 0.5, no_significant_loss: true, above: [nov]}
"""

    def write_record(self, results, dataset, learner, condition, seed, scores):
        folder = os.path.join(results, dataset, learner, condition)
        os.makedirs(folder, exist_ok=True)
        evaluations = [{"step": 100 * (k + 1), "score": v} for k, v in enumerate(scores)]
        summary = {"last": scores[-1], "last_k_mean": sum(scores[-5:]) / 5, "best": max(scores), "k": 5}
        with open(os.path.join(folder, f"s{seed}.json"), "w") as f:
            json.dump({"experiment": "x", "kind": "learn", "dataset": dataset, "learner": learner,
                       "condition": condition, "seed": seed, "commit": "abc", "train_seconds": 1.0,
                       "eval_seconds": 1.0, "evaluations": evaluations, "summary": summary}, f)

    def make_experiment(self, root):
        """Cells of every kind the report has: whole ones with more seeds, an interim one (3 of 5
        pairs), an untested one (1 pair), a condition on fewer datasets, and paired differences that
        are all equal (a zero sd: p = 0)."""
        description = os.path.join(root, "x.yaml")
        with open(description, "w") as f:
            f.write(self.DESCRIPTION + f"results_dir: {root}/results\nwork_dir: {root}/work\n")
        results = os.path.join(root, "results", "x")
        rng = random.Random(0)
        curve = lambda level: [level + rng.gauss(0, 3) for _ in range(10)]
        for seed in range(10):
            for condition, level in (("real", 20), ("hipode", 23), ("nov", 21)):
                self.write_record(results, "hopper-random", "td3bc", condition, seed, curve(level))
            whole = [float(rng.randrange(40, 60)) for _ in range(10)]
            self.write_record(results, "walker2d-medium-replay", "iql", "real", seed, whole)
            self.write_record(results, "walker2d-medium-replay", "iql", "hipode", seed, [v + 2 for v in whole])
            self.write_record(results, "walker2d-medium-replay", "iql", "nov", seed, curve(50))
        for seed in range(5):
            self.write_record(results, "hopper-random", "td3bc", "repeat", seed, curve(20))
            for condition, level in (("real", 60), ("hipode", 55)):
                self.write_record(results, "walker2d-medium-replay", "td3bc", condition, seed, curve(level))
                self.write_record(results, "halfcheetah-random", "td3bc", condition, seed, curve(level / 5))
        for seed in range(3):
            self.write_record(results, "walker2d-medium-replay", "td3bc", "nov", seed, curve(62))
        self.write_record(results, "walker2d-medium-replay", "td3bc", "repeat", 0, curve(60))
        return description, results

    def report(self, description, out=None, cwd=None):
        command = [os.path.join(BIN, "hipode-experiment"), "report", description] + (["--out", out] if out else [])
        made = subprocess.run(command, capture_output=True, text=True, cwd=cwd, timeout=120)
        self.assertEqual(made.returncode, 0, made.stderr)

    def recheck(self, description, *extra, cwd=None):
        return subprocess.run([sys.executable, os.path.join(SCRIPTS, "recheck-report.py"), description, *extra],
                              capture_output=True, text=True, cwd=cwd, timeout=120)

    def test_a_report_agrees_with_its_records_in_every_kind_of_cell(self):
        with tempfile.TemporaryDirectory() as root:
            description, results = self.make_experiment(root)
            self.report(description)
            out = self.recheck(description)
            self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
            checked = int(out.stdout.split(": ")[-1].split(" figures")[0])
            self.assertGreater(checked, 500, out.stdout)
            with open(os.path.join(results, "report.md")) as f:
                report = f.read()
            # The cells the test means to have are in the report it agreed with.
            self.assertIn("| iql | hipode - real | walker2d-medium-replay | 10 | +2.0 | [+2.0, +2.0] | [+2.0, +2.0] | "
                          "<0.001 | <0.001 | **gain** |", report)
            self.assertIn("| td3bc | nov - real | walker2d-medium-replay | 3 |", report)
            self.assertIn("| td3bc | repeat - real | walker2d-medium-replay | 1 | ", report)
            self.assertIn("Left out, with runs on fewer datasets than the others so far: td3bc: nov, td3bc: repeat",
                          report)

    def test_a_changed_figure_or_record_is_named(self):
        with tempfile.TemporaryDirectory() as root:
            description, results = self.make_experiment(root)
            self.report(description)
            report = os.path.join(results, "report.md")
            with open(report) as f:
                text = f.read()
            # The row of the first 5 seeds, then the one of the more seeds' 10.
            first, more = [line for line in text.splitlines() if line.startswith("| td3bc | hipode - real | hopper-random |")]
            cells = first.split(" | ")
            cells[5] = "[+0.1, +9.9]"  # the bootstrap CI
            more_cells = more.split(" | ")
            more_cells[7] = "0.040"  # the p
            changed = os.path.join(root, "changed.md")
            with open(changed, "w") as f:
                f.write(text.replace(first, " | ".join(cells)).replace(more, " | ".join(more_cells)))
            out = self.recheck(description, "--report", changed)
            self.assertEqual(out.returncode, 1, out.stdout)
            self.assertIn("Paired differences, td3bc hipode - real hopper-random: CI: printed +0.1 as the 0.025 "
                          "percentile of the bootstrap", out.stdout)
            self.assertIn("Paired differences, td3bc hipode - real hopper-random: CI: printed +9.9 as the 0.975 "
                          "percentile", out.stdout)
            self.assertIn("More seeds, paired differences, td3bc hipode - real hopper-random: p: printed 0.040, "
                          "recomputed", out.stdout)
            self.assertIn("3 disagree", out.stdout)

            # A record changed after the report: its evaluations and summary moved together.
            record = os.path.join(results, "halfcheetah-random", "td3bc", "hipode", "s3.json")
            with open(record) as f:
                r = json.load(f)
            for e in r["evaluations"]:
                e["score"] += 1.0
            for k in ("last", "last_k_mean", "best"):
                r["summary"][k] += 1.0
            with open(record, "w") as f:
                json.dump(r, f)
            out = self.recheck(description)
            self.assertEqual(out.returncode, 1, out.stdout)
            self.assertIn("Scores, halfcheetah-random, td3bc, hipode, seed 3: printed", out.stdout)
            self.assertIn("Paired differences, td3bc hipode - real halfcheetah-random: gain: printed", out.stdout)
            # And a summary that its own evaluations do not give.
            r["summary"]["best"] += 5.0
            with open(record, "w") as f:
                json.dump(r, f)
            out = self.recheck(description)
            self.assertIn(f"{record}: summary.best is", out.stdout)

    def test_an_unreadable_record_is_named(self):
        with tempfile.TemporaryDirectory() as root:
            description, results = self.make_experiment(root)
            self.report(description)
            record = os.path.join(results, "hopper-random", "td3bc", "nov", "s7.json")
            with open(record, "w") as f:
                f.write('{"seed": 7, "evaluations": [')
            out = self.recheck(description)
            self.assertEqual(out.returncode, 2, out.stdout)
            self.assertIn(f"{record}: not a learner record", out.stderr)

    def test_the_committed_reports_agree_with_their_records(self):
        for name in ("evidence", "diagnosis-hopper-medium"):
            description = os.path.join("deploy", "experiments", f"{name}.yaml")
            with tempfile.TemporaryDirectory() as out_dir, self.subTest(experiment=name):
                self.report(description, out=out_dir, cwd=ROOT)
                out = self.recheck(description, "--report", os.path.join(out_dir, "report.md"), cwd=ROOT)
                self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
                self.assertIn("all agree", out.stdout)


if __name__ == "__main__":
    unittest.main()
