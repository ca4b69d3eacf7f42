#include "streaming/transition_rows.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

namespace hipode::streaming {

namespace {

void check_replay_dims(const msg::TransitionBatch& batch, nn::TransitionDataset& replay) {
  if (replay.obs_dim == 0 && replay.act_dim == 0 && replay.size() == 0) {
    replay.obs_dim = int(batch.obs_dim);
    replay.act_dim = int(batch.action_dim);
  }
  if (int(batch.obs_dim) != replay.obs_dim || int(batch.action_dim) != replay.act_dim)
    throw std::invalid_argument("batch dims " + std::to_string(batch.obs_dim) + "/" + std::to_string(batch.action_dim) +
                                ", replay dims " + std::to_string(replay.obs_dim) + "/" +
                                std::to_string(replay.act_dim));
}

}  // namespace

void fill_batch(const data::Dataset& dataset, const ShardPlan& plan, uint64_t first, uint32_t count,
                msg::TransitionBatch& batch) {
  if (first + count > plan.size())
    throw std::out_of_range("fill_batch: positions " + std::to_string(first) + "+" + std::to_string(count) +
                            " beyond the shard's " + std::to_string(plan.size()) + " transitions");
  const size_t obs = dataset.shape.observation_dim, act = dataset.shape.action_dim;
  batch.resize(count, static_cast<uint32_t>(obs), static_cast<uint32_t>(act));
  for (uint32_t i = 0; i < count; ++i) {
    const size_t row = plan.rows[first + i];
    std::memcpy(batch.obs.data() + i * obs, dataset.observations.data() + row * obs, obs * sizeof(float));
    std::memcpy(batch.actions.data() + i * act, dataset.actions.data() + row * act, act * sizeof(float));
    std::memcpy(batch.next_obs.data() + i * obs, dataset.next_observations.data() + row * obs, obs * sizeof(float));
    batch.rewards[i] = dataset.rewards[row];
    batch.terminals[i] = dataset.terminals[row];
    batch.timeouts[i] = dataset.timeouts[row];
    batch.episode_ids[i] = plan.episode_ids[first + i];
    batch.step_ids[i] = plan.step_ids[first + i];
  }
}

void append_batch(const msg::TransitionBatch& batch, data::Dataset& out) {
  const size_t obs = batch.obs_dim, act = batch.action_dim;
  if (out.shape.observation_dim != obs || out.shape.action_dim != act || out.shape.qpos_dim || out.shape.qvel_dim)
    throw std::invalid_argument("append_batch: batch dims " + std::to_string(obs) + "/" + std::to_string(act) +
                                " do not fit the dataset's " + std::to_string(out.shape.observation_dim) + "/" +
                                std::to_string(out.shape.action_dim));
  const size_t n = batch.count;
  out.observations.insert(out.observations.end(), batch.obs.begin(), batch.obs.begin() + n * obs);
  out.actions.insert(out.actions.end(), batch.actions.begin(), batch.actions.begin() + n * act);
  out.rewards.insert(out.rewards.end(), batch.rewards.begin(), batch.rewards.begin() + n);
  out.terminals.insert(out.terminals.end(), batch.terminals.begin(), batch.terminals.begin() + n);
  out.timeouts.insert(out.timeouts.end(), batch.timeouts.begin(), batch.timeouts.begin() + n);
  out.next_observations.insert(out.next_observations.end(), batch.next_obs.begin(), batch.next_obs.begin() + n * obs);
}

void append_batch(const msg::TransitionBatch& batch, nn::TransitionDataset& replay) {
  check_replay_dims(batch, replay);
  const std::size_t n = batch.count;
  replay.obs.insert(replay.obs.end(), batch.obs.begin(), batch.obs.begin() + n * batch.obs_dim);
  replay.actions.insert(replay.actions.end(), batch.actions.begin(), batch.actions.begin() + n * batch.action_dim);
  replay.rewards.insert(replay.rewards.end(), batch.rewards.begin(), batch.rewards.begin() + n);
  replay.next_obs.insert(replay.next_obs.end(), batch.next_obs.begin(), batch.next_obs.begin() + n * batch.obs_dim);
  for (std::size_t i = 0; i < n; ++i) replay.terminals.push_back(batch.terminals[i] ? 1.0f : 0.0f);
}

void append_batch_row(const msg::TransitionBatch& batch, uint32_t i, nn::TransitionDataset& replay) {
  check_replay_dims(batch, replay);
  if (i >= batch.count) throw std::out_of_range("append_batch_row: row " + std::to_string(i) + " of " +
                                                std::to_string(batch.count));
  replay.add(&batch.obs[std::size_t(i) * batch.obs_dim], &batch.actions[std::size_t(i) * batch.action_dim],
             batch.rewards[i], &batch.next_obs[std::size_t(i) * batch.obs_dim], batch.terminals[i] != 0);
}

void append_rows(const data::Dataset& table, const ShardPlan& plan, nn::TransitionDataset& replay) {
  if (replay.size() == 0 && replay.obs_dim == 0 && replay.act_dim == 0) {
    replay.obs_dim = int(table.shape.observation_dim);
    replay.act_dim = int(table.shape.action_dim);
  }
  if (std::size_t(replay.obs_dim) != table.shape.observation_dim || std::size_t(replay.act_dim) != table.shape.action_dim)
    throw std::invalid_argument("append_rows: table dims " + std::to_string(table.shape.observation_dim) + "/" +
                                std::to_string(table.shape.action_dim) + ", replay dims " +
                                std::to_string(replay.obs_dim) + "/" + std::to_string(replay.act_dim));
  replay.reserve(replay.size() + plan.size());
  for (const uint64_t r : plan.rows)
    replay.add(table.observation(r).data(), table.action(r).data(), table.rewards[r],
               table.next_observation(r).data(), table.terminals[r] != 0);
}

data::Dataset table_of(const nn::TransitionDataset& replay, const std::vector<size_t>& rows) {
  const size_t od = size_t(replay.obs_dim), ad = size_t(replay.act_dim);
  data::Dataset out(data::DatasetShape{od, ad, 0, 0});
  for (const size_t r : rows)
    out.append({{&replay.obs[r * od], od}, {&replay.actions[r * ad], ad}, replay.rewards[r], replay.terminals[r] > 0.5f,
                false, {&replay.next_obs[r * od], od}, {}, {}});
  return out;
}

data::Dataset table_of(const nn::TransitionDataset& replay) {
  const size_t n = replay.size();
  data::Dataset out(data::DatasetShape{size_t(replay.obs_dim), size_t(replay.act_dim), 0, 0});
  out.observations = replay.obs;
  out.actions = replay.actions;
  out.rewards = replay.rewards;
  out.next_observations = replay.next_obs;
  out.terminals.resize(n);
  out.timeouts.assign(n, 0);
  for (size_t i = 0; i < n; ++i) out.terminals[i] = replay.terminals[i] > 0.5f;
  return out;
}

}  // namespace hipode::streaming
