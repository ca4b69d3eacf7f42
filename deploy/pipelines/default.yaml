# The main job (deploy/run.sh) on its embedded default: a hopper medium-replay-like dataset made
# from the repository's behaviour actors, one producer, two HIPODE augmenter shards (one per DDS
# vendor) and three learners: TD3+BC on real data only, TD3+BC and IQL on real + synthetic.
# Budgets fit a 2-core machine in about 4 minutes (212-221 s measured, docs/results.md).
# Run:  build/bin/hipode-launch deploy/pipelines/default.yaml      Schema: deploy/README.md.
# Relative paths are relative to the working directory (the repository root for deploy/run.sh).
name: default
domain: 7
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 1800         # seconds for the whole run (hipode-launch --timeout overrides)
grace: 15             # SIGTERM -> SIGKILL when stopping
progress_every: 10

vars:
  real_readers: 5       # readers of stream 'real': 2 augmenter shards + 3 learners
  synthetic_readers: 2  # readers of stream 'synthetic': the two learners that mix it in
  augment_steps: 4000   # gradient steps of every HIPODE model, per shard
  learn_steps: 30000    # gradient steps per learner
  eval_every: 5000      # 10 deterministic episodes each time (and after the last step)
  seed: 0

dataset:
  # hopper medium-replay-like, 80 000 transitions (deploy/datasets/hopper.yaml, default).
  path: data/hopper-medium-replay-x0.2.hdf5
  make: [deploy/make-datasets.sh, --task, hopper, --default]

stages:
  - name: augment/shard0
    role: augmenter
    exe: hipode-augment
    vendor: fastdds
    args: [--name, "${stage}", --shard, "0", --shards, "2", --stream, real, --out-stream, synthetic,
           --train-steps, "${augment_steps}", --seed, "${seed}", --expect-readers, "${synthetic_readers}",
           --linger, "600", --run-dir, "${run_dir}/augment/shard0", --json]

  - name: augment/shard1
    role: augmenter
    exe: hipode-augment
    vendor: cyclone
    args: [--name, "${stage}", --shard, "1", --shards, "2", --stream, real, --out-stream, synthetic,
           --train-steps, "${augment_steps}", --seed, "${seed}", --expect-readers, "${synthetic_readers}",
           --linger, "600", --run-dir, "${run_dir}/augment/shard1", --json]

  - name: learn/td3bc-real
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --steps, "${learn_steps}", --eval-every, "${eval_every}",
           --seed, "${seed}", --run-dir, "${run_dir}/learn/td3bc-real", --json]

  - name: learn/td3bc-hipode
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    # waits until both shards' synthetic streams are complete (--min-synthetic larger than any)
    args: [--name, "${stage}", --algo, td3bc, --synthetic-stream, synthetic, --synthetic-share, "0.1",
           --min-synthetic, "100000000", --timeout, "1500", --steps, "${learn_steps}",
           --eval-every, "${eval_every}", --seed, "${seed}", --run-dir, "${run_dir}/learn/td3bc-hipode", --json]

  - name: learn/iql-hipode
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, iql, --synthetic-stream, synthetic, --synthetic-share, "0.1",
           --min-synthetic, "100000000", --timeout, "1500", --steps, "${learn_steps}",
           --eval-every, "${eval_every}", --seed, "${seed}", --run-dir, "${run_dir}/learn/iql-hipode", --json]

  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    # once every reader of 'real' printed "ready"
    after: [augment/shard0, augment/shard1, learn/td3bc-real, learn/td3bc-hipode, learn/iql-hipode]
    args: ["${dataset}", --name, "${stage}", --stream, real, --wait-readers, "${real_readers}", --expect-readers,
           "${real_readers}", --linger, "600", --json]
