#include "data/dataset.hpp"

#include <sstream>

namespace hipode::data {

std::string to_string(const MetadataValue& value) {
  if (const auto* s = std::get_if<std::string>(&value)) return *s;
  if (const auto* i = std::get_if<std::int64_t>(&value)) return std::to_string(*i);
  std::ostringstream out;
  out.precision(17);
  out << std::get<double>(value);
  return out.str();
}

namespace {

void check_length(const char* what, std::size_t got, std::size_t expected) {
  if (got != expected)
    throw std::invalid_argument(std::string("transition ") + what + " has " + std::to_string(got) +
                                " entries, expected " + std::to_string(expected));
}

template <typename T>
void append_range(std::vector<T>& to, const std::vector<T>& from, std::size_t row_size, std::size_t begin,
                  std::size_t end) {
  to.insert(to.end(), from.begin() + begin * row_size, from.begin() + end * row_size);
}

}  // namespace

void Dataset::append(const TransitionView& t) {
  check_length("observation", t.observation.size(), shape.observation_dim);
  check_length("action", t.action.size(), shape.action_dim);
  check_length("next_observation", t.next_observation.size(), shape.observation_dim);
  check_length("qpos", t.qpos.size(), shape.qpos_dim);
  check_length("qvel", t.qvel.size(), shape.qvel_dim);
  observations.insert(observations.end(), t.observation.begin(), t.observation.end());
  actions.insert(actions.end(), t.action.begin(), t.action.end());
  rewards.push_back(t.reward);
  terminals.push_back(t.terminal ? 1 : 0);
  timeouts.push_back(t.timeout ? 1 : 0);
  next_observations.insert(next_observations.end(), t.next_observation.begin(), t.next_observation.end());
  qpos.insert(qpos.end(), t.qpos.begin(), t.qpos.end());
  qvel.insert(qvel.end(), t.qvel.begin(), t.qvel.end());
}

Dataset Dataset::slice(std::size_t begin, std::size_t end) const {
  if (begin > end || end > size())
    throw std::out_of_range("Dataset::slice [" + std::to_string(begin) + ", " + std::to_string(end) +
                            ") of " + std::to_string(size()) + " rows");
  Dataset out(shape);
  out.metadata = metadata;
  append_range(out.observations, observations, shape.observation_dim, begin, end);
  append_range(out.actions, actions, shape.action_dim, begin, end);
  append_range(out.rewards, rewards, 1, begin, end);
  append_range(out.terminals, terminals, 1, begin, end);
  append_range(out.timeouts, timeouts, 1, begin, end);
  append_range(out.next_observations, next_observations, shape.observation_dim, begin, end);
  append_range(out.qpos, qpos, shape.qpos_dim, begin, end);
  append_range(out.qvel, qvel, shape.qvel_dim, begin, end);
  return out;
}

void Dataset::append_rows(const Dataset& other) {
  if (!(other.shape == shape)) throw std::invalid_argument("Dataset::append_rows: shapes differ");
  other.check_consistent();
  append_range(observations, other.observations, shape.observation_dim, 0, other.size());
  append_range(actions, other.actions, shape.action_dim, 0, other.size());
  append_range(rewards, other.rewards, 1, 0, other.size());
  append_range(terminals, other.terminals, 1, 0, other.size());
  append_range(timeouts, other.timeouts, 1, 0, other.size());
  append_range(next_observations, other.next_observations, shape.observation_dim, 0, other.size());
  append_range(qpos, other.qpos, shape.qpos_dim, 0, other.size());
  append_range(qvel, other.qvel, shape.qvel_dim, 0, other.size());
}

void Dataset::check_consistent() const {
  const std::size_t n = size();
  auto check = [n](const char* key, std::size_t got, std::size_t row_size) {
    if (got != n * row_size)
      throw std::invalid_argument(std::string("dataset array '") + key + "' has " + std::to_string(got) +
                                  " values, expected " + std::to_string(n) + " rows x " +
                                  std::to_string(row_size));
  };
  check("observations", observations.size(), shape.observation_dim);
  check("actions", actions.size(), shape.action_dim);
  check("terminals", terminals.size(), 1);
  check("timeouts", timeouts.size(), 1);
  check("next_observations", next_observations.size(), shape.observation_dim);
  check("infos/qpos", qpos.size(), shape.qpos_dim);
  check("infos/qvel", qvel.size(), shape.qvel_dim);
}

std::vector<EpisodeRange> segment_episodes(std::span<const std::uint8_t> terminals,
                                           std::span<const std::uint8_t> timeouts) {
  if (terminals.size() != timeouts.size())
    throw std::invalid_argument("segment_episodes: " + std::to_string(terminals.size()) + " terminals but " +
                                std::to_string(timeouts.size()) + " timeouts");
  std::vector<EpisodeRange> episodes;
  std::size_t begin = 0;
  for (std::size_t i = 0; i < terminals.size(); ++i) {
    if (terminals[i] || timeouts[i]) {
      episodes.push_back({begin, i + 1, terminals[i] != 0, timeouts[i] != 0});
      begin = i + 1;
    }
  }
  if (begin < terminals.size()) episodes.push_back({begin, terminals.size(), false, false});
  return episodes;
}

Dataset qlearning_dataset(const Dataset& in) {
  Dataset out(in.shape);
  out.metadata = in.metadata;
  out.metadata["next_observations"] = std::string("derived: qlearning_dataset");
  const std::size_t n = in.size();
  std::size_t last_kept = n;  // source row of out's last row; n = none yet
  for (std::size_t i = 0; i + 1 < n; ++i) {
    if (in.timeouts[i]) {
      // Its successor row starts the next episode: drop it, and let the episode's previous row
      // carry the time-out so segment_episodes still sees the boundary.
      if (last_kept + 1 == i && !out.terminals.back()) out.timeouts.back() = 1;
      continue;
    }
    TransitionView t;
    t.observation = in.observation(i);
    t.action = in.action(i);
    t.reward = in.rewards[i];
    t.terminal = in.terminals[i] != 0;
    t.timeout = false;
    t.next_observation = in.observation(i + 1);
    if (in.shape.qpos_dim) t.qpos = {in.qpos.data() + i * in.shape.qpos_dim, in.shape.qpos_dim};
    if (in.shape.qvel_dim) t.qvel = {in.qvel.data() + i * in.shape.qvel_dim, in.shape.qvel_dim};
    out.append(t);
    last_kept = i;
  }
  return out;
}

}  // namespace hipode::data
