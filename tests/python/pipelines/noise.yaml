# A Python generator stage in a pipeline, for tests/python/test_stages.py: a random hopper dataset,
# hipode-produce, augmenters/python/noise_augmenter.py (exe python3, its script first), two
# hipode-learn (TD3+BC on real data only and on real + the Python stage's synthetic stream) and the
# PyTorch TD3+BC learner stage (consumers/python/td3bc_learner.py) on real + synthetic.
name: noise
domain: 138
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 240
grace: 5
progress_every: 5
vars:
  source_dir: .            # the repository root (the test sets it)
dataset:
  path: ${run_dir}/hopper-random.hdf5
  make: [hipode-collect, --task, hopper, --steps, "3000", --seed, "5", --no-infos, --out, "${run_dir}/hopper-random.hdf5"]
stages:
  - name: augment/noise
    role: augmenter
    exe: /usr/bin/python3
    script: ${source_dir}/augmenters/python/noise_augmenter.py
    vendor: cyclone
    env: {PYTHONPATH: "${bin_dir}/../python"}   # the hipode package of this build
    args: [--name, "${stage}", --amount, "0.5", --sigma, "0.01", --seed, "3", --expect-readers, "2", --linger, "120"]
  - name: learn/real
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --steps, "200", --eval-every, "100", --eval-episodes, "2",
           --run-dir, "${run_dir}/learn/real", --json]
  - name: learn/noise
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --synthetic-stream, synthetic, --min-synthetic, "100000000",
           --timeout, "180", --steps, "200", --eval-every, "100", --eval-episodes, "2",
           --run-dir, "${run_dir}/learn/noise", --json]
  - name: learn/torch
    role: consumer
    exe: /usr/bin/python3
    script: ${source_dir}/consumers/python/td3bc_learner.py
    vendor: cyclone
    env: {PYTHONPATH: "${bin_dir}/../python"}
    args: [--name, "${stage}", --synthetic-stream, synthetic, --steps, "200", --eval-every, "100", --eval-episodes, "2",
           --hidden, "64", --run-dir, "${run_dir}/learn/torch"]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [augment/noise, learn/real, learn/noise, learn/torch]
    args: ["${dataset}", --name, "${stage}", --stream, real, --wait-readers, "4", --expect-readers, "4", --linger, "120", --json]
