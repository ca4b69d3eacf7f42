# D4RL-style datasets for walker2d, made from the repository's behaviour actors
# (deploy/behaviour/walker2d/, SAC, seed 0) by hipode-collect. Generate with
#   deploy/make-datasets.sh --task walker2d [--kind K] [--scale S]
# into data/walker2d-<kind>[-x<scale>].hdf5. Keys as in hopper.yaml. Measured returns: docs/datasets.md.
# Actors are chosen by their sampled return (what the dataset gets), matched to D4RL's files:
# walker2d-medium-v2's data is about 2 850 (62.1 normalized).
task: walker2d
seed: 0
actor_hidden: [256, 256]

kinds:
  random:
    description: uniform random actions (D4RL walker2d-random, 1M)
    segments:
      - {name: random, policy: random, steps: 1000000}

  medium:
    description: the medium actor (310k steps, evaluated 2929, sampled about 2 860), sampled (D4RL walker2d-medium, 1M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/walker2d/actor-s00310000.ckpt", steps: 1000000, sample: 1}

  medium-replay:
    description: >-
      rollouts of the checkpoint sequence up to medium (D4RL walker2d-medium-replay, ~300k): random
      exploration, the 100k actor with heavy noise, the 240k actor with light noise, the 310k medium actor
      with a little noise
    segments:
      - {name: random, policy: random, steps: 30000}
      - {name: weak, policy: "actor:deploy/behaviour/walker2d/actor-s00100000.ckpt", steps: 90000, sample: 1, noise: 0.5}
      - {name: improving, policy: "actor:deploy/behaviour/walker2d/actor-s00240000.ckpt", steps: 90000, sample: 1, noise: 0.2}
      - {name: medium, policy: "actor:deploy/behaviour/walker2d/actor-s00310000.ckpt", steps: 90000, sample: 1, noise: 0.1}

  expert:
    description: the expert actor (825k steps, the best evaluation, 4069; sampled about 4 000), sampled (D4RL walker2d-expert, 1M)
    segments:
      - {name: expert, policy: "actor:deploy/behaviour/walker2d/actor-s00825000.ckpt", steps: 1000000, sample: 1}

  medium-expert:
    description: medium and expert concatenated (D4RL walker2d-medium-expert, 2M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/walker2d/actor-s00310000.ckpt", steps: 1000000, sample: 1}
      - {name: expert, policy: "actor:deploy/behaviour/walker2d/actor-s00825000.ckpt", steps: 1000000, sample: 1}
