#!/usr/bin/env python3
"""Writes the PyTorch references for learner_reference_test.cpp (llm.c style), in hipode's
checkpoint format: the initial state of a small learner plus four batches, and its state
after four train() calls. The C++ test loads the first file, runs four train_step()s and
compares every tensor.

- TD3+BC: CORL's TD3_BC, the same classes as the benchmark peer (tests/bench/torch_td3bc_step.py).
  Smoothing noise is switched off (policy_noise = 0) so the step is deterministic; everything
  else (twin critics, clipping, delayed actor and target updates, lambda, Adam) is exercised.
- IQL: CORL's ImplicitQLearning with the Gaussian policy (deterministic: IQL samples nothing),
  with a 10-step cosine schedule so the schedule matters within four steps.
- CQL: CORL's ContinuousCQL step (CQL(H), importance sampling, automatic entropy tuning) with
  every random draw made explicit (rsample = mean + std * eps) and stored beside the batch,
  since PyTorch's generator cannot be replayed in C++; log-std multiplier 1 and offset -1
  fixed, as hipode's TanhGaussianPolicy.

  /usr/bin/python3 tests/nn/make_torch_reference.py tests/nn/data
"""
import os
import struct
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "common", "python"))
from hipode_torch.learners import TD3_BC, ContinuousCQL, ImplicitQLearning  # noqa: E402

OBS, ACT, HIDDEN, BATCH, STEPS = 3, 2, 16, 8, 4

# ---- XXH64 (seed 0), as checkpoint.cpp uses via libxxhash ----------------------------------
P1, P2, P3, P4, P5 = (11400714785074694791, 14029467366897019727, 1609587929392839161,
                      9650029242287828579, 2870177450012600261)
MASK = (1 << 64) - 1


def _rotl(x, r):
    return ((x << r) | (x >> (64 - r))) & MASK


def _round(acc, lane):
    return (_rotl((acc + lane * P2) & MASK, 31) * P1) & MASK


def _merge(acc, val):
    return (((acc ^ _round(0, val)) * P1) + P4) & MASK


def xxh64(data):
    n, i = len(data), 0
    if n >= 32:
        v = [(P1 + P2) & MASK, P2, 0, (-P1) & MASK]
        while i + 32 <= n:
            for lane in range(4):
                v[lane] = _round(v[lane], int.from_bytes(data[i + 8 * lane:i + 8 * lane + 8], "little"))
            i += 32
        h = (_rotl(v[0], 1) + _rotl(v[1], 7) + _rotl(v[2], 12) + _rotl(v[3], 18)) & MASK
        for lane in range(4):
            h = _merge(h, v[lane])
    else:
        h = P5
    h = (h + n) & MASK
    while i + 8 <= n:
        h ^= _round(0, int.from_bytes(data[i:i + 8], "little"))
        h = (_rotl(h, 27) * P1 + P4) & MASK
        i += 8
    if i + 4 <= n:
        h ^= (int.from_bytes(data[i:i + 4], "little") * P1) & MASK
        h = (_rotl(h, 23) * P2 + P3) & MASK
        i += 4
    while i < n:
        h ^= (data[i] * P5) & MASK
        h = (_rotl(h, 11) * P1) & MASK
        i += 1
    h ^= h >> 33
    h = (h * P2) & MASK
    h ^= h >> 29
    h = (h * P3) & MASK
    h ^= h >> 32
    return h


# ---- hipode checkpoint writer (format: common/nn/README.md) -------------------------------
class Checkpoint:
    def __init__(self):
        self.records = []

    @staticmethod
    def _name(s):
        b = s.encode()
        return struct.pack("<I", len(b)) + b

    def block(self, name, views):
        """views: list of (name, tensor of shape (rows, cols)), stored column-major, padded to 16."""
        head = self._name(name) + struct.pack("<II", 1, len(views))
        data = b""
        for view_name, t in views:
            rows, cols = t.shape
            head += self._name(view_name) + struct.pack("<II", rows, cols)
            flat = t.detach().to(torch.float32).t().contiguous().flatten().tolist()  # column-major
            flat += [0.0] * ((-len(flat)) % 16)
            data += struct.pack("<%df" % len(flat), *flat)
        self.records.append(head + struct.pack("<Q", len(data) // 4) + data)

    def integer(self, name, value):
        self.records.append(self._name(name) + struct.pack("<Iq", 2, value))

    def write(self, path):
        body = b"HIPODENN" + struct.pack("<II", 1, len(self.records)) + b"".join(self.records)
        with open(path, "wb") as f:
            f.write(body + struct.pack("<Q", xxh64(body)))


def mlp_views(prefix, sequential):
    linears = [m for m in sequential if isinstance(m, torch.nn.Linear)]
    views = []
    for i, layer in enumerate(linears):
        views.append((f"{prefix}l{i}.weight", layer.weight))            # (out x in)
        views.append((f"{prefix}l{i}.bias", layer.bias.reshape(-1, 1)))  # (out x 1)
    return views


def adam_views(views, optimizers, key):
    """Adam state tensors in the order of `views` (params of several optimizers)."""
    state = {}
    for opt in optimizers:
        for group in opt.param_groups:
            for p in group["params"]:
                state[id(p)] = opt.state.get(p, {})
    out = []
    for name, t in views:
        base = t if t._base is None else t._base  # bias views were reshaped
        s = state.get(id(base), {})
        value = s.get(key, torch.zeros_like(base))
        out.append((name, value.reshape(t.shape)))
    return out


def adam_step(optimizer):
    states = [s for s in optimizer.state.values() if "step" in s]
    return int(states[0]["step"]) if states else 0


def save_learner(ck, learner):
    actor = mlp_views("actor.", learner.actor.net)
    critic = mlp_views("critic.q1.", learner.critic_1.net) + mlp_views("critic.q2.", learner.critic_2.net)
    critic_opts = [learner.critic_1_optimizer, learner.critic_2_optimizer]
    ck.integer("total_steps", learner.total_it)
    for i in range(6):
        ck.integer(f"rng.{i}", i + 1 if i < 4 else 0)
    ck.block("normalizer", [("mean", torch.zeros(OBS, 1)), ("std", torch.ones(OBS, 1))])
    ck.block("actor.values", actor)
    ck.block("actor.adam_m", adam_views(actor, [learner.actor_optimizer], "exp_avg"))
    ck.block("actor.adam_v", adam_views(actor, [learner.actor_optimizer], "exp_avg_sq"))
    ck.integer("actor.adam_step", adam_step(learner.actor_optimizer))
    ck.block("critic.values", critic)
    ck.block("critic.adam_m", adam_views(critic, critic_opts, "exp_avg"))
    ck.block("critic.adam_v", adam_views(critic, critic_opts, "exp_avg_sq"))
    ck.integer("critic.adam_step", adam_step(learner.critic_1_optimizer))
    ck.block("actor_target.values", mlp_views("actor.", learner.actor_target.net))
    ck.block("critic_target.values", mlp_views("critic.q1.", learner.critic_1_target.net) +
             mlp_views("critic.q2.", learner.critic_2_target.net))


def save_iql(ck, learner):
    actor = mlp_views("policy.", learner.actor.net.net) + [("policy.log_std", learner.actor.log_std.reshape(-1, 1))]
    q = mlp_views("critic.q1.", learner.qf.q1.net) + mlp_views("critic.q2.", learner.qf.q2.net)
    v = mlp_views("v.", learner.vf.v.net)
    ck.integer("total_steps", learner.total_it)
    for i in range(6):
        ck.integer(f"rng.{i}", i + 1 if i < 4 else 0)
    ck.block("normalizer", [("mean", torch.zeros(OBS, 1)), ("std", torch.ones(OBS, 1))])
    for name, views, opt in (("actor", actor, learner.actor_optimizer), ("q", q, learner.q_optimizer),
                             ("v", v, learner.v_optimizer)):
        ck.block(name + ".values", views)
        ck.block(name + ".adam_m", adam_views(views, [opt], "exp_avg"))
        ck.block(name + ".adam_v", adam_views(views, [opt], "exp_avg_sq"))
        ck.integer(name + ".adam_step", adam_step(opt))
    ck.block("q_target.values", mlp_views("critic.q1.", learner.q_target.q1.net) +
             mlp_views("critic.q2.", learner.q_target.q2.net))


IQL_MAX_STEPS = 10


def random_batches(n):
    return [(torch.randn(BATCH, OBS), torch.rand(BATCH, ACT) * 2 - 1, torch.randn(BATCH, 1),
             torch.randn(BATCH, OBS), (torch.rand(BATCH, 1) < 0.25).float()) for _ in range(n)]


def add_batches(ck, batches):
    for i, (s, a, r, s2, d) in enumerate(batches):
        ck.block(f"batch{i}", [("obs", s.t()), ("actions", a.t()), ("rewards", r.t()),
                               ("next_obs", s2.t()), ("terminals", d.t())])


def write_iql(out_dir):
    torch.manual_seed(8)
    learner = ImplicitQLearning(OBS, ACT, HIDDEN, IQL_MAX_STEPS)
    with torch.no_grad():
        learner.actor.log_std.copy_(torch.tensor([-0.3, 0.2]))  # away from 0 so its gradient shows
    batches = random_batches(STEPS)
    init = Checkpoint()
    save_iql(init, learner)
    add_batches(init, batches)
    init.write(os.path.join(out_dir, "iql_reference_init.ckpt"))
    for batch in batches:
        learner.train(batch)
    after = Checkpoint()
    save_iql(after, learner)
    after.write(os.path.join(out_dir, "iql_reference_after.ckpt"))


CQL_N_ACTIONS, CQL_POLICY_LR = 3, 1e-3


def save_cql(ck, learner):
    actor = mlp_views("policy.", learner.actor.base_network)
    critic = mlp_views("critic.q1.", learner.critic_1.network) + mlp_views("critic.q2.", learner.critic_2.network)
    alpha = [("log_alpha", learner.log_alpha.reshape(1, 1))]
    ck.integer("total_steps", learner.total_it)
    for i in range(6):
        ck.integer(f"rng.{i}", i + 1 if i < 4 else 0)
    ck.block("normalizer", [("mean", torch.zeros(OBS, 1)), ("std", torch.ones(OBS, 1))])
    for name, views, opt in (("actor", actor, learner.actor_optimizer), ("critic", critic, learner.critic_optimizer),
                             ("log_alpha", alpha, learner.alpha_optimizer)):
        ck.block(name + ".values", views)
        ck.block(name + ".adam_m", adam_views(views, [opt], "exp_avg"))
        ck.block(name + ".adam_v", adam_views(views, [opt], "exp_avg_sq"))
        ck.integer(name + ".adam_step", adam_step(opt))
    ck.block("critic_target.values", mlp_views("critic.q1.", learner.target_critic_1.network) +
             mlp_views("critic.q2.", learner.target_critic_2.network))


def write_cql(out_dir):
    torch.manual_seed(9)
    learner = ContinuousCQL(OBS, ACT, HIDDEN, n_hidden=2, policy_lr=CQL_POLICY_LR, cql_n_actions=CQL_N_ACTIONS)
    batches = random_batches(STEPS)
    noises = []
    for _ in range(STEPS):
        k = CQL_N_ACTIONS
        noises.append((torch.randn(BATCH, ACT), torch.randn(BATCH, ACT), torch.randn(BATCH, k, ACT),
                       torch.randn(BATCH, k, ACT), torch.rand(BATCH, k, ACT) * 2 - 1))
    init = Checkpoint()
    save_cql(init, learner)
    add_batches(init, batches)
    for i, (p, np_, cur, nxt, rnd) in enumerate(noises):
        flat = lambda t: t.reshape(-1, ACT).t()  # (act x k B), sample i's copies adjacent
        init.block(f"noise{i}", [("policy", p.t()), ("next_policy", np_.t()), ("current", flat(cur)),
                                 ("next", flat(nxt)), ("random_actions", flat(rnd))])
    init.write(os.path.join(out_dir, "cql_reference_init.ckpt"))
    for batch, noise in zip(batches, noises):
        learner.train(batch, noise)
    after = Checkpoint()
    save_cql(after, learner)
    after.write(os.path.join(out_dir, "cql_reference_after.ckpt"))


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "data")
    write_cql(out_dir)
    write_iql(out_dir)
    torch.manual_seed(7)
    learner = TD3_BC(OBS, ACT, HIDDEN, policy_noise=0.0)
    batches = []
    for _ in range(STEPS):
        batches.append((torch.randn(BATCH, OBS), torch.rand(BATCH, ACT) * 2 - 1, torch.randn(BATCH, 1),
                        torch.randn(BATCH, OBS), (torch.rand(BATCH, 1) < 0.25).float()))
    init = Checkpoint()
    save_learner(init, learner)
    for i, (s, a, r, s2, d) in enumerate(batches):
        init.block(f"batch{i}", [("obs", s.t()), ("actions", a.t()), ("rewards", r.t()),
                                 ("next_obs", s2.t()), ("terminals", d.t())])
    init.write(os.path.join(out_dir, "td3bc_reference_init.ckpt"))
    for batch in batches:
        learner.train(batch)
    after = Checkpoint()
    save_learner(after, learner)
    after.write(os.path.join(out_dir, "td3bc_reference_after.ckpt"))


if __name__ == "__main__":
    main()
