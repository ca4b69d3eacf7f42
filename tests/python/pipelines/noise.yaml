# A Python generator stage in a pipeline, for tests/python/test_stages.py: a random hopper dataset,
# hipode-produce, augmenters/python/noise_augmenter.py (exe python3, its script first), and two
# hipode-learn: TD3+BC on real data only and on real + the Python stage's synthetic stream.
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
    args: [--name, "${stage}", --amount, "0.5", --sigma, "0.01", --seed, "3", --expect-readers, "1", --linger, "120"]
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
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [augment/noise, learn/real, learn/noise]
    args: ["${dataset}", --name, "${stage}", --stream, real, --wait-readers, "3", --expect-readers, "3", --linger, "120", --json]
