# A seed of fuzz_experiment_yaml: every key of the schema (experiments/README.md) once, so the
# fuzzer starts from each branch of the parser, more_seeds among them.
name: every-key
datasets: [hopper-medium-replay, walker2d-random]
dataset_scale: 0.005
conditions:
  real: {}
  hipode: {augment: []}
  nov: {augment: [--selection, random]}
  share: {synthetic_from: hipode, synthetic_share: 0.3, synthetic_amount: 0.25}
  steps: {augment: [], augment_steps: 200}
learners:
  td3bc: {algo: td3bc}
  iql: {algo: iql, args: [--iql-beta, "3"], datasets: [hopper-medium-replay]}
seeds: [0, 1]
augment_seeds: [0, 1]
budget: {learn_steps: 1000, eval_every: 500, eval_episodes: 2, synthetic_share: 0.1, synthetic_amount: 0.5,
         augment_steps: 100}
goal: {treatment: hipode, control: real, mean_gain: 3, ci_above_zero: 0.5, no_significant_loss: true, above: [nov]}
more_seeds:
  seeds: [5, 6]
  cells: [{learner: iql, dataset: hopper-medium-replay}, {learner: td3bc, dataset: walker2d-random}]
  augment_seeds: [2]
holm_family: contrasts
order: conditions
data_dir: data
work_dir: work
results_dir: results
