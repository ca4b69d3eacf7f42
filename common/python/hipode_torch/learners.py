"""PyTorch versions of hipode's learners, written as their reference implementations write
them (CORL's td3_bc.py / iql.py / cql.py, BCQ's VAE). Used by the benchmark peer
(tests/bench/torch_td3bc_step.py), by tests/nn/make_torch_reference.py, so the benchmark times the
very step the reference tests check hipode against, and by the PyTorch learner stage
(consumers/python/td3bc_learner.py).
"""
import copy

import torch
import torch.nn as nn
import torch.nn.functional as F


# ---- CORL td3_bc.py -------------------------------------------------------------------------
class Actor(nn.Module):
    def __init__(self, state_dim, action_dim, max_action, hidden):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(state_dim, hidden), nn.ReLU(),
            nn.Linear(hidden, hidden), nn.ReLU(),
            nn.Linear(hidden, action_dim), nn.Tanh())
        self.max_action = max_action

    def forward(self, state):
        return self.max_action * self.net(state)


class Critic(nn.Module):
    def __init__(self, state_dim, action_dim, hidden):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(state_dim + action_dim, hidden), nn.ReLU(),
            nn.Linear(hidden, hidden), nn.ReLU(),
            nn.Linear(hidden, 1))

    def forward(self, state, action):
        return self.net(torch.cat([state, action], 1))


def soft_update(target, source, tau):
    for target_param, source_param in zip(target.parameters(), source.parameters()):
        target_param.data.copy_((1 - tau) * target_param.data + tau * source_param.data)


class TD3_BC:
    def __init__(self, state_dim, action_dim, hidden, max_action=1.0, discount=0.99, tau=0.005,
                 policy_noise=0.2, noise_clip=0.5, policy_freq=2, alpha=2.5, lr=3e-4):
        self.actor = Actor(state_dim, action_dim, max_action, hidden)
        self.actor_target = copy.deepcopy(self.actor)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.critic_1 = Critic(state_dim, action_dim, hidden)
        self.critic_1_target = copy.deepcopy(self.critic_1)
        self.critic_1_optimizer = torch.optim.Adam(self.critic_1.parameters(), lr=lr)
        self.critic_2 = Critic(state_dim, action_dim, hidden)
        self.critic_2_target = copy.deepcopy(self.critic_2)
        self.critic_2_optimizer = torch.optim.Adam(self.critic_2.parameters(), lr=lr)
        self.max_action = max_action
        self.discount = discount
        self.tau = tau
        self.policy_noise = policy_noise * max_action
        self.noise_clip = noise_clip * max_action
        self.policy_freq = policy_freq
        self.alpha = alpha
        self.total_it = 0

    def train(self, batch):
        log_dict = {}
        self.total_it += 1
        state, action, reward, next_state, done = batch
        not_done = 1 - done
        with torch.no_grad():
            noise = (torch.randn_like(action) * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
            next_action = (self.actor_target(next_state) + noise).clamp(-self.max_action, self.max_action)
            target_q1 = self.critic_1_target(next_state, next_action)
            target_q2 = self.critic_2_target(next_state, next_action)
            target_q = torch.min(target_q1, target_q2)
            target_q = reward + not_done * self.discount * target_q
        current_q1 = self.critic_1(state, action)
        current_q2 = self.critic_2(state, action)
        critic_loss = F.mse_loss(current_q1, target_q) + F.mse_loss(current_q2, target_q)
        log_dict["critic_loss"] = critic_loss.item()
        self.critic_1_optimizer.zero_grad()
        self.critic_2_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_1_optimizer.step()
        self.critic_2_optimizer.step()
        if self.total_it % self.policy_freq == 0:
            pi = self.actor(state)
            q = self.critic_1(state, pi)
            lmbda = self.alpha / q.abs().mean().detach()
            actor_loss = -lmbda * q.mean() + F.mse_loss(pi, action)
            log_dict["actor_loss"] = actor_loss.item()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            soft_update(self.critic_1_target, self.critic_1, self.tau)
            soft_update(self.critic_2_target, self.critic_2, self.tau)
            soft_update(self.actor_target, self.actor, self.tau)
        return log_dict


# ---- CORL iql.py (locomotion defaults, Gaussian policy) ------------------------------------
EXP_ADV_MAX, LOG_STD_MIN, LOG_STD_MAX = 100.0, -20.0, 2.0


def asymmetric_l2_loss(u, tau):
    return torch.mean(torch.abs(tau - (u < 0).float()) * u ** 2)


class MLP(nn.Module):
    def __init__(self, dims, output_activation_fn=None, squeeze_output=False):
        super().__init__()
        layers = []
        for i in range(len(dims) - 2):
            layers += [nn.Linear(dims[i], dims[i + 1]), nn.ReLU()]
        layers.append(nn.Linear(dims[-2], dims[-1]))
        if output_activation_fn is not None:
            layers.append(output_activation_fn())
        self.net = nn.Sequential(*layers)
        self.squeeze_output = squeeze_output

    def forward(self, x):
        y = self.net(x)
        return y.squeeze(-1) if self.squeeze_output else y


class GaussianPolicy(nn.Module):
    def __init__(self, state_dim, act_dim, max_action, hidden_dim, n_hidden=2):
        super().__init__()
        self.net = MLP([state_dim, *([hidden_dim] * n_hidden), act_dim], output_activation_fn=nn.Tanh)
        self.log_std = nn.Parameter(torch.zeros(act_dim, dtype=torch.float32))
        self.max_action = max_action

    def forward(self, obs):
        mean = self.net(obs)
        std = torch.exp(self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX))
        return torch.distributions.Normal(mean, std)


class TwinQ(nn.Module):
    def __init__(self, state_dim, action_dim, hidden_dim, n_hidden=2):
        super().__init__()
        dims = [state_dim + action_dim, *([hidden_dim] * n_hidden), 1]
        self.q1 = MLP(dims, squeeze_output=True)
        self.q2 = MLP(dims, squeeze_output=True)

    def both(self, state, action):
        sa = torch.cat([state, action], 1)
        return self.q1(sa), self.q2(sa)

    def forward(self, state, action):
        return torch.min(*self.both(state, action))


class ValueFunction(nn.Module):
    def __init__(self, state_dim, hidden_dim, n_hidden=2):
        super().__init__()
        self.v = MLP([state_dim, *([hidden_dim] * n_hidden), 1], squeeze_output=True)

    def forward(self, state):
        return self.v(state)


class ImplicitQLearning:
    def __init__(self, state_dim, action_dim, hidden, max_steps, iql_tau=0.7, beta=3.0, discount=0.99,
                 tau=0.005, lr=3e-4):
        self.qf = TwinQ(state_dim, action_dim, hidden)
        self.q_target = copy.deepcopy(self.qf).requires_grad_(False)
        self.vf = ValueFunction(state_dim, hidden)
        self.actor = GaussianPolicy(state_dim, action_dim, 1.0, hidden)
        self.v_optimizer = torch.optim.Adam(self.vf.parameters(), lr=lr)
        self.q_optimizer = torch.optim.Adam(self.qf.parameters(), lr=lr)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.actor_lr_schedule = torch.optim.lr_scheduler.CosineAnnealingLR(self.actor_optimizer, max_steps)
        self.iql_tau, self.beta, self.discount, self.tau = iql_tau, beta, discount, tau
        self.total_it = 0

    def train(self, batch):
        self.total_it += 1
        observations, actions, rewards, next_observations, dones = batch
        with torch.no_grad():
            next_v = self.vf(next_observations)
        # value
        with torch.no_grad():
            target_q = self.q_target(observations, actions)
        v = self.vf(observations)
        adv = target_q - v
        v_loss = asymmetric_l2_loss(adv, self.iql_tau)
        self.v_optimizer.zero_grad()
        v_loss.backward()
        self.v_optimizer.step()
        # q
        rewards = rewards.squeeze(dim=-1)
        dones = dones.squeeze(dim=-1)
        targets = rewards + (1.0 - dones.float()) * self.discount * next_v.detach()
        qs = self.qf.both(observations, actions)
        q_loss = sum(F.mse_loss(q, targets) for q in qs) / len(qs)
        self.q_optimizer.zero_grad()
        q_loss.backward()
        self.q_optimizer.step()
        soft_update(self.q_target, self.qf, self.tau)
        # policy
        exp_adv = torch.exp(self.beta * adv.detach()).clamp(max=EXP_ADV_MAX)
        bc_losses = -self.actor(observations).log_prob(actions).sum(-1, keepdim=False)
        policy_loss = torch.mean(exp_adv * bc_losses)
        self.actor_optimizer.zero_grad()
        policy_loss.backward()
        self.actor_optimizer.step()
        self.actor_lr_schedule.step()


# ---- CORL cql.py (ContinuousCQL.train, locomotion defaults), explicit noise ---------------
class TanhGaussianPolicy(nn.Module):
    def __init__(self, state_dim, action_dim, hidden, n_hidden=3, max_action=1.0, log_std_offset=-1.0):
        super().__init__()
        self.base_network = MLP([state_dim, *([hidden] * n_hidden), 2 * action_dim]).net
        self.action_dim, self.max_action, self.log_std_offset = action_dim, max_action, log_std_offset

    def forward(self, observations, eps):
        """eps: (..., act) standard normal; returns max_action * tanh(u), log pi, u = mean + std eps."""
        out = self.base_network(observations)
        mean, log_std = torch.split(out, self.action_dim, dim=-1)
        log_std = torch.clamp(1.0 * log_std + self.log_std_offset, -20.0, 2.0)
        std = torch.exp(log_std)
        u = mean + std * eps
        log_abs_det = 2.0 * (torch.log(torch.tensor(2.0)) - u - F.softplus(-2.0 * u))  # TanhTransform
        log_prob = torch.sum(torch.distributions.Normal(mean, std).log_prob(u) - log_abs_det, dim=-1)
        return self.max_action * torch.tanh(u), log_prob


class QFunction(nn.Module):
    def __init__(self, state_dim, action_dim, hidden, n_hidden=3):
        super().__init__()
        self.network = MLP([state_dim + action_dim, *([hidden] * n_hidden), 1]).net

    def forward(self, observations, actions):
        if actions.ndim == 3 and observations.ndim == 2:  # CORL's multiple_actions
            n = actions.shape[1]
            obs = observations.unsqueeze(1).repeat(1, n, 1).reshape(-1, observations.shape[-1])
            q = self.network(torch.cat([obs, actions.reshape(-1, actions.shape[-1])], dim=-1))
            return q.reshape(-1, n)
        return self.network(torch.cat([observations, actions], dim=-1)).squeeze(-1)


class ContinuousCQL:
    def __init__(self, state_dim, action_dim, hidden, n_hidden=3, discount=0.99, tau=5e-3, qf_lr=3e-4,
                 policy_lr=3e-5, cql_n_actions=10, cql_alpha=10.0):
        self.actor = TanhGaussianPolicy(state_dim, action_dim, hidden, n_hidden)
        self.critic_1 = QFunction(state_dim, action_dim, hidden, n_hidden)
        self.critic_2 = QFunction(state_dim, action_dim, hidden, n_hidden)
        self.target_critic_1 = copy.deepcopy(self.critic_1)
        self.target_critic_2 = copy.deepcopy(self.critic_2)
        self.log_alpha = nn.Parameter(torch.zeros(()))
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), policy_lr)
        self.critic_optimizer = torch.optim.Adam(
            list(self.critic_1.parameters()) + list(self.critic_2.parameters()), qf_lr)
        self.alpha_optimizer = torch.optim.Adam([self.log_alpha], policy_lr)
        self.target_entropy = -float(action_dim)
        self.discount, self.tau, self.action_dim = discount, tau, action_dim
        self.cql_n_actions, self.cql_alpha = cql_n_actions, cql_alpha
        self.total_it = 0

    def draw_noise(self, batch_size):
        """The step's random draws, as CORL's rsample / uniform_ would make them."""
        k, a = self.cql_n_actions, self.action_dim
        return (torch.randn(batch_size, a), torch.randn(batch_size, a), torch.randn(batch_size, k, a),
                torch.randn(batch_size, k, a), torch.rand(batch_size, k, a) * 2 - 1)

    def train(self, batch, noise=None):
        observations, actions, rewards, next_observations, dones = batch
        if noise is None:
            noise = self.draw_noise(observations.shape[0])
        rewards, dones = rewards.squeeze(-1), dones.squeeze(-1)
        eps_pi, eps_next, eps_cur, eps_next_rep, random_actions = noise
        self.total_it += 1
        new_actions, log_pi = self.actor(observations, eps_pi)
        alpha_loss = -(self.log_alpha * (log_pi + self.target_entropy).detach()).mean()
        alpha = self.log_alpha.exp() * 1.0
        q_new_actions = torch.min(self.critic_1(observations, new_actions), self.critic_2(observations, new_actions))
        policy_loss = (alpha * log_pi - q_new_actions).mean()

        q1_predicted = self.critic_1(observations, actions)
        q2_predicted = self.critic_2(observations, actions)
        new_next_actions, _ = self.actor(next_observations, eps_next)
        target_q_values = torch.min(self.target_critic_1(next_observations, new_next_actions),
                                    self.target_critic_2(next_observations, new_next_actions))
        td_target = (rewards + (1.0 - dones) * self.discount * target_q_values).detach()
        qf1_loss = F.mse_loss(q1_predicted, td_target)
        qf2_loss = F.mse_loss(q2_predicted, td_target)

        rep_obs = observations.unsqueeze(1).repeat(1, self.cql_n_actions, 1)
        rep_next = next_observations.unsqueeze(1).repeat(1, self.cql_n_actions, 1)
        cur_actions, cur_log_pis = self.actor(rep_obs, eps_cur)
        next_actions, next_log_pis = self.actor(rep_next, eps_next_rep)
        cur_actions, cur_log_pis = cur_actions.detach(), cur_log_pis.detach()
        next_actions, next_log_pis = next_actions.detach(), next_log_pis.detach()
        random_density = torch.log(torch.tensor(0.5 ** self.action_dim))
        losses = []
        for critic, q_pred in ((self.critic_1, q1_predicted), (self.critic_2, q2_predicted)):
            cat = torch.cat([critic(observations, random_actions) - random_density,
                             critic(observations, next_actions) - next_log_pis,
                             critic(observations, cur_actions) - cur_log_pis], dim=1)
            ood = torch.logsumexp(cat / 1.0, dim=1) * 1.0
            losses.append((ood - q_pred).mean() * self.cql_alpha)
        qf_loss = qf1_loss + qf2_loss + losses[0] + losses[1]

        self.alpha_optimizer.zero_grad()
        alpha_loss.backward()
        self.alpha_optimizer.step()
        self.actor_optimizer.zero_grad()
        policy_loss.backward()
        self.actor_optimizer.step()
        self.critic_optimizer.zero_grad()
        qf_loss.backward()
        self.critic_optimizer.step()
        soft_update(self.target_critic_1, self.critic_1, self.tau)
        soft_update(self.target_critic_2, self.critic_2, self.tau)


# ---- BCQ's VAE (Fujimoto et al. 2019, BCQ/continuous/BCQ.py) -----------------------------
class VAE(nn.Module):
    def __init__(self, state_dim, action_dim, latent_dim, max_action=1.0, hidden=750):
        super().__init__()
        self.e1 = nn.Linear(state_dim + action_dim, hidden)
        self.e2 = nn.Linear(hidden, hidden)
        self.mean = nn.Linear(hidden, latent_dim)
        self.log_std = nn.Linear(hidden, latent_dim)
        self.d1 = nn.Linear(state_dim + latent_dim, hidden)
        self.d2 = nn.Linear(hidden, hidden)
        self.d3 = nn.Linear(hidden, action_dim)
        self.max_action = max_action
        self.optimizer = torch.optim.Adam(self.parameters(), lr=1e-3)

    def forward(self, state, action):
        z = F.relu(self.e1(torch.cat([state, action], 1)))
        z = F.relu(self.e2(z))
        mean = self.mean(z)
        log_std = self.log_std(z).clamp(-4, 15)
        std = torch.exp(log_std)
        z = mean + std * torch.randn_like(std)
        return self.decode(state, z), mean, std

    def decode(self, state, z):
        a = F.relu(self.d1(torch.cat([state, z], 1)))
        a = F.relu(self.d2(a))
        return self.max_action * torch.tanh(self.d3(a))

    def train_step(self, batch):
        state, action = batch[0], batch[1]
        recon, mean, std = self(state, action)
        recon_loss = F.mse_loss(recon, action)
        kl_loss = -0.5 * (1 + torch.log(std.pow(2)) - mean.pow(2) - std.pow(2)).mean()
        vae_loss = recon_loss + 0.5 * kl_loss
        self.optimizer.zero_grad()
        vae_loss.backward()
        self.optimizer.step()
