# hipode QoS profiles for Cyclone DDS 0.10 (which has no QoS profile files of
# its own; common/bus/qos.cpp reads this one). Keep equivalent to fastdds.xml:
# tests/bus/bus_test.cpp (Qos.*) compares every profile, writer and reader side.
# Transient-local writers keep `max_samples_per_instance` (KEEP_ALL) or `depth`
# (KEEP_LAST) samples per instance for late joiners: Cyclone's own default is 1.
# `hold_ms` (writers, Cyclone only: Fast DDS has no write batching) lets a sample wait that long
# for the next ones to share its packet, as ddsperf batches its writes (docs/bus.md, "Throughput").
profiles:
  stream_data:        # transition batches: flow control + a late-joiner window
    writer: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_all, max_samples: 512, max_instances: 1, max_samples_per_instance: 512,
             hold_ms: 5}
    reader: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_all, max_samples: 4096, max_instances: 1, max_samples_per_instance: 4096}
  stream_control:     # descriptions and end-of-stream records, one per key
    writer: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_last, depth: 1, max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
    reader: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_last, depth: 1, max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
  stream_feedback:    # replay requests and completion notices, the latest few per writer and reader:
                      # each is repeated until answered, and KEEP_LAST never blocks the sender on a
                      # peer that stopped acknowledging (a cut link)
    writer: {reliability: reliable, max_blocking_time_ms: 1000, durability: volatile,
             history: keep_last, depth: 4, max_samples: 16384, max_instances: 4096, max_samples_per_instance: 4}
    reader: {reliability: reliable, max_blocking_time_ms: 1000, durability: volatile,
             history: keep_last, depth: 4, max_samples: 16384, max_instances: 4096, max_samples_per_instance: 4}
  heartbeat:          # periodic; the latest per writer is all that matters
    writer: {reliability: best_effort, durability: volatile, history: keep_last, depth: 1,
             max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
    reader: {reliability: best_effort, durability: volatile, history: keep_last, depth: 1,
             max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
  status:             # component status and learner reports, latest per key
    writer: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_last, depth: 1, max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
    reader: {reliability: reliable, max_blocking_time_ms: 1000, durability: transient_local,
             history: keep_last, depth: 1, max_samples: 256, max_instances: 256, max_samples_per_instance: 1}
