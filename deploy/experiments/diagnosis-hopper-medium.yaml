# The held-out diagnosis of the evidence experiment (issue 17, item 8): should HIPODE not beat real
# only and NoV in deploy/experiments/evidence.yaml, which of its levers moves the gain, measured on
# hopper-medium alone, a dataset evidence.yaml does not report. Written down before evidence.yaml
# answers; nothing here is picked from its scores, and a setting this finds is tried on evidence's
# datasets only as a new condition, reported apart from the fixed protocol's answer.
# Run:  build/bin/hipode-experiment run deploy/experiments/diagnosis-hopper-medium.yaml --jobs 2
# The synthetic share, the amount and the models' steps (share 0.05, 0.1, 0.3, 0.5; amount 0.25,
# 0.5, 1; model steps 20k, 40k) were planned as experiments of their own names, each with its own
# real-only runs. On 2026-12-24, before any of them ran, they became conditions here (a condition's
# own budget, experiments/README.md): the same runs with one real-only control, 30 learner runs
# and 4 synthetic files less. The levers of the learner alone learn from hipode's file.
# The report's fidelity table (state error against MuJoCo, false and missed terminals) and value
# lift sit beside the scores.
name: diagnosis-hopper-medium

datasets:
  - hopper-medium

conditions:
  real: {}
  hipode: {augment: []}                                      # the defaults
  nov: {augment: [--selection, random]}                      # without the value net
  task-rt: {augment: [--reward, task, --termination, task]}  # the task's reward and health rule
  no-forward: {augment: [--no-forward-check]}                # without the forward check
  k4: {augment: [--candidates, "4"]}                         # K, the candidates per state
  k20: {augment: [--candidates, "20"]}
  clip1: {augment: [--prior-clip, "1.0"]}                    # wider CVAE samples (default 0.5)
  horizon3: {augment: [--horizon, "3"]}                      # three-step rollouts from data states
  repeat: {augment: [--method, repeat]}                      # baselines: the data's own transitions
  state-noise: {augment: [--method, state-noise]}            #   and noisy copies of them
  share0.05: {synthetic_from: hipode, synthetic_share: 0.05}  # the share of every batch (default 0.1)
  share0.3: {synthetic_from: hipode, synthetic_share: 0.3}
  share0.5: {synthetic_from: hipode, synthetic_share: 0.5}
  amount0.25: {synthetic_from: hipode, synthetic_amount: 0.25}   # synthetic per real (default 0.5)
  amount1: {augment: [--per-state, "2"], synthetic_amount: 1.0}  #   (one per state keeps about 0.89)
  steps40k: {augment: [], augment_steps: 40000}                # the models' steps (default 20000)

learners:
  td3bc: {algo: td3bc}

# Sixteen levers against real only and fifteen against hipode, on one dataset: one family, so a
# lever is called a gain or a loss only after Holm's correction for all the others. Added
# 2026-12-24, before any lever's learner had run (only real only's seed 0 had).
holm_family: contrasts

# Condition by condition from 2026-12-25 (seed 0 of real, hipode, nov, task-rt, no-forward and k4
# was in): each finished condition is then a whole contrast, and a new machine remakes only the
# synthetic files of the conditions it reaches (seed by seed, every one of the twelve before any run).
# No record depends on the order.
order: conditions

seeds: [0, 1, 2, 3, 4]
augment_seeds: [0]

budget:                         # evidence.yaml's
  learn_steps: 200000
  eval_every: 10000
  eval_episodes: 10
  synthetic_share: 0.1
  synthetic_amount: 0.5
  augment_steps: 20000
