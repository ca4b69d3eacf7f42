"""hipode's streams from Python: read and publish accounted transition streams on Fast DDS or
Cyclone DDS, beside the C++ stages and with the same contract (idl/hipode.idl) and accounting
(common/bus/stream.hpp): every batch proven by seq and digest, rejected if it fails the reader's
checks, repaired when lost, and a report of what came.

    import hipode
    bus = hipode.Participant("cyclone", domain=7)
    with hipode.Reader(bus, "synthetic", name="py/learner") as reader:
        for batch in reader.batches():          # numpy arrays, until the stream is done
            replay.add(batch.obs, batch.actions, batch.rewards, batch.next_obs, batch.terminals)
        print(reader.report()["complete"])

Needs python3 and python3-numpy (Debian); the C side is libhipode_capi.so, built with the rest.
"""
import ctypes
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from . import _capi

__all__ = ["HipodeError", "Participant", "Reader", "Writer", "Batch", "Status", "fill_pattern", "Episode",
           "normalized_score", "evaluation_seed", "evaluate", "WelchTest", "welch_t_test",
           "add_bus_arguments", "participant_from", "STARTING", "RUNNING", "DONE", "FAILED"]

STARTING, RUNNING, DONE, FAILED = 0, 1, 2, 3


class HipodeError(RuntimeError):
    """What the C++ side refused or failed at, with its reason."""


def _b(s):
    return (s or "").encode()


def _check(result, what):
    if result is None or (isinstance(result, int) and result < 0):
        raise HipodeError(_capi.last_error().decode() or what)
    return result


def _ptr(array, ctype):
    return array.ctypes.data_as(ctypes.POINTER(ctype)) if array is not None else None


@dataclass
class Batch:
    """Transitions as numpy arrays, row i of each one transition."""
    obs: np.ndarray          # (n, obs_dim) float32
    actions: np.ndarray      # (n, action_dim) float32
    rewards: np.ndarray      # (n,) float32
    next_obs: np.ndarray     # (n, obs_dim) float32
    terminals: np.ndarray    # (n,) uint8: the task's termination rule ended the episode
    timeouts: np.ndarray     # (n,) uint8: the episode hit its step limit
    episode_ids: np.ndarray  # (n,) int64
    step_ids: np.ndarray     # (n,) int32
    synthetic: np.ndarray    # (n,) bool: made by an augmenter
    writers: list            # (n,) the writer's name of each row

    def __len__(self):
        return len(self.rewards)


class Participant:
    """One DDS participant. vendor: "fastdds" or "cyclone"; network as hipode's --network
    ("loopback", "any", "peers=A,B", ...; "" for loopback or $HIPODE_DDS_NETWORK)."""

    def __init__(self, vendor="cyclone", domain=0, network="", qos_dir="", name="hipode-python"):
        self._h = _check(_capi.participant_new(_b(vendor), domain, _b(network), _b(qos_dir), _b(name)),
                         "cannot make a participant")
        self.vendor, self.domain = vendor, domain
        self._children = []  # readers and writers go before their participant

    def close(self):
        for c in reversed(self._children):
            c.close()
        if self._h:
            _capi.participant_free(self._h)
            self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # at interpreter exit the C library may already be gone
            pass

    def learner_report(self, learner, algorithm, step, normalized_score, best_normalized_score,
                       real_seen=0, synthetic_seen=0, return_mean=0.0, return_std=0.0):
        """One evaluation on hipode/learner_report (hipode-launch's table, hipode-dashboard's chart)."""
        _check(_capi.learner_report(self._h, _b(learner), _b(algorithm), step, real_seen, synthetic_seen,
                                    return_mean, return_std, normalized_score, best_normalized_score),
               "learner report")


class Reader:
    """The accounted reader of one stream. obs_dim/action_dim: expected (0: from the stream's
    description); expected_writers 0: from the description, else every writer seen."""

    def __init__(self, participant, stream, name="python", obs_dim=0, action_dim=0, expected_writers=0,
                 writer_timeout_s=10.0):
        self._p = participant
        self._h = _check(_capi.reader_new(participant._h, _b(stream), _b(name), obs_dim, action_dim,
                                          expected_writers, writer_timeout_s), f"cannot read stream '{stream}'")
        self.stream = stream
        participant._children.append(self)

    def close(self):
        if self._h:
            _capi.reader_free(self._h)
            self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def poll(self, timeout_s=0.05, max_rows=1 << 20):
        """Receives for at most timeout_s; returns the accepted transitions as a Batch, or None."""
        waiting = _check(_capi.reader_poll(self._h, int(timeout_s * 1000)), "poll")
        if waiting == 0:
            return None
        n = min(waiting, max_rows)
        od, ad = _capi.reader_obs_dim(self._h), _capi.reader_action_dim(self._h)
        obs = np.empty((n, od), np.float32)
        next_obs = np.empty((n, od), np.float32)
        actions = np.empty((n, ad), np.float32)
        rewards = np.empty(n, np.float32)
        terminals = np.empty(n, np.uint8)
        timeouts = np.empty(n, np.uint8)
        episode_ids = np.empty(n, np.int64)
        step_ids = np.empty(n, np.int32)
        origins = np.empty(n, np.uint8)
        writer_index = np.empty(n, np.int32)
        got = _check(_capi.reader_take(self._h, n, _ptr(obs, ctypes.c_float), _ptr(actions, ctypes.c_float),
                                       _ptr(rewards, ctypes.c_float), _ptr(next_obs, ctypes.c_float),
                                       _ptr(terminals, ctypes.c_uint8), _ptr(timeouts, ctypes.c_uint8),
                                       _ptr(episode_ids, ctypes.c_int64), _ptr(step_ids, ctypes.c_int32),
                                       _ptr(origins, ctypes.c_uint8), _ptr(writer_index, ctypes.c_int32)), "take")
        names = {}
        for i in set(writer_index[:got].tolist()):
            names[i] = _capi.reader_writer_name(self._h, i).decode()
        return Batch(obs[:got], actions[:got], rewards[:got], next_obs[:got], terminals[:got], timeouts[:got],
                     episode_ids[:got], step_ids[:got], origins[:got] == 1,
                     [names[i] for i in writer_index[:got].tolist()])

    def batches(self, timeout_s=300.0, poll_s=0.05):
        """Batches until the stream is done (every writer complete, aborted or lost) or timeout_s."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            b = self.poll(poll_s)
            if b is not None:
                yield b
            elif self.done():
                return
        raise HipodeError(f"stream '{self.stream}' not done after {timeout_s} s: {self.report()}")

    def done(self):
        return bool(_capi.reader_done(self._h))

    def complete(self):
        return bool(_capi.reader_complete(self._h))

    def settle(self, timeout_s=10.0):
        """After done: until every writer acknowledged that this reader has its stream."""
        return bool(_check(_capi.reader_settle(self._h, int(timeout_s * 1000)), "settle"))

    def report(self):
        """The stream's report: complete, writers (received, accepted, rejected, repaired, missing), errors."""
        return json.loads(_check(_capi.reader_report(self._h), "report").decode())


class Writer:
    """An accounted stream writer: numbered, digested batches kept for repair, an end record."""

    def __init__(self, participant, stream, name="python", obs_dim=0, action_dim=0, synthetic=False,
                 generator_id="", replay_capacity=0):
        self._p = participant
        self._h = _check(_capi.writer_new(participant._h, _b(stream), _b(name), int(synthetic), _b(generator_id),
                                          obs_dim, action_dim, replay_capacity), f"cannot write stream '{stream}'")
        self.stream, self.obs_dim, self.action_dim = stream, obs_dim, action_dim
        participant._children.append(self)

    def close(self):
        """Frees the writer; a stream not finished ends as aborted."""
        if self._h:
            _capi.writer_free(self._h)
            self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def describe(self, task="", dataset="", source="python", transition_count=0, episode_count=0, writer_count=1,
                 obs_mean=None, obs_std=None, reward_mean=0.0, reward_std=1.0):
        mean = None if obs_mean is None else np.ascontiguousarray(obs_mean, np.float32).reshape(self.obs_dim)
        std = None if obs_std is None else np.ascontiguousarray(obs_std, np.float32).reshape(self.obs_dim)
        _check(_capi.writer_describe(self._h, _b(task), _b(dataset), _b(source), transition_count, episode_count,
                                     writer_count, _ptr(mean, ctypes.c_float), _ptr(std, ctypes.c_float),
                                     reward_mean, reward_std), "describe")

    def publish(self, obs, actions, rewards, next_obs, terminals=None, timeouts=None, episode_ids=None,
                step_ids=None):
        """One batch; arrays of n rows (converted to float32 / uint8 / int64 / int32)."""
        obs = np.ascontiguousarray(obs, np.float32)
        n = obs.shape[0] if obs.ndim else 0
        arrays = {
            "obs": obs.reshape(n, self.obs_dim),
            "actions": np.ascontiguousarray(actions, np.float32).reshape(n, self.action_dim),
            "rewards": np.ascontiguousarray(rewards, np.float32).reshape(n),
            "next_obs": np.ascontiguousarray(next_obs, np.float32).reshape(n, self.obs_dim),
        }
        opt = {
            "terminals": None if terminals is None else np.ascontiguousarray(terminals, np.uint8).reshape(n),
            "timeouts": None if timeouts is None else np.ascontiguousarray(timeouts, np.uint8).reshape(n),
            "episode_ids": None if episode_ids is None else np.ascontiguousarray(episode_ids, np.int64).reshape(n),
            "step_ids": None if step_ids is None else np.ascontiguousarray(step_ids, np.int32).reshape(n),
        }
        _check(_capi.writer_publish(self._h, n, _ptr(arrays["obs"], ctypes.c_float),
                                    _ptr(arrays["actions"], ctypes.c_float), _ptr(arrays["rewards"], ctypes.c_float),
                                    _ptr(arrays["next_obs"], ctypes.c_float), _ptr(opt["terminals"], ctypes.c_uint8),
                                    _ptr(opt["timeouts"], ctypes.c_uint8), _ptr(opt["episode_ids"], ctypes.c_int64),
                                    _ptr(opt["step_ids"], ctypes.c_int32)), "publish")

    def finish(self, complete=True, reason=""):
        _check(_capi.writer_finish(self._h, int(complete), _b(reason)), "finish")

    def wait_for_readers(self, count, timeout_s=30.0):
        """Until count readers matched (not the same as ready: the accounting repairs the rest)."""
        return bool(_check(_capi.writer_wait_for_readers(self._h, count, int(timeout_s * 1000)), "wait"))

    def wait_for_complete_readers(self, count, timeout_s=60.0):
        """Until count readers said they have the whole stream (answering their repairs meanwhile)."""
        return _check(_capi.writer_wait_for_complete_readers(self._h, count, int(timeout_s * 1000)), "wait")

    @property
    def batches_published(self):
        return _capi.writer_batches_published(self._h)

    @property
    def batches_resent(self):
        return _capi.writer_batches_resent(self._h)


class Status:
    """A stage's status on hipode/status, as the C++ stages publish theirs (hipode-launch matches it
    to its stage by name or pid; hipode-dashboard draws it)."""

    def __init__(self, participant, name, role, reads=(), writes=()):
        self._p = participant
        self._h = _check(_capi.status_new(participant._h, _b(name), _b(role), _b(",".join(reads)),
                                          _b(",".join(writes))), "status")
        participant._children.append(self)

    def close(self):
        if self._h:
            _capi.status_free(self._h)
            self._h = None

    def update(self, state, detail="", items_in=0, items_out=0):
        _check(_capi.status_update(self._h, state, _b(detail), items_in, items_out), "status")

    def metric(self, name, value):
        _check(_capi.status_set_metric(self._h, _b(name), float(value)), "metric")


def fill_pattern(seed, first, count, obs_dim, action_dim):
    """hipode-send-pattern's transitions first .. first+count-1 (common/bus/pattern.hpp), to check bits."""
    obs = np.empty((count, obs_dim), np.float32)
    next_obs = np.empty((count, obs_dim), np.float32)
    actions = np.empty((count, action_dim), np.float32)
    rewards = np.empty(count, np.float32)
    terminals = np.empty(count, np.uint8)
    timeouts = np.empty(count, np.uint8)
    _check(_capi.fill_pattern(seed, first, count, obs_dim, action_dim, _ptr(obs, ctypes.c_float),
                              _ptr(actions, ctypes.c_float), _ptr(rewards, ctypes.c_float),
                              _ptr(next_obs, ctypes.c_float), _ptr(terminals, ctypes.c_uint8),
                              _ptr(timeouts, ctypes.c_uint8)), "fill_pattern")
    return obs, actions, rewards, next_obs, terminals, timeouts


def add_bus_arguments(parser):
    """The bus options every hipode executable takes and hipode-launch prepends to a stage's
    arguments (--dds, --domain, --network, --qos-dir), on an argparse parser."""
    parser.add_argument("--dds", default=os.environ.get("HIPODE_DDS", "fastdds"), choices=["fastdds", "cyclone"],
                        help="DDS vendor (HIPODE_DDS)")
    parser.add_argument("--domain", type=int, default=int(os.environ.get("HIPODE_DDS_DOMAIN", "0")),
                        help="DDS domain (HIPODE_DDS_DOMAIN)")
    parser.add_argument("--network", default="", help="loopback, any, peers=A,B, ... (HIPODE_DDS_NETWORK)")
    parser.add_argument("--qos-dir", default="", help="QoS profiles folder (default: the source tree's deploy/qos)")
    return parser


def participant_from(args, name="hipode-python"):
    """A Participant from add_bus_arguments' options."""
    return Participant(args.dds, args.domain, network=args.network, qos_dir=args.qos_dir, name=name)


class Episode:
    """An episode of a MuJoCo task (hopper, halfcheetah, walker2d; common/tasks, Gymnasium v4
    semantics), the one hipode-learn evaluates in: reset by seed, bit-identical per seed."""

    def __init__(self, task):
        self._h = _check(_capi.episode_new(_b(task)), f"no task '{task}'")
        self.task = task
        o, a, m = ctypes.c_uint32(), ctypes.c_uint32(), ctypes.c_uint32()
        _capi.episode_dims(self._h, ctypes.byref(o), ctypes.byref(a), ctypes.byref(m))
        self.obs_dim, self.action_dim, self.max_steps = o.value, a.value, m.value

    def close(self):
        if self._h:
            _capi.episode_free(self._h)
            self._h = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def reset(self, seed):
        obs = np.empty(self.obs_dim, np.float32)
        _check(_capi.episode_reset(self._h, seed, _ptr(obs, ctypes.c_float)), "reset")
        return obs

    def step(self, action):
        """(next_obs, reward, terminated, truncated) after one step with `action` (action_dim)."""
        action = np.ascontiguousarray(action, np.float32).reshape(self.action_dim)
        next_obs = np.empty(self.obs_dim, np.float32)
        reward, terminated, truncated = ctypes.c_double(), ctypes.c_int(), ctypes.c_int()
        _check(_capi.episode_step(self._h, _ptr(action, ctypes.c_float), _ptr(next_obs, ctypes.c_float),
                                  ctypes.byref(reward), ctypes.byref(terminated), ctypes.byref(truncated)), "step")
        return next_obs, reward.value, bool(terminated.value), bool(truncated.value)


def normalized_score(task, episode_return):
    """D4RL's normalized score of a return: 100 x (return - random) / (expert - random)."""
    return _capi.normalized_score(_b(task), episode_return)


def evaluation_seed(run_seed, episode):
    """The reset seed of evaluation episode `episode` of a run seeded `run_seed`, as hipode-learn's."""
    return _capi.evaluation_seed(run_seed, episode)


def evaluate(policy, task, episodes, run_seed):
    """hipode-learn's evaluation of a deterministic policy (obs -> action, float32 arrays): episode i
    reset with evaluation_seed(run_seed, i), run to its end. Returns (mean return, population
    std, mean normalized score)."""
    env = Episode(task)
    returns = []
    for i in range(episodes):
        obs, total, done = env.reset(evaluation_seed(run_seed, i)), 0.0, False
        while not done:
            obs, reward, terminated, truncated = env.step(policy(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    env.close()
    mean = float(np.mean(returns))
    return mean, float(np.std(returns)), normalized_score(task, mean)


@dataclass
class WelchTest:
    mean_difference: float  # mean(a) - mean(b)
    t: float
    dof: float  # Welch-Satterthwaite
    p_value: float  # two-sided
    ci_low: float  # Welch interval of the mean difference
    ci_high: float


def welch_t_test(a, b, confidence=0.95):
    """Two-sided Welch t test of two unpaired samples (each of at least 2 values), the one
    hipode-experiment's reports use (common/stats): e.g. the scores of two learners over seeds."""
    a = np.ascontiguousarray(a, np.float64).ravel()
    b = np.ascontiguousarray(b, np.float64).ravel()
    out = np.empty(6, np.float64)
    _check(_capi.welch_t_test(_ptr(a, ctypes.c_double), a.size, _ptr(b, ctypes.c_double), b.size, confidence,
                              _ptr(out, ctypes.c_double)), "welch_t_test")
    return WelchTest(*(float(v) for v in out))
