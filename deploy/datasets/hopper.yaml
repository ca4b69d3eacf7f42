# D4RL-style datasets for hopper, made from the repository's behaviour actors
# (deploy/behaviour/hopper/, SAC, seed 0) by hipode-collect. Generate with
#   deploy/make-datasets.sh [--task hopper] [--kind K] [--scale S]
# into data/<task>-<kind>[-x<scale>].hdf5. `steps` are transitions at scale 1 (D4RL's sizes);
# --scale multiplies every segment's steps. Segment keys are hipode-collect's --segment keys:
# policy (random | actor:<file>), steps, noise (std of Gaussian action noise, clipped to the
# control range), sample (1: sample the actor's tanh-Gaussian policy, as SAC explored), name.
# Paths are relative to the repository root. Measured returns: docs/datasets.md.
task: hopper
seed: 0                  # hipode-collect --seed (episode resets, policy and noise generators)
actor_hidden: [256, 256] # the actor files' hidden layers (hipode-collect --actor-hidden)

kinds:
  random:
    description: uniform random actions (D4RL hopper-random, 1M)
    segments:
      - {name: random, policy: random, steps: 1000000}

  medium:
    # The 180k actor, not the 160k one (the first to reach a third of expert): sampled it returns
    # about 1 350, near D4RL hopper-medium-v2's data (about 1 420, normalized 44); the 160k actor's
    # 968 left TD3+BC far below the references' range (docs/results.md section 4).
    description: the medium actor (180k steps, evaluated 1360), sampled (D4RL hopper-medium, 1M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/hopper/actor-s00180000.ckpt", steps: 1000000, sample: 1}

  medium-replay:
    description: >-
      rollouts of the checkpoint sequence up to medium (D4RL hopper-medium-replay, ~400k): random
      exploration, then the 120k actor with heavy, then light exploration noise, then the 160k
      actor (the first at a third of expert) sampled with a little noise. It stops short of the
      180k medium actor: it is the main job's embedded data, whose measured figures it keeps
    segments:
      - {name: random, policy: random, steps: 40000}
      - {name: weak, policy: "actor:deploy/behaviour/hopper/actor-s00120000.ckpt", steps: 120000, sample: 1, noise: 0.5}
      - {name: improving, policy: "actor:deploy/behaviour/hopper/actor-s00120000.ckpt", steps: 120000, sample: 1, noise: 0.2}
      - {name: medium, policy: "actor:deploy/behaviour/hopper/actor-s00160000.ckpt", steps: 120000, sample: 1, noise: 0.1}

  expert:
    description: the expert actor (280k steps, evaluated 3268), sampled (D4RL hopper-expert, 1M)
    segments:
      - {name: expert, policy: "actor:deploy/behaviour/hopper/actor-s00280000.ckpt", steps: 1000000, sample: 1}

  medium-expert:
    description: medium and expert concatenated (D4RL hopper-medium-expert, 2M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/hopper/actor-s00180000.ckpt", steps: 1000000, sample: 1}
      - {name: expert, policy: "actor:deploy/behaviour/hopper/actor-s00280000.ckpt", steps: 1000000, sample: 1}

# The embedded default of the main job (deploy/run.sh, deploy/pipelines/default.yaml):
# medium-replay at scale 0.2 = 80 000 transitions, data/hopper-medium-replay-x0.2.hdf5.
default:
  kind: medium-replay
  scale: 0.2
