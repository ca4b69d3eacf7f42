# The evidence experiment (issue: does HIPODE's synthetic data make offline learners better?).
# Run:  build/bin/hipode-experiment run deploy/experiments/evidence.yaml --jobs 2
#       build/bin/hipode-experiment status deploy/experiments/evidence.yaml
#       build/bin/hipode-experiment report deploy/experiments/evidence.yaml
# Schema: experiments/README.md. Records of finished runs land in results/evidence/ (committed);
# datasets, synthetic files, run folders and checkpoints in work/evidence/ (ignored, remade on demand).
name: evidence

# D4RL-style datasets at D4RL's sizes, made from deploy/datasets/<task>.yaml when missing.
# Listed in the order they are run: every condition and seed of one dataset before the next.
# hopper-medium is the held-out tuning dataset: it is NOT part of this experiment.
datasets:
  - hopper-medium-replay
  - walker2d-medium-replay
  - halfcheetah-medium-replay
  - hopper-random
  - walker2d-random
  - halfcheetah-random

# What each augmented condition adds to the real data; every augmented condition gets the same
# synthetic share per batch and the same amount of synthetic transitions (budget below).
conditions:
  real: {}                                       # real data only
  hipode: {augment: []}                          # HIPODE, augmenter defaults
  nov: {augment: [--selection, random]}          # a random candidate instead of argmax V
  # The issue's data-only baselines, pre-registered to run after the required grid (docs/evidence.md,
  # "The question"), added 2026-12-25 once it was whole, before the more seeds: the held-out Repeat
  # gained as much as HIPODE, so these say whether the grid's gains need synthetic rows at all.
  # They change no record and no contrast of the answer (each contrast is Holm-corrected on its own).
  repeat: {augment: [--method, repeat]}          # the data's own transitions in the synthetic slots
  state-noise: {augment: [--method, state-noise]}  # the same rows, Gaussian noise on s and s'

learners:
  td3bc: {algo: td3bc}                           # all datasets
  iql: {algo: iql, datasets: [hopper-medium-replay, walker2d-medium-replay, halfcheetah-medium-replay]}

seeds: [0, 1, 2, 3, 4]          # learner seeds, the same in every condition (paired comparisons)
augment_seeds: [0]              # synthetic data made once per condition and augmenter seed;
                                # learner seed s uses augment_seeds[s % count]

budget:
  learn_steps: 200000
  eval_every: 10000
  eval_episodes: 10
  synthetic_share: 0.1          # synthetic samples per batch (HIPODE: "a low synthetic portion")
  synthetic_amount: 0.5         # synthetic transitions per real one, the same for every condition
  augment_steps: 20000          # gradient steps of every augmenter model

# More seeds (docs/evidence.md, "Statistics"): seeds 5-9 for every condition of each (learner,
# dataset) whose 5-seed HIPODE - real CI (the bootstrap's or the t interval) contains 0, written
# in as each block answers. They run after the required grid; the report gives them apart, as a
# second look, and leaves the 5-seed answer as it is. Their synthetic files are new ones (augmenter
# seed 1; added 2026-12-24 before any of them ran): the first seeds compare one file per condition,
# so a second look on other files tests the method rather than those files.
#   hopper-medium-replay IQL: [-4.3, +6.4], t [-7.8, +9.8]
#   walker2d-medium-replay TD3+BC: [-7.2, +0.0], t [-9.1, +2.0]
#   walker2d-medium-replay IQL: [-26.4, +11.1], t [-34.5, +21.6]
#   halfcheetah-medium-replay TD3+BC: [-0.6, +0.3], t [-0.9, +0.6]
#   halfcheetah-medium-replay IQL: [-0.6, +0.4], t [-0.9, +0.6]
#   hopper-random TD3+BC: [-3.9, +7.8], t [-6.6, +11.9] (2026-12-24, its real and HIPODE seeds in;
#   NoV's do not enter the rule)
#   walker2d-random TD3+BC: [-1.6, +1.6], t [-2.4, +2.9] (2026-12-24, 21:50, its block whole)
# The more seeds were decided for the answer's three conditions, before the baselines were added:
# they run those alone (`conditions`, 2026-12-25, before any more seed ran).
more_seeds:
  seeds: [5, 6, 7, 8, 9]
  augment_seeds: [1]
  conditions: [real, hipode, nov]
  cells:                        # in run order: walker2d's HIPODE - NoV loss first (one file or the method?)
    - {learner: td3bc, dataset: walker2d-medium-replay}
    - {learner: iql, dataset: hopper-medium-replay}
    - {learner: iql, dataset: walker2d-medium-replay}
    - {learner: td3bc, dataset: halfcheetah-medium-replay}
    - {learner: iql, dataset: halfcheetah-medium-replay}
    - {learner: td3bc, dataset: hopper-random}
    - {learner: td3bc, dataset: walker2d-random}

# The issue's goal, fixed before any result; `report` checks it for every learner ("The goal,
# checked"): the pooled paired gain of HIPODE over real only (mean of the last 5 evaluations) at
# least 3 normalized points, its 95% CI above 0 on at least half of the datasets, no significant
# loss on any, and HIPODE above NoV.
goal:
  treatment: hipode
  control: real
  mean_gain: 3
  ci_above_zero: 0.5
  no_significant_loss: true
  above: [nov]
