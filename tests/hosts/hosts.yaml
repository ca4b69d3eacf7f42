# The pipeline over three hosts, for tests/hosts/hosts_test.sh: a random hopper dataset, the
# producer and augmenter shard 0 on h1, shard 1 and a learner on h2, a learner on h3; both learners
# mix the synthetic stream, so every stream crosses a link. One hipode-launch per host (--host),
# unicast discovery between the hosts' addresses (network: peers, no multicast). The test sets
# the vendors and the domain with --set.
name: hosts
domain: 214
network: peers
hosts:
  h1: 10.214.0.1
  h2: 10.214.0.2
  h3: 10.214.0.3
host_timeout: 60
status_vendor: fastdds
timeout: 240
grace: 5
progress_every: 10
vars:
  transitions: 2000
  augment_steps: 200
  small: "64,64"
dataset:
  path: ${run_dir}/hopper-random.hdf5
  make: [hipode-collect, --task, hopper, --steps, "${transitions}", --seed, "5", --no-infos, --out, "${run_dir}/hopper-random.hdf5"]
stages:
  - name: augment/shard0
    host: h1
    role: augmenter
    exe: hipode-augment
    vendor: fastdds
    args: [--name, "${stage}", --shard, "0", --shards, "2", --train-steps, "${augment_steps}", --cvae-hidden, "${small}",
           --value-hidden, "${small}", --inverse-hidden, "${small}", --forward-hidden, "${small}", --forward-members, "2",
           --writer-timeout, "40", --expect-readers, "2", --linger, "150",
           --out-file, "${run_dir}/synthetic-shard0.hdf5", --run-dir, "${run_dir}/augment/shard0", --json]
  - name: augment/shard1
    host: h2
    role: augmenter
    exe: hipode-augment
    vendor: cyclone
    args: [--name, "${stage}", --shard, "1", --shards, "2", --train-steps, "${augment_steps}", --cvae-hidden, "${small}",
           --value-hidden, "${small}", --inverse-hidden, "${small}", --forward-hidden, "${small}", --forward-members, "2",
           --writer-timeout, "40", --expect-readers, "2", --linger, "150",
           --out-file, "${run_dir}/synthetic-shard1.hdf5", --run-dir, "${run_dir}/augment/shard1", --json]
  - name: learn/a
    host: h2
    role: consumer
    exe: hipode-learn
    vendor: fastdds
    args: [--name, "${stage}", --algo, td3bc, --synthetic-stream, synthetic, --min-synthetic, "100000000",
           --writer-timeout, "40", --timeout, "200", --steps, "200", --eval-every, "200", --eval-episodes, "1",
           --run-dir, "${run_dir}/learn/a", --json]
  - name: learn/b
    host: h3
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    args: [--name, "${stage}", --algo, iql, --synthetic-stream, synthetic, --min-synthetic, "100000000",
           --writer-timeout, "40", --timeout, "200", --steps, "200", --eval-every, "200", --eval-episodes, "1",
           --run-dir, "${run_dir}/learn/b", --json]
  - name: produce
    host: h1
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [augment/shard0, augment/shard1, learn/a, learn/b]
    args: ["${dataset}", --stream, real, --wait-readers, "4", --expect-readers, "4",
           --linger, "150", --json]
