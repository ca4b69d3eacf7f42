# TD3+BC on the hopper medium-like dataset (1M transitions of the 180k-step SAC actor, sampled;
# deploy/datasets/hopper.yaml), three seeds at once on real data only: the reference check of
# issue 3 (CORL's TD3+BC reports ~60 on D4RL hopper-medium-v2 at 1M steps). About 25 minutes on
# 2 cores at the default 300 000 steps (--set steps=1000000 for CORL's budget).
# Run:  build/bin/hipode-launch deploy/pipelines/td3bc-hopper-medium.yaml
name: td3bc-hopper-medium
domain: 8
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 0
grace: 15
progress_every: 60

vars:
  steps: 300000
  eval_every: 10000

dataset:
  path: data/hopper-medium.hdf5
  make: [deploy/make-datasets.sh, --task, hopper, --kind, medium]

stages:
  - name: learn/td3bc-seed0
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --seed, "0", --steps, "${steps}", --eval-every, "${eval_every}",
           --run-dir, "${run_dir}/learn/td3bc-seed0", --json]
  - name: learn/td3bc-seed1
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --seed, "1", --steps, "${steps}", --eval-every, "${eval_every}",
           --run-dir, "${run_dir}/learn/td3bc-seed1", --json]
  - name: learn/td3bc-seed2
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --seed, "2", --steps, "${steps}", --eval-every, "${eval_every}",
           --run-dir, "${run_dir}/learn/td3bc-seed2", --json]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [learn/td3bc-seed0, learn/td3bc-seed1, learn/td3bc-seed2]
    args: ["${dataset}", --stream, real, --wait-readers, "3", --expect-readers, "3", --json]
