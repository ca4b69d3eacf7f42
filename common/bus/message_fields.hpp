// Each message's fields, listed once, in IDL order. The backends expand these
// lists to convert between hipode::msg types and their generated types, so a
// field added to the IDL and to messages.hpp must be added here too.
#pragma once

#define HIPODE_FIELDS_TransitionBatch(F)                                              \
  F(stream) F(writer_id) F(writer_name) F(incarnation) F(seq) F(first_index) F(retransmission) F(digest) F(origin)  \
  F(generator_id) F(obs_dim) F(action_dim) F(count) F(obs) F(actions) F(rewards)      \
  F(next_obs) F(terminals) F(timeouts) F(episode_ids) F(step_ids)

#define HIPODE_FIELDS_DatasetDescription(F)                                            \
  F(stream) F(task) F(dataset) F(source) F(obs_dim) F(action_dim) F(transition_count) \
  F(episode_count) F(writer_count) F(obs_mean) F(obs_std) F(reward_mean) F(reward_std)

#define HIPODE_FIELDS_EndOfStream(F)                                                  \
  F(stream) F(writer_id) F(writer_name) F(incarnation) F(status) F(reason) F(batch_count)            \
  F(transition_count) F(stream_digest) F(described) F(restartable)

#define HIPODE_FIELDS_Heartbeat(F)                                                    \
  F(stream) F(writer_id) F(writer_name) F(incarnation) F(batches_published) F(transitions_published) \
  F(replay_floor) F(time_ns) F(complete_readers) F(unavailable) F(batches_resent)

#define HIPODE_FIELDS_SeqRange(F) F(first) F(last)

#define HIPODE_FIELDS_ReaderFeedback(F)                                               \
  F(stream) F(writer_id) F(reader_id) F(reader_name) F(missing) F(complete)           \
  F(batches_received) F(batches_rejected) F(batches_repaired)

#define HIPODE_FIELDS_ComponentStatus(F)                                              \
  F(component_name) F(role) F(vendor) F(pid) F(state) F(detail) F(items_in)           \
  F(items_out) F(time_ns) F(reads) F(writes) F(metric_names) F(metric_values)

#define HIPODE_FIELDS_LearnerReport(F)                                                \
  F(learner) F(algorithm) F(step) F(real_seen) F(synthetic_seen) F(eval_return_mean)  \
  F(eval_return_std) F(normalized_score) F(best_normalized_score) F(metric_names)     \
  F(metric_values)

// The message types carried on the bus, with their IDL names.
#define HIPODE_MESSAGE_TYPES(M)                                                       \
  M(TransitionBatch) M(DatasetDescription) M(EndOfStream) M(Heartbeat)                \
  M(ReaderFeedback) M(ComponentStatus) M(LearnerReport)
