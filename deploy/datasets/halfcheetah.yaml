# D4RL-style datasets for halfcheetah, made from the repository's behaviour actors
# (deploy/behaviour/halfcheetah/, SAC, seed 0) by hipode-collect. Generate with
#   deploy/make-datasets.sh --task halfcheetah [--kind K] [--scale S]
# into data/halfcheetah-<kind>[-x<scale>].hdf5. Keys as in hopper.yaml. Measured returns: docs/datasets.md.
# Actors are chosen by their sampled return (what the dataset gets), matched to D4RL's files:
# halfcheetah-medium-v2's data is about 4 770 (40.7 normalized).
task: halfcheetah
seed: 0
actor_hidden: [256, 256]

kinds:
  random:
    description: uniform random actions (D4RL halfcheetah-random, 1M)
    segments:
      - {name: random, policy: random, steps: 1000000}

  medium:
    description: the medium actor (90k steps, evaluated 5340, sampled about 4 640), sampled (D4RL halfcheetah-medium, 1M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/halfcheetah/actor-s00090000.ckpt", steps: 1000000, sample: 1}

  medium-replay:
    description: >-
      rollouts of the checkpoint sequence up to medium (D4RL halfcheetah-medium-replay, ~200k): random
      exploration, the 40k actor with heavy noise, the 60k actor with light noise, the 90k medium actor
      with a little noise
    segments:
      - {name: random, policy: random, steps: 20000}
      - {name: weak, policy: "actor:deploy/behaviour/halfcheetah/actor-s00040000.ckpt", steps: 60000, sample: 1, noise: 0.5}
      - {name: improving, policy: "actor:deploy/behaviour/halfcheetah/actor-s00060000.ckpt", steps: 60000, sample: 1, noise: 0.2}
      - {name: medium, policy: "actor:deploy/behaviour/halfcheetah/actor-s00090000.ckpt", steps: 60000, sample: 1, noise: 0.1}

  expert:
    description: the expert actor (1M steps, the best evaluation, 11290; sampled about 10 840), sampled (D4RL halfcheetah-expert, 1M)
    segments:
      - {name: expert, policy: "actor:deploy/behaviour/halfcheetah/actor-s01000000.ckpt", steps: 1000000, sample: 1}

  medium-expert:
    description: medium and expert concatenated (D4RL halfcheetah-medium-expert, 2M)
    segments:
      - {name: medium, policy: "actor:deploy/behaviour/halfcheetah/actor-s00090000.ckpt", steps: 1000000, sample: 1}
      - {name: expert, policy: "actor:deploy/behaviour/halfcheetah/actor-s01000000.ckpt", steps: 1000000, sample: 1}
