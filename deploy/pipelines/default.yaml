# DRAFT (the lead finishes it when hipode-augment and hipode-learn land): the main job on its
# embedded default dataset. Run:  build/bin/hipode-launch deploy/pipelines/default.yaml
# Schema: deploy/README.md. Relative paths are relative to the working directory (the
# repository root for deploy/run.sh).
name: default
domain: 7
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 0            # seconds for the whole run; 0: none (hipode-launch --timeout overrides)
grace: 15             # SIGTERM -> SIGKILL when stopping
progress_every: 5

vars:
  real_readers: 5     # readers of stream 'real': 2 augmenter shards + 3 learners

dataset:
  # hopper medium-replay-like, 80 000 transitions (deploy/datasets/hopper.yaml, default).
  path: data/hopper-medium-replay-x0.2.hdf5
  make: [deploy/make-datasets.sh, --default]

stages:
  - name: augment/shard0
    role: augmenter
    exe: hipode-augment
    vendor: fastdds
    args: [--shard, "0", --shards, "2", --stream, real, --out-stream, synthetic,
           --run-dir, "${run_dir}/augment/shard0", --json]

  - name: augment/shard1
    role: augmenter
    exe: hipode-augment
    vendor: cyclone
    args: [--shard, "1", --shards, "2", --stream, real, --out-stream, synthetic,
           --run-dir, "${run_dir}/augment/shard1", --json]

  - name: learn/td3bc-real
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--algo, td3bc, --run-dir, "${run_dir}/learn/td3bc-real", --json]

  - name: learn/td3bc-synthetic
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--algo, td3bc, --synthetic-stream, synthetic,
           --run-dir, "${run_dir}/learn/td3bc-synthetic", --json]

  - name: learn/iql-synthetic
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--algo, iql, --synthetic-stream, synthetic,
           --run-dir, "${run_dir}/learn/iql-synthetic", --json]

  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    # once every reader of 'real' printed a stdout line "ready" (or published status Running on
    # hipode/status with its component name = the stage name, or its own pid)
    after: [augment/shard0, augment/shard1, learn/td3bc-real, learn/td3bc-synthetic, learn/iql-synthetic]
    args: ["${dataset}", --stream, real, --wait-readers, "${real_readers}", --expect-readers, "${real_readers}", --json]
