"""PyTorch peer of hipode-augment's training step, for hipode-bench-augment: the same six
models with the same shapes, losses and batch (the value on return targets with Gaussian
negatives, CVAE p(delta|s), inverse dynamics, reward, termination, a 5-member Gaussian
forward ensemble with one bootstrap batch each), written as a PyTorch user would. Prints one
JSON object: steps/s of the whole step and of each model's update, one thread.

--tuned: the same math as a careful user tunes it for one CPU thread: Adam with foreach=True,
zero_grad(set_to_none=True), and the forward ensemble as one stacked network (each layer one
torch.baddbmm over the members) instead of a Python loop of five networks.
"""
import argparse
import json
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

from blas_probe import blas_in_use  # beside this script


def mlp(inp, hidden, out, out_act=None):
    layers, last = [], inp
    for h in hidden:
        layers += [nn.Linear(last, h), nn.ReLU()]
        last = h
    layers.append(nn.Linear(last, out))
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


class StackedEnsemble(nn.Module):
    """members MLPs of the same shape as one network: layer l holds every member's weights
    (members x in x out) and runs as one batched product; x is (members, batch, in)."""

    def __init__(self, members, inp, hidden, out):
        super().__init__()
        dims = [inp, *hidden, out]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for d_in, d_out in zip(dims[:-1], dims[1:]):
            bound = 1.0 / d_in ** 0.5  # nn.Linear's initialization
            self.weights.append(nn.Parameter(torch.empty(members, d_in, d_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(members, 1, d_out).uniform_(-bound, bound)))

    def forward(self, x):
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = F.relu(x)
        return x


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--obs", type=int, default=11)
    p.add_argument("--act", type=int, default=3)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--members", type=int, default=5)
    p.add_argument("--tuned", action="store_true", help="foreach Adam, set_to_none, the ensemble as batched products")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    o, u, b, lat = a.obs, a.act, a.batch, 2 * a.obs
    enc, dec = mlp(2 * o, [256, 256], 2 * lat), mlp(o + lat, [256, 256], o)
    value = mlp(o, [256, 256], 1)
    inverse = mlp(2 * o, [256, 256], u, nn.Tanh())
    reward = mlp(2 * o + u, [256, 256], 1)
    term = mlp(o, [256, 256], 1)
    if a.tuned:
        ensemble = StackedEnsemble(a.members, o + u, [200, 200, 200], 2 * o)
        forward_params = list(ensemble.parameters())
    else:
        members = [mlp(o + u, [200, 200, 200], 2 * o) for _ in range(a.members)]
        forward_params = [q for m in members for q in m.parameters()]

    def adam(params, lr):
        return torch.optim.Adam(params, lr=lr, foreach=True) if a.tuned else torch.optim.Adam(params, lr=lr)

    opt = {
        "cvae": adam(list(enc.parameters()) + list(dec.parameters()), lr=1e-3),
        "value": adam(value.parameters(), lr=3e-4),
        "inverse": adam(inverse.parameters(), lr=3e-4),
        "reward": adam(reward.parameters(), lr=3e-4),
        "termination": adam(term.parameters(), lr=3e-4),
        "forward": adam(forward_params, lr=1e-3),
    }

    def update(name, loss):
        opt[name].zero_grad(set_to_none=a.tuned)
        loss.backward()
        opt[name].step()

    def ensemble_loss(x, y):
        """x, y: (members, batch, ...); the mean over members of the Gaussian NLL."""
        out = ensemble(x) if a.tuned else torch.stack([m(xi) for m, xi in zip(members, x)])
        mu, raw = out[..., :o], out[..., o:]
        upper = 0.5 - F.softplus(0.5 - raw)
        ls = -5.0 + F.softplus(upper + 5.0)
        return (0.5 * ((y - mu) / ls.exp()) ** 2 + ls).mean()
    N = 100000
    S, A, S2 = torch.randn(N, o), torch.rand(N, u) * 2 - 1, torch.randn(N, o)
    R, D, G = torch.randn(N), (torch.rand(N) < 0.01).float(), torch.randn(N) * 10
    seconds = {k: 0.0 for k in opt}
    seconds["batches"] = 0.0

    def step():
        t = time.perf_counter()
        i = torch.randint(0, N, (b,))
        s, act, s2, r, d, g = S[i], A[i], S2[i], R[i], D[i], G[i]
        delta = s2 - s
        t1 = time.perf_counter(); seconds["batches"] += t1 - t; t = t1
        v = value(s).squeeze(1)
        adv = g - v
        w = torch.where(adv < 0, 0.3, 0.7)
        vn = value(s + torch.randn_like(s)).squeeze(1)
        loss = (w * adv ** 2).mean() + 0.1 * ((vn - g.min()) ** 2).mean()
        update("value", loss)
        t1 = time.perf_counter(); seconds["value"] += t1 - t; t = t1
        h = enc(torch.cat([s, delta], 1))
        mean, log_std = h[:, :lat], h[:, lat:].clamp(-4, 15)
        std = log_std.exp()
        z = mean + std * torch.randn_like(std)
        recon = dec(torch.cat([s, z], 1))
        kl = -0.5 * (1 + torch.log(std.pow(2)) - mean.pow(2) - std.pow(2)).mean()
        loss = F.mse_loss(recon, delta) + 0.5 * kl
        update("cvae", loss)
        t1 = time.perf_counter(); seconds["cvae"] += t1 - t; t = t1
        loss = F.mse_loss(inverse(torch.cat([s, s2], 1)), act)
        update("inverse", loss)
        t1 = time.perf_counter(); seconds["inverse"] += t1 - t; t = t1
        loss = F.mse_loss(reward(torch.cat([s, act, s2], 1)).squeeze(1), r)
        update("reward", loss)
        t1 = time.perf_counter(); seconds["reward"] += t1 - t; t = t1
        loss = F.binary_cross_entropy_with_logits(term(s2).squeeze(1), d)
        update("termination", loss)
        t1 = time.perf_counter(); seconds["termination"] += t1 - t; t = t1
        j = torch.randint(0, N, (a.members, b))  # one bootstrap batch per member
        x, y = torch.cat([S[j], A[j]], 2), S2[j] - S[j]
        t1 = time.perf_counter(); seconds["batches"] += t1 - t; t = t1
        update("forward", ensemble_loss(x, y))
        seconds["forward"] += time.perf_counter() - t

    for _ in range(20):
        step()
    for k in seconds:
        seconds[k] = 0.0
    start, steps = time.perf_counter(), 0
    while time.perf_counter() - start < a.seconds:
        step()
        steps += 1
    wall = time.perf_counter() - start
    print(json.dumps({"variant": "tuned" if a.tuned else "plain", "torch_version": torch.__version__, "threads": a.threads, "blas": blas_in_use(), "steps": steps,
                      "steps_per_s": steps / wall,
                      "model_steps_per_s": {k: steps / v for k, v in seconds.items() if v > 0 and k != "batches"}}))


if __name__ == "__main__":
    main()
