/* hipode's bus, tasks and statistics as a C ABI (libhipode_capi.so), for languages that call C: the
 * Python package common/python/hipode/ binds it with ctypes. The same accounted streams as the C++ stages
 * (common/bus/stream.hpp): a reader proves every batch by seq and digest, rejects what fails its
 * checks, asks for repairs and reports; a writer numbers, digests, keeps for replay and ends its
 * stream with a count. Both DDS vendors, chosen per participant.
 *
 * Errors: a function returns NULL or -1 and hipode_last_error() (this thread's) says what and where.
 * Arrays are row-major, `count` rows: obs and next_obs count x obs_dim, actions count x action_dim,
 * the rest count. Objects are not thread-safe: use one from one thread at a time. */
#ifndef HIPODE_CAPI_H
#define HIPODE_CAPI_H

#include <stddef.h>
#include <stdint.h>

#ifndef HIPODE_CAPI_EXPORT
#define HIPODE_CAPI_EXPORT
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define HIPODE_CAPI_VERSION 1
HIPODE_CAPI_EXPORT int hipode_capi_version(void);
HIPODE_CAPI_EXPORT const char* hipode_last_error(void);

/* ---- participants ---- */
typedef struct hipode_participant hipode_participant;
/* vendor "fastdds" or "cyclone"; network as --network ("" loopback); qos_dir "" for the default. */
HIPODE_CAPI_EXPORT hipode_participant* hipode_participant_new(const char* vendor, uint32_t domain, const char* network,
                                           const char* qos_dir, const char* name);
HIPODE_CAPI_EXPORT void hipode_participant_free(hipode_participant* participant);

/* ---- stream readers ---- */
typedef struct hipode_reader hipode_reader;
/* obs_dim, action_dim: expected (0: from the stream's description); expected_writers 0: from it. */
HIPODE_CAPI_EXPORT hipode_reader* hipode_reader_new(hipode_participant* participant, const char* stream, const char* reader_name,
                                 uint32_t obs_dim, uint32_t action_dim, uint32_t expected_writers,
                                 double writer_timeout_s);
HIPODE_CAPI_EXPORT void hipode_reader_free(hipode_reader* reader);
/* Receives for at most timeout_ms; returns the transitions waiting to be taken, or -1. */
HIPODE_CAPI_EXPORT int64_t hipode_reader_poll(hipode_reader* reader, int32_t timeout_ms);
/* The dimensions of the waiting transitions (0 while none waits). */
HIPODE_CAPI_EXPORT uint32_t hipode_reader_obs_dim(const hipode_reader* reader);
HIPODE_CAPI_EXPORT uint32_t hipode_reader_action_dim(const hipode_reader* reader);
/* Moves up to max waiting transitions into the arrays, in the order they were accepted; returns
 * how many. origins: 0 real, 1 synthetic. writer_index: which writer sent the row
 * (hipode_reader_writer_name). Any array may be NULL (not wanted). */
HIPODE_CAPI_EXPORT int64_t hipode_reader_take(hipode_reader* reader, int64_t max, float* obs, float* actions, float* rewards,
                           float* next_obs, uint8_t* terminals, uint8_t* timeouts, int64_t* episode_ids,
                           int32_t* step_ids, uint8_t* origins, int32_t* writer_index);
/* The name of writer `index` of writer_index (in the order they were first heard), or NULL. */
HIPODE_CAPI_EXPORT const char* hipode_reader_writer_name(const hipode_reader* reader, int32_t index);
/* done: every writer complete, aborted or lost; complete: every one complete, bit-exact. */
HIPODE_CAPI_EXPORT int hipode_reader_done(const hipode_reader* reader);
HIPODE_CAPI_EXPORT int hipode_reader_complete(const hipode_reader* reader);
/* After done: until every writer acknowledged, or the timeout. 1 all acknowledged, 0 not. */
HIPODE_CAPI_EXPORT int hipode_reader_settle(hipode_reader* reader, int32_t timeout_ms);
/* The stream's report as JSON (common/bus/stream.hpp StreamReport), valid until the next call on
 * this reader; the description, when one came, under "description". */
HIPODE_CAPI_EXPORT const char* hipode_reader_report(hipode_reader* reader);

/* ---- stream writers ---- */
typedef struct hipode_writer hipode_writer;
/* synthetic: 0 real data, 1 synthetic (generator_id names who made it). replay_capacity: batches
 * kept to send again on request (0: all). */
HIPODE_CAPI_EXPORT hipode_writer* hipode_writer_new(hipode_participant* participant, const char* stream, const char* writer_name,
                                 int synthetic, const char* generator_id, uint32_t obs_dim, uint32_t action_dim,
                                 uint64_t replay_capacity);
HIPODE_CAPI_EXPORT void hipode_writer_free(hipode_writer* writer); /* aborts the stream if it was not finished */
/* What the stream carries (obs_mean and obs_std obs_dim each, or NULL). */
HIPODE_CAPI_EXPORT int hipode_writer_describe(hipode_writer* writer, const char* task, const char* dataset, const char* source,
                           uint64_t transition_count, uint64_t episode_count, uint32_t writer_count,
                           const float* obs_mean, const float* obs_std, float reward_mean, float reward_std);
/* One batch of count transitions; terminals, timeouts, episode_ids, step_ids may be NULL (zeros). */
HIPODE_CAPI_EXPORT int hipode_writer_publish(hipode_writer* writer, uint32_t count, const float* obs, const float* actions,
                          const float* rewards, const float* next_obs, const uint8_t* terminals,
                          const uint8_t* timeouts, const int64_t* episode_ids, const int32_t* step_ids);
/* Ends the stream: complete, or aborted with a reason. The writer still answers repairs until freed. */
HIPODE_CAPI_EXPORT int hipode_writer_finish(hipode_writer* writer, int complete, const char* reason);
/* Waits until count readers matched (returns 1) or the timeout (0). */
HIPODE_CAPI_EXPORT int hipode_writer_wait_for_readers(hipode_writer* writer, uint32_t count, int32_t timeout_ms);
/* Waits until count readers said they have the whole stream; returns how many had. */
HIPODE_CAPI_EXPORT int64_t hipode_writer_wait_for_complete_readers(hipode_writer* writer, uint32_t count, int32_t timeout_ms);
HIPODE_CAPI_EXPORT uint64_t hipode_writer_batches_published(const hipode_writer* writer);
HIPODE_CAPI_EXPORT uint64_t hipode_writer_batches_resent(const hipode_writer* writer);

/* ---- status and learner reports (hipode-launch's progress, hipode-dashboard) ---- */
typedef struct hipode_status hipode_status;
/* role: producer, augmenter, consumer or tool; reads and writes: comma-separated stream names. */
HIPODE_CAPI_EXPORT hipode_status* hipode_status_new(hipode_participant* participant, const char* component_name, const char* role,
                                 const char* reads, const char* writes);
HIPODE_CAPI_EXPORT void hipode_status_free(hipode_status* status);
/* state: 0 starting, 1 running, 2 done, 3 failed. Rate-limited to 4 a second unless the state changes. */
HIPODE_CAPI_EXPORT int hipode_status_update(hipode_status* status, int state, const char* detail, uint64_t items_in, uint64_t items_out);
HIPODE_CAPI_EXPORT int hipode_status_set_metric(hipode_status* status, const char* name, double value);
/* One evaluation of a learner on hipode/learner_report. */
HIPODE_CAPI_EXPORT int hipode_learner_report(hipode_participant* participant, const char* learner, const char* algorithm, uint64_t step,
                          uint64_t real_seen, uint64_t synthetic_seen, float return_mean, float return_std,
                          float normalized_score, float best_normalized_score);

/* ---- the MuJoCo tasks (common/tasks): episodes to evaluate a policy in, as hipode-learn does ---- */
typedef struct hipode_episode hipode_episode;
/* task: hopper, halfcheetah or walker2d (Gymnasium v4 semantics). */
HIPODE_CAPI_EXPORT hipode_episode* hipode_episode_new(const char* task);
HIPODE_CAPI_EXPORT void hipode_episode_free(hipode_episode* episode);
HIPODE_CAPI_EXPORT int hipode_episode_dims(const hipode_episode* episode, uint32_t* obs_dim, uint32_t* action_dim,
                                           uint32_t* max_steps);
/* Gymnasium's reset, bit-identical per seed; obs: obs_dim floats. */
HIPODE_CAPI_EXPORT int hipode_episode_reset(hipode_episode* episode, uint64_t seed, float* obs);
/* One step (action: action_dim floats, clipped to the actuators' range by the task); -1 if the
 * episode is done or was never reset. */
HIPODE_CAPI_EXPORT int hipode_episode_step(hipode_episode* episode, const float* action, float* next_obs, double* reward,
                                           int* terminated, int* truncated);
/* 100 x (return - random) / (expert - random) with D4RL's reference returns of the task. */
HIPODE_CAPI_EXPORT double hipode_normalized_score(const char* task, double episode_return);
/* The reset seed of evaluation episode `episode` of a run seeded `run_seed` (hipode-learn's). */
HIPODE_CAPI_EXPORT uint64_t hipode_evaluation_seed(uint64_t run_seed, int64_t episode);

/* ---- statistics (common/stats), one implementation for hipode-experiment's reports and Python ---- */
/* Two-sided Welch t test of unpaired samples a (na >= 2) and b (nb >= 2), with the Welch interval of
 * mean(a) - mean(b) at `confidence` in (0, 1). out: mean_difference, t, dof, p_value, ci_low, ci_high. */
HIPODE_CAPI_EXPORT int hipode_welch_t_test(const double* a, size_t na, const double* b, size_t nb, double confidence,
                                           double* out);

/* ---- the test pattern of hipode-send-pattern (common/bus/pattern.hpp), to check bits ---- */
/* Fills the arrays with transitions first .. first+count-1 of the pattern `seed`. */
HIPODE_CAPI_EXPORT int hipode_fill_pattern(uint64_t seed, uint64_t first, uint32_t count, uint32_t obs_dim, uint32_t action_dim,
                        float* obs, float* actions, float* rewards, float* next_obs, uint8_t* terminals,
                        uint8_t* timeouts);

#ifdef __cplusplus
}
#endif

#endif /* HIPODE_CAPI_H */
