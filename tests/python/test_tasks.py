"""The MuJoCo tasks through the Python door (hipode.Episode, hipode.evaluate): what a PyTorch
learner evaluates in, the same episodes as hipode-learn's (common/tasks, no DDS).
"""
import unittest

import numpy as np

import hipode


class Tasks(unittest.TestCase):
    def test_episodes_are_bit_identical_per_seed_and_end_by_the_tasks_rules(self):
        for task, obs_dim, action_dim in (("hopper", 11, 3), ("halfcheetah", 17, 6), ("walker2d", 17, 6)):
            with self.subTest(task=task):
                env = hipode.Episode(task)
                self.assertEqual((env.obs_dim, env.action_dim, env.max_steps), (obs_dim, action_dim, 1000))
                rng = np.random.default_rng(1)
                actions = rng.uniform(-1, 1, (1000, action_dim)).astype(np.float32)

                def rollout(seed):
                    trace = [env.reset(seed)]
                    for a in actions:
                        obs, reward, terminated, truncated = env.step(a)
                        trace += [obs, np.float64(reward)]
                        if terminated or truncated:
                            return trace, terminated, truncated
                    self.fail("no episode end in max_steps steps")

                first, terminated, truncated = rollout(7)
                again, _, _ = rollout(7)
                other, _, _ = rollout(8)
                self.assertEqual(b"".join(x.tobytes() for x in first), b"".join(x.tobytes() for x in again))
                self.assertNotEqual(first[0].tobytes(), other[0].tobytes(), "another seed, another start")
                if task == "halfcheetah":
                    self.assertTrue(truncated and not terminated, "halfcheetah never terminates")
                with self.assertRaises(hipode.HipodeError) as e:
                    env.step(actions[0])
                self.assertIn("reset it", str(e.exception))
                env.close()

    def test_scores_are_d4rls_and_evaluation_starts_where_hipode_learns_does(self):
        self.assertAlmostEqual(hipode.normalized_score("hopper", -20.272305), 0.0, places=9)
        self.assertAlmostEqual(hipode.normalized_score("hopper", 3234.3), 100.0, places=9)
        self.assertAlmostEqual(hipode.normalized_score("walker2d", 4592.3), 100.0, places=9)
        seeds = [hipode.evaluation_seed(0, i) for i in range(10)]
        self.assertEqual(len(set(seeds)), 10)
        self.assertEqual(seeds, [hipode.evaluation_seed(0, i) for i in range(10)])
        self.assertNotEqual(seeds[0], hipode.evaluation_seed(1, 0))
        mean, std, score = hipode.evaluate(lambda obs: np.zeros(3, np.float32), "hopper", 3, run_seed=0)
        self.assertEqual((mean, std, score), hipode.evaluate(lambda obs: np.zeros(3, np.float32), "hopper", 3, 0))
        self.assertAlmostEqual(score, hipode.normalized_score("hopper", mean), places=12)
        with self.assertRaises(hipode.HipodeError) as e:
            hipode.Episode("ant")
        self.assertIn("ant", str(e.exception))


if __name__ == "__main__":
    unittest.main()
