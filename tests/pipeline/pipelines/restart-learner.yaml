# A learner that restarts on failure, for hipode-launch's tests (tests/pipeline/launch_test.cpp):
# the test SIGKILLs it mid-training; the launcher starts it again, it takes the whole stream again
# (the producer waits for two complete readers: both incarnations) and resumes from its checkpoint.
name: restart-learner
domain: 199
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 180
grace: 5
progress_every: 2
vars:
  transitions: 5000
  steps: 2000
dataset:
  path: ${run_dir}/hopper-random.hdf5
  make: [hipode-collect, --task, hopper, --steps, "${transitions}", --seed, "3", --no-infos, --out, "${run_dir}/hopper-random.hdf5"]
stages:
  - name: learn
    role: consumer
    exe: hipode-learn
    vendor: cyclone
    restart: {when: on-failure, tries: 2, backoff: 0.5}
    args: [--name, "${stage}", --algo, td3bc, --steps, "${steps}", --eval-every, "250", --eval-episodes, "1",
           --checkpoint-every, "100", --timeout, "60", --run-dir, "${run_dir}/learn", --json]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [learn]
    args: ["${dataset}", --stream, real, --wait-readers, "1", --expect-readers, "${readers}", --linger, "90", --json]
