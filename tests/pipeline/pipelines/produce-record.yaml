# A small pipeline of stages that exist now, for hipode-launch's tests (tests/pipeline/launch_test.cpp):
# one producer on Fast DDS, two recorders on Cyclone DDS; the dataset is made by hipode-collect.
name: produce-record
domain: 180
network: loopback
run_root: runs
status_vendor: cyclone
timeout: 120
grace: 5
progress_every: 2
vars:
  transitions: 3000
  record_timeout: 60
dataset:
  path: ${run_dir}/hopper-random.hdf5
  make: [hipode-collect, --task, hopper, --steps, "${transitions}", --seed, "3", --no-infos, --out, "${run_dir}/hopper-random.hdf5"]
stages:
  - name: record/a
    role: consumer
    exe: hipode-record
    vendor: cyclone
    args: [--stream, real, --name, "${stage}", --out, "${run_dir}/record-a.hdf5", --timeout, "${record_timeout}", --json]
  - name: record/b
    role: consumer
    exe: hipode-record
    vendor: cyclone
    args: [--stream, real, --name, "${stage}", --out, "${run_dir}/record-b.hdf5", --timeout, "${record_timeout}", --json]
  - name: produce
    role: producer
    exe: hipode-produce
    vendor: fastdds
    after: [record/a, record/b]
    args: ["${dataset}", --stream, real, --wait-readers, "2", --expect-readers, "2", --json]
