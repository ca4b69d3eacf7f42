// The one adapter between hipode's three layouts of transitions, so that each conversion is
// written once:
//   the table   data::Dataset (+ data::RowProvenance in files): rows of a file, row-major, bool flags;
//   batches     msg::TransitionBatch: rows of a stream, row-major, with episode and step ids;
//   the replay  nn::TransitionDataset: what learners and augmenters train on, (dim x size)
//               column-major floats, terminals as 0/1, no time-outs.
// A (dim x size) column-major array holds the same bytes as a (size x dim) row-major one, so every
// conversion is a copy. Which rows of a table a stream carries, and as which episode and step, is a
// ShardPlan.
#pragma once

#include <cstdint>
#include <vector>

#include "bus/messages.hpp"
#include "data/dataset.hpp"
#include "nn/learners/replay.hpp"

namespace hipode::streaming {

// The rows one shard publishes, in stream order: position p is table row rows[p], of episode
// episode_ids[p] (its index in the whole file), step step_ids[p] of it. For a file, the episodes
// whose index % shards == shard, concatenated in file order (dataset_stream.hpp, plan_shard).
struct ShardPlan {
  uint32_t shard = 0;
  uint32_t shards = 1;
  uint64_t episodes = 0;              // episodes of this shard
  std::vector<uint64_t> rows;         // (transitions of the shard) table row
  std::vector<int64_t> episode_ids;   // (same) episode index in the whole file
  std::vector<int32_t> step_ids;      // (same) step within its episode
  uint64_t size() const { return rows.size(); }
};

// table -> batch: fills the batch's payload (count, dims, arrays) with plan positions first ..
// first+count-1. Deterministic, so a batch made again has the published digest. The header fields
// are the writer's.
void fill_batch(const data::Dataset& table, const ShardPlan& plan, uint64_t first, uint32_t count,
                msg::TransitionBatch& batch);

// batch -> table: appends the batch's transitions as rows (shape: the batch's dims, no infos).
void append_batch(const msg::TransitionBatch& batch, data::Dataset& table);

// batch -> replay: appends the batch's transitions (all of them, or row i alone).
void append_batch(const msg::TransitionBatch& batch, nn::TransitionDataset& replay);
void append_batch_row(const msg::TransitionBatch& batch, uint32_t i, nn::TransitionDataset& replay);

// table -> replay: appends the plan's rows, in its order.
void append_rows(const data::Dataset& table, const ShardPlan& plan, nn::TransitionDataset& replay);

// replay -> table: `rows` of the replay as table rows (time-outs false, no infos).
data::Dataset table_of(const nn::TransitionDataset& replay, const std::vector<size_t>& rows);
// Every row of the replay, in order.
data::Dataset table_of(const nn::TransitionDataset& replay);

}  // namespace hipode::streaming
