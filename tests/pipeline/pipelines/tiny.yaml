# The whole pipeline at test size, for tests/pipeline/launch_test.cpp (WholePipeline.*): a random
# hopper dataset, one producer, two augmenter shards (Fast DDS, Cyclone DDS) with small models,
# a real-only learner, a learner on real + synthetic, and a late learner that starts only after
# the first one has finished (so both streams were published long before it joined).
name: tiny
domain: 210
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 150
grace: 5
progress_every: 2
vars:
  transitions: 3000
  augment_steps: 200
  augment_checkpoint: 2000  # hipode-augment's default; the restart test checkpoints more often
  real_readers: 5           # complete readers hipode-produce waits for (a restarted shard is one more)
  augment_batch: 256        # synthetic transitions per batch, and batches per second (0: no limit): the
  publish_rate: 0           # restart tests stretch the publishing out to kill a shard in the middle of it
  small: "64,64"
dataset:
  path: ${run_dir}/hopper-random.hdf5
  make: [hipode-collect, --task, hopper, --steps, "${transitions}", --seed, "5", --no-infos, --out, "${run_dir}/hopper-random.hdf5"]
stages:
  - name: augment/shard0
    role: augmenter
    exe: hipode-augment
    vendor: fastdds
    args: [--name, "${stage}", --shard, "0", --shards, "2", --train-steps, "${augment_steps}", --cvae-hidden, "${small}",
           --value-hidden, "${small}", --inverse-hidden, "${small}", --forward-hidden, "${small}", --forward-members, "2",
           --checkpoint-every, "${augment_checkpoint}", --expect-readers, "2", --linger, "60",
           --batch, "${augment_batch}", --publish-rate, "${publish_rate}",
           --run-dir, "${run_dir}/augment/shard0", --json]
  - name: augment/shard1
    role: augmenter
    exe: hipode-augment
    vendor: cyclone
    args: [--name, "${stage}", --shard, "1", --shards, "2", --train-steps, "${augment_steps}", --cvae-hidden, "${small}",
           --value-hidden, "${small}", --inverse-hidden, "${small}", --forward-hidden, "${small}", --forward-members, "2",
           --checkpoint-every, "${augment_checkpoint}", --expect-readers, "2", --linger, "60",
           --batch, "${augment_batch}", --publish-rate, "${publish_rate}",
           --run-dir, "${run_dir}/augment/shard1", --json]
  - name: learn/td3bc-real
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, td3bc, --steps, "200", --eval-every, "100", --eval-episodes, "2",
           --run-dir, "${run_dir}/learn/td3bc-real", --json]
  - name: learn/td3bc-hipode
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --synthetic-stream, synthetic, --min-synthetic, "100000000",
           --timeout, "120", --steps, "200", --eval-every, "100", --eval-episodes, "2",
           --run-dir, "${run_dir}/learn/td3bc-hipode", --json]
  - name: learn/late
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    after: ["learn/td3bc-real:done"]
    args: [--name, "${stage}", --algo, iql, --synthetic-stream, synthetic, --min-synthetic, "100000000",
           --timeout, "120", --steps, "100", --eval-every, "100", --eval-episodes, "2",
           --run-dir, "${run_dir}/learn/late", --json]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [augment/shard0, augment/shard1, learn/td3bc-real, learn/td3bc-hipode]
    # 5 readers of 'real' in the end; the late one joins after the producer has published
    args: ["${dataset}", --name, "${stage}", --stream, real, --wait-readers, "4", --expect-readers, "${real_readers}", --linger,
           "90", --json]
