// In-memory dataset: appending, slicing, episode segmentation, qlearning_dataset.
#include "data/dataset.hpp"

#include <gtest/gtest.h>

namespace hipode::data {
namespace {

// Rows whose observation is {row, -row}, action {row}, reward row.
Dataset numbered_rows(const std::vector<std::pair<bool, bool>>& terminal_timeout) {
  Dataset d(DatasetShape{2, 1, 1, 0});
  for (std::size_t i = 0; i < terminal_timeout.size(); ++i) {
    const float f = static_cast<float>(i);
    const float obs[] = {f, -f};
    const float next[] = {f + 0.5f, -f - 0.5f};
    const float act[] = {f};
    const double qpos[] = {10.0 * i};
    TransitionView t{obs, act, f, terminal_timeout[i].first, terminal_timeout[i].second, next, qpos, {}};
    d.append(t);
  }
  return d;
}

TEST(DatasetTest, AppendChecksLengths) {
  Dataset d(DatasetShape{2, 1, 0, 0});
  const float obs[] = {1, 2};
  const float act[] = {3, 4};
  TransitionView t{obs, act, 0.f, false, false, obs, {}, {}};
  EXPECT_THROW(d.append(t), std::invalid_argument);
  t.action = std::span<const float>(act, 1);
  d.append(t);
  EXPECT_EQ(d.size(), 1u);
  d.check_consistent();
  d.rewards.push_back(1.f);
  EXPECT_THROW(d.check_consistent(), std::invalid_argument);
}

TEST(DatasetTest, SegmentsEpisodesOnTerminalsAndTimeouts) {
  // rows: 0 1 2(T) 3 4(timeout) 5 6
  const Dataset d = numbered_rows({{0, 0}, {0, 0}, {1, 0}, {0, 0}, {0, 1}, {0, 0}, {0, 0}});
  const auto episodes = segment_episodes(d);
  ASSERT_EQ(episodes.size(), 3u);
  EXPECT_EQ(episodes[0], (EpisodeRange{0, 3, true, false}));
  EXPECT_EQ(episodes[1], (EpisodeRange{3, 5, false, true}));
  EXPECT_EQ(episodes[2], (EpisodeRange{5, 7, false, false}));
  EXPECT_FALSE(episodes[2].complete());
  EXPECT_TRUE(segment_episodes(numbered_rows({})).empty());
  const std::vector<std::uint8_t> a{0, 1}, b{0};
  EXPECT_THROW(segment_episodes(a, b), std::invalid_argument);
}

TEST(DatasetTest, SliceKeepsRowsAndMetadata) {
  Dataset d = numbered_rows({{0, 0}, {0, 0}, {1, 0}, {0, 0}});
  d.metadata["task"] = std::string("hopper");
  const Dataset s = d.slice(1, 3);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.observations, (std::vector<float>{1, -1, 2, -2}));
  EXPECT_EQ(s.qpos, (std::vector<double>{10, 20}));
  EXPECT_EQ(s.terminals, (std::vector<std::uint8_t>{0, 1}));
  EXPECT_EQ(to_string(s.metadata.at("task")), "hopper");
  EXPECT_THROW(d.slice(3, 5), std::out_of_range);
  Dataset joined = d.slice(0, 1);
  joined.append_rows(d.slice(1, 4));
  EXPECT_EQ(joined.observations, d.observations);
}

TEST(DatasetTest, QlearningDatasetFollowsD4rl) {
  // rows: 0 1 2(T) 3 4(timeout) 5 6
  const Dataset d = numbered_rows({{0, 0}, {0, 0}, {1, 0}, {0, 0}, {0, 1}, {0, 0}, {0, 0}});
  const Dataset q = qlearning_dataset(d);
  // Dropped: row 4 (time-out) and row 6 (last row, no successor).
  ASSERT_EQ(q.size(), 5u);
  EXPECT_EQ(q.rewards, (std::vector<float>{0, 1, 2, 3, 5}));
  // next_observations come from observations[i + 1], also across the terminal (D4RL does so).
  EXPECT_EQ(q.next_observations, (std::vector<float>{1, -1, 2, -2, 3, -3, 4, -4, 6, -6}));
  EXPECT_EQ(q.terminals, (std::vector<std::uint8_t>{0, 0, 1, 0, 0}));
  // Row 3 preceded the dropped time-out: it carries the episode boundary.
  EXPECT_EQ(q.timeouts, (std::vector<std::uint8_t>{0, 0, 0, 1, 0}));
  EXPECT_EQ(q.qpos, (std::vector<double>{0, 10, 20, 30, 50}));
  EXPECT_EQ(segment_episodes(q).size(), 3u);
  EXPECT_EQ(to_string(q.metadata.at("next_observations")), "derived: qlearning_dataset");
}

TEST(DatasetTest, MetadataValuesPrint) {
  EXPECT_EQ(to_string(MetadataValue{std::int64_t{42}}), "42");
  EXPECT_EQ(to_string(MetadataValue{0.25}), "0.25");
  EXPECT_EQ(to_string(MetadataValue{std::string("SAC")}), "SAC");
}

}  // namespace
}  // namespace hipode::data
