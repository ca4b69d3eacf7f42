# The PyTorch TD3+BC (consumers/python/td3bc_learner.py, CORL's) against hipode-learn's TD3+BC at the
# level of scores: both train on the same real stream (the main job's hopper medium-replay file, 80 000
# rows) with the same hyperparameters and seeds 0-2, and evaluate the same episodes (episode i of seed s
# resets with evaluation_seed(s, i)). Different code draws different batches, so the two cannot agree
# bit for bit; their scores should agree within the seeds' spread. tests/python/cross_check.py runs this
# description and tests that (Welch); its figures are in docs/results.md.
# About 17 minutes on 2 cores at the default 10 000 steps (PyTorch is the slow side: 3 times hipode-learn's time).
# Run:  /usr/bin/python3 tests/python/cross_check.py        (or build/bin/hipode-launch <this file>)
name: torch-cross-check
domain: 9
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 0
grace: 15
progress_every: 60

vars:
  steps: 10000
  eval_every: 2000
  eval_episodes: 10
  source_dir: .            # the repository root, for the Python stages' script

dataset:
  path: data/hopper-medium-replay-x0.2.hdf5
  make: [deploy/make-datasets.sh, --default]

stages:
  - name: learn/cpp-s0
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --seed, "0", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/cpp-s0", --json]
  - name: learn/cpp-s1
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --seed, "1", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/cpp-s1", --json]
  - name: learn/cpp-s2
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --seed, "2", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/cpp-s2", --json]
  - name: learn/torch-s0
    role: consumer
    exe: /usr/bin/python3
    script: ${source_dir}/consumers/python/td3bc_learner.py
    vendor: fastdds
    env: {PYTHONPATH: "${bin_dir}/../python"}   # the hipode package of this build
    args: [--name, "${stage}", --seed, "0", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/torch-s0"]
  - name: learn/torch-s1
    role: consumer
    exe: /usr/bin/python3
    script: ${source_dir}/consumers/python/td3bc_learner.py
    vendor: cyclone
    env: {PYTHONPATH: "${bin_dir}/../python"}   # the hipode package of this build
    args: [--name, "${stage}", --seed, "1", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/torch-s1"]
  - name: learn/torch-s2
    role: consumer
    exe: /usr/bin/python3
    script: ${source_dir}/consumers/python/td3bc_learner.py
    vendor: fastdds
    env: {PYTHONPATH: "${bin_dir}/../python"}   # the hipode package of this build
    args: [--name, "${stage}", --seed, "2", --steps, "${steps}", --eval-every, "${eval_every}",
           --eval-episodes, "${eval_episodes}", --run-dir, "${run_dir}/learn/torch-s2"]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [learn/cpp-s0, learn/cpp-s1, learn/cpp-s2, learn/torch-s0, learn/torch-s1, learn/torch-s2]
    args: ["${dataset}", --name, "${stage}", --stream, real, --wait-readers, "6", --expect-readers, "6",
           --linger, "60", --json]
