#!/usr/bin/env python3
"""The strongest PyTorch peer of hipode-bench-train: the training steps of
common/python/hipode_torch/learners.py (CORL's TD3+BC, IQL and CQL, BCQ's VAE), the same math on the
same networks, written as a careful PyTorch 1.13 user tunes them for one CPU thread:

- Adam with foreach=True (one multi-tensor update instead of a loop over parameters), one
  optimizer over both critics where CORL has one each;
- zero_grad(set_to_none=True): no memset of the gradients, the backward writes them fresh;
- the critic's parameters frozen during the actor's backward (CORL computes their gradients and
  throws them away);
- target networks updated by two foreach calls instead of a Python loop of copies;
- no per-step metric extraction (.item() waits for the step and copies out);
- CQL: the sampled actions' log-probabilities under no_grad (CORL builds their graph, then
  detaches), both critics' 3 x 10 out-of-distribution values in one call each.

`--check` shows it is the same math: each tuned learner starts from a CORL learner's parameters
and both train on the same batches and random draws; every parameter must agree to within a
relative --tolerance after --steps steps, or the exit code is 1. `--perturb-alpha 2.6` changes
the tuned TD3+BC's alpha (CORL's is 2.5) to show the check catches a change of math.
"""
import argparse
import copy
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "common", "python"))
from hipode_torch.learners import (EXP_ADV_MAX, TD3_BC, VAE, Actor, ContinuousCQL, Critic, GaussianPolicy,  # noqa: E402
                                   ImplicitQLearning, TwinQ, ValueFunction,
                                   asymmetric_l2_loss)


def adam(params, lr):
    return torch.optim.Adam(params, lr=lr, foreach=True)


def frozen_copy(module):
    return copy.deepcopy(module).requires_grad_(False)


@torch.no_grad()
def soft_update(targets, sources, tau):
    """target = (1 - tau) target + tau source, over whole parameter lists at once."""
    torch._foreach_mul_(targets, 1.0 - tau)
    torch._foreach_add_(targets, sources, alpha=tau)


def set_requires_grad(params, flag):
    for p in params:
        p.requires_grad_(flag)


class TunedTD3BC:
    def __init__(self, state_dim, action_dim, hidden, max_action=1.0, discount=0.99, tau=0.005,
                 policy_noise=0.2, noise_clip=0.5, policy_freq=2, alpha=2.5, lr=3e-4):
        self.actor = Actor(state_dim, action_dim, max_action, hidden)
        self.critic_1 = Critic(state_dim, action_dim, hidden)
        self.critic_2 = Critic(state_dim, action_dim, hidden)
        self.make_targets()
        self.actor_optimizer = adam(self.actor.parameters(), lr)
        self.critic_optimizer = adam(list(self.critic_1.parameters()) + list(self.critic_2.parameters()), lr)
        self.max_action, self.discount, self.tau = max_action, discount, tau
        self.policy_noise, self.noise_clip = policy_noise * max_action, noise_clip * max_action
        self.policy_freq, self.alpha = policy_freq, alpha
        self.total_it = 0

    def make_targets(self):
        self.actor_target = frozen_copy(self.actor)
        self.critic_1_target = frozen_copy(self.critic_1)
        self.critic_2_target = frozen_copy(self.critic_2)
        online = (self.actor, self.critic_1, self.critic_2)
        targets = (self.actor_target, self.critic_1_target, self.critic_2_target)
        self.online_params = [p for m in online for p in m.parameters()]
        self.target_params = [p for m in targets for p in m.parameters()]

    def load_from(self, corl):
        for name in ("actor", "critic_1", "critic_2", "actor_target", "critic_1_target", "critic_2_target"):
            getattr(self, name).load_state_dict(getattr(corl, name).state_dict())

    def train(self, batch):
        self.total_it += 1
        state, action, reward, next_state, done = batch
        with torch.no_grad():
            noise = (torch.randn_like(action) * self.policy_noise).clamp_(-self.noise_clip, self.noise_clip)
            next_action = (self.actor_target(next_state) + noise).clamp_(-self.max_action, self.max_action)
            target_q = torch.min(self.critic_1_target(next_state, next_action),
                                 self.critic_2_target(next_state, next_action))
            target_q = reward + (1 - done) * self.discount * target_q
        critic_loss = (F.mse_loss(self.critic_1(state, action), target_q) +
                       F.mse_loss(self.critic_2(state, action), target_q))
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        if self.total_it % self.policy_freq == 0:
            critic_1_params = list(self.critic_1.parameters())
            set_requires_grad(critic_1_params, False)
            pi = self.actor(state)
            q = self.critic_1(state, pi)
            lmbda = self.alpha / q.abs().mean().detach()
            actor_loss = -lmbda * q.mean() + F.mse_loss(pi, action)
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
            set_requires_grad(critic_1_params, True)
            soft_update(self.target_params, self.online_params, self.tau)



class TunedIQL:
    def __init__(self, state_dim, action_dim, hidden, max_steps, iql_tau=0.7, beta=3.0, discount=0.99,
                 tau=0.005, lr=3e-4):
        self.qf = TwinQ(state_dim, action_dim, hidden)
        self.q_target = frozen_copy(self.qf)
        self.vf = ValueFunction(state_dim, hidden)
        self.actor = GaussianPolicy(state_dim, action_dim, 1.0, hidden)
        self.v_optimizer = adam(self.vf.parameters(), lr)
        self.q_optimizer = adam(self.qf.parameters(), lr)
        self.actor_optimizer = adam(self.actor.parameters(), lr)
        self.actor_lr_schedule = torch.optim.lr_scheduler.CosineAnnealingLR(self.actor_optimizer, max_steps)
        self.iql_tau, self.beta, self.discount, self.tau = iql_tau, beta, discount, tau
        self.total_it = 0

    def load_from(self, corl):
        for name in ("qf", "q_target", "vf", "actor"):
            getattr(self, name).load_state_dict(getattr(corl, name).state_dict())

    def train(self, batch):
        self.total_it += 1
        observations, actions, rewards, next_observations, dones = batch
        with torch.no_grad():
            next_v = self.vf(next_observations)
            target_q = self.q_target(observations, actions)
        adv = target_q - self.vf(observations)
        v_loss = asymmetric_l2_loss(adv, self.iql_tau)
        self.v_optimizer.zero_grad(set_to_none=True)
        v_loss.backward()
        self.v_optimizer.step()
        targets = rewards.squeeze(-1) + (1.0 - dones.squeeze(-1)) * self.discount * next_v
        q1, q2 = self.qf.both(observations, actions)
        q_loss = (F.mse_loss(q1, targets) + F.mse_loss(q2, targets)) / 2
        self.q_optimizer.zero_grad(set_to_none=True)
        q_loss.backward()
        self.q_optimizer.step()
        soft_update(list(self.q_target.parameters()), list(self.qf.parameters()), self.tau)
        exp_adv = torch.exp(self.beta * adv.detach()).clamp_(max=EXP_ADV_MAX)
        bc_losses = -self.actor(observations).log_prob(actions).sum(-1, keepdim=False)
        policy_loss = torch.mean(exp_adv * bc_losses)
        self.actor_optimizer.zero_grad(set_to_none=True)
        policy_loss.backward()
        self.actor_optimizer.step()
        self.actor_lr_schedule.step()



class TunedCQL(ContinuousCQL):
    """CORL's networks and hyperparameters (ContinuousCQL's constructor); foreach optimizers, frozen
    targets and the tuned step below."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.target_critic_1.requires_grad_(False)
        self.target_critic_2.requires_grad_(False)
        self.critic_params = list(self.critic_1.parameters()) + list(self.critic_2.parameters())
        self.target_params = list(self.target_critic_1.parameters()) + list(self.target_critic_2.parameters())
        lr = lambda optimizer: optimizer.param_groups[0]["lr"]  # noqa: E731
        self.actor_optimizer = adam(self.actor.parameters(), lr(self.actor_optimizer))
        self.critic_optimizer = adam(self.critic_params, lr(self.critic_optimizer))
        self.alpha_optimizer = adam([self.log_alpha], lr(self.alpha_optimizer))
        self.random_density = torch.log(torch.tensor(0.5 ** self.action_dim))

    def load_from(self, corl):
        for name in ("actor", "critic_1", "critic_2", "target_critic_1", "target_critic_2"):
            getattr(self, name).load_state_dict(getattr(corl, name).state_dict())
        with torch.no_grad():
            self.log_alpha.copy_(corl.log_alpha)

    def train(self, batch, noise):
        observations, actions, rewards, next_observations, dones = batch
        rewards, dones = rewards.squeeze(-1), dones.squeeze(-1)
        eps_pi, eps_next, eps_cur, eps_next_rep, random_actions = noise
        self.total_it += 1
        # The policy and alpha losses: the critics are only read, so their gradients are not made.
        set_requires_grad(self.critic_params, False)
        new_actions, log_pi = self.actor(observations, eps_pi)
        alpha_loss = -(self.log_alpha * (log_pi + self.target_entropy).detach()).mean()
        alpha = self.log_alpha.exp()
        q_new_actions = torch.min(self.critic_1(observations, new_actions), self.critic_2(observations, new_actions))
        policy_loss = (alpha * log_pi - q_new_actions).mean()
        set_requires_grad(self.critic_params, True)

        with torch.no_grad():
            new_next_actions, _ = self.actor(next_observations, eps_next)
            target_q_values = torch.min(self.target_critic_1(next_observations, new_next_actions),
                                        self.target_critic_2(next_observations, new_next_actions))
            td_target = rewards + (1.0 - dones) * self.discount * target_q_values
            k = self.cql_n_actions
            rep_obs = observations.unsqueeze(1).repeat(1, k, 1)
            rep_next = next_observations.unsqueeze(1).repeat(1, k, 1)
            cur_actions, cur_log_pis = self.actor(rep_obs, eps_cur)
            next_actions, next_log_pis = self.actor(rep_next, eps_next_rep)
            # CORL's order in the logsumexp: random, next, current; one critic call over all 3k.
            sampled = torch.cat([random_actions, next_actions, cur_actions], dim=1)
            densities = torch.cat([self.random_density.expand(observations.shape[0], k), next_log_pis, cur_log_pis],
                                  dim=1)
        qf_loss = 0
        for critic in (self.critic_1, self.critic_2):
            q_pred = critic(observations, actions)
            ood = torch.logsumexp(critic(observations, sampled) - densities, dim=1)
            qf_loss = qf_loss + F.mse_loss(q_pred, td_target) + (ood - q_pred).mean() * self.cql_alpha

        self.alpha_optimizer.zero_grad(set_to_none=True)
        alpha_loss.backward()
        self.alpha_optimizer.step()
        self.actor_optimizer.zero_grad(set_to_none=True)
        policy_loss.backward()
        self.actor_optimizer.step()
        self.critic_optimizer.zero_grad(set_to_none=True)
        qf_loss.backward()
        self.critic_optimizer.step()
        soft_update(self.target_params, self.critic_params, self.tau)



class TunedVAE(VAE):
    def __init__(self, state_dim, action_dim, latent_dim, max_action=1.0, hidden=750):
        super().__init__(state_dim, action_dim, latent_dim, max_action, hidden)
        self.optimizer = adam(self.parameters(), 1e-3)

    def load_from(self, corl):
        self.load_state_dict(corl.state_dict())

    def train_step(self, batch):
        state, action = batch[0], batch[1]
        recon, mean, std = self(state, action)
        recon_loss = F.mse_loss(recon, action)
        kl_loss = -0.5 * (1 + torch.log(std.pow(2)) - mean.pow(2) - std.pow(2)).mean()
        self.optimizer.zero_grad(set_to_none=True)
        (recon_loss + 0.5 * kl_loss).backward()
        self.optimizer.step()


def make_pair(algo, obs, act, hidden, alpha=2.5):
    """(CORL's learner, the tuned one); the second is constructed, not yet loaded from the first."""
    if algo == "td3_bc":
        return TD3_BC(obs, act, hidden), TunedTD3BC(obs, act, hidden, alpha=alpha)
    if algo == "iql":
        return ImplicitQLearning(obs, act, hidden, max_steps=1000000), TunedIQL(obs, act, hidden, max_steps=1000000)
    if algo == "cql":
        return ContinuousCQL(obs, act, hidden, n_hidden=3), TunedCQL(obs, act, hidden, n_hidden=3)
    if algo == "cvae":
        return VAE(obs, act, 2 * act), TunedVAE(obs, act, 2 * act)
    raise SystemExit(f"unknown algo {algo}")


def make_tuned_step(algo, obs, act, hidden):
    """A callable doing one tuned training step on a batch (as torch_td3bc_step.py's make_step)."""
    _, tuned = make_pair(algo, obs, act, hidden)
    if algo == "cql":
        return lambda batch: tuned.train(batch, tuned.draw_noise(batch[0].shape[0]))
    if algo == "cvae":
        return tuned.train_step
    return tuned.train



def check(algo, args):
    """Max over parameters of |tuned - corl|_inf / |corl|_inf after args.steps identical steps."""
    torch.manual_seed(0)
    corl, tuned = make_pair(algo, args.obs, args.act, args.hidden, alpha=args.perturb_alpha)
    tuned.load_from(corl)
    generator = torch.Generator().manual_seed(1)
    n = 4096
    data = (torch.randn(n, args.obs, generator=generator), torch.rand(n, args.act, generator=generator) * 2 - 1,
            torch.randn(n, 1, generator=generator), torch.randn(n, args.obs, generator=generator),
            (torch.rand(n, 1, generator=generator) < 0.05).float())
    for step in range(args.steps):
        idx = torch.randint(0, n, (args.batch,), generator=generator)
        batch = [t[idx] for t in data]
        if algo == "cql":
            torch.manual_seed(100 + step)
            noise = corl.draw_noise(args.batch)
            corl.train(batch, noise)
            tuned.train(batch, noise)
            continue
        # The same draws inside both steps (TD3+BC's target noise, the VAE's latent).
        for learner in (corl, tuned):
            torch.manual_seed(100 + step)
            (learner.train_step if algo == "cvae" else learner.train)(batch)
    worst, worst_name = 0.0, ""
    for name, theirs, ours in module_pairs(algo, corl, tuned):
        for (pname, a), (_, b) in zip(theirs, ours):
            scale = a.detach().abs().max().item()
            if scale == 0:
                continue
            rel = (a.detach() - b.detach()).abs().max().item() / scale
            if rel > worst:
                worst, worst_name = rel, f"{name}.{pname}"
    return worst, worst_name


def module_pairs(algo, corl, tuned):
    """(name, CORL's named parameters, the tuned learner's) for every network and target."""
    if algo == "cvae":
        return [("vae", list(corl.named_parameters()), list(tuned.named_parameters()))]
    names = {"td3_bc": ("actor", "critic_1", "critic_2", "actor_target", "critic_1_target", "critic_2_target"),
             "iql": ("qf", "q_target", "vf", "actor"),
             "cql": ("actor", "critic_1", "critic_2", "target_critic_1", "target_critic_2")}[algo]
    pairs = [(n, list(getattr(corl, n).named_parameters()), list(getattr(tuned, n).named_parameters())) for n in names]
    if algo == "cql":
        pairs.append(("log_alpha", [("", corl.log_alpha)], [("", tuned.log_alpha)]))
    return pairs


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="train CORL's and the tuned learner side by side")
    parser.add_argument("--algo", default="td3_bc,iql,cql,cvae", help="comma-separated: td3_bc, iql, cql, cvae")
    parser.add_argument("--obs", type=int, default=11)
    parser.add_argument("--act", type=int, default=3)
    parser.add_argument("--hidden", type=int, default=64, help="hidden width for the check (small: it is about math)")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--tolerance", type=float, default=1e-9, help="largest relative difference allowed")
    parser.add_argument("--perturb-alpha", type=float, default=2.5, help="the tuned TD3+BC's alpha (CORL: 2.5)")
    args = parser.parse_args()
    if not args.check:
        parser.error("this file is imported by torch_td3bc_step.py --variant tuned; run it alone with --check")
    torch.set_num_threads(1)
    # In double precision: Adam divides by the gradient's running RMS, so in float32 a rounding
    # difference in a gradient near 0 grows to ~lr in a few steps; in float64 it stays ~1e-12,
    # far below what any change of math gives (--perturb-alpha: ~1e-3).
    torch.set_default_dtype(torch.float64)
    failed = False
    for algo in args.algo.split(","):
        worst, where = check(algo, args)
        ok = worst <= args.tolerance
        failed |= not ok
        print(f"{algo:7s} after {args.steps} steps: largest relative difference {worst:.2e} ({where or '-'}) "
              f"{'<=' if ok else '>'} {args.tolerance:g}: {'same math' if ok else 'DIFFERENT'}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
