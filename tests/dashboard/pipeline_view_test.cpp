// dashboard::PipelineView (consumers/dashboard/pipeline_view.hpp) fed messages directly: the graph,
// the streams' accounting and the learners' curves it builds, and what it does with foreign input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dashboard/pipeline_view.hpp"

using namespace hipode;
using dashboard::PipelineView;
using nlohmann::json;

namespace {

msg::ComponentStatus status(const std::string& name, const std::string& role, msg::ComponentState state, uint64_t in,
                            uint64_t out, std::vector<std::string> reads, std::vector<std::string> writes) {
  msg::ComponentStatus s;
  s.component_name = name;
  s.role = role;
  s.vendor = "cyclone";
  s.pid = 42;
  s.state = state;
  s.detail = "working";
  s.items_in = in;
  s.items_out = out;
  s.reads = std::move(reads);
  s.writes = std::move(writes);
  return s;
}

msg::LearnerReport report(const std::string& learner, uint64_t step, float score, uint64_t synthetic) {
  msg::LearnerReport r;
  r.learner = learner;
  r.algorithm = "td3bc";
  r.step = step;
  r.real_seen = 3000;
  r.synthetic_seen = synthetic;
  r.normalized_score = score;
  r.best_normalized_score = score;
  return r;
}

const json& named(const json& list, const std::string& name) {
  for (const auto& e : list)
    if (e.at("name") == name) return e;
  throw std::runtime_error("no " + name + " in " + list.dump());
}

}  // namespace

TEST(PipelineView, BuildsTheGraphTheStreamsAccountingAndTheCurvesFromMessages) {
  PipelineView view;
  view.on_status(status("produce", "producer", msg::ComponentState::Running, 0, 0, {}, {"real"}), 0.0);
  view.on_status(status("produce", "producer", msg::ComponentState::Running, 0, 2000, {}, {"real"}), 2.0);
  auto aug = status("augment/shard0", "augmenter", msg::ComponentState::Done, 3000, 800, {"real"}, {"synthetic"});
  aug.metric_names = {"accepted", "value_lift"};
  aug.metric_values = {800, 0.25};
  view.on_status(aug, 2.0);
  view.on_status(status("learn/mixed", "consumer", msg::ComponentState::Running, 3800, 100, {"real", "synthetic"}, {}), 2.0);

  msg::Heartbeat beat;
  beat.stream = "real";
  beat.writer_id = 7;
  beat.writer_name = "produce";
  beat.batches_published = 10;
  beat.transitions_published = 2560;
  beat.complete_readers = {1, 2};
  beat.batches_resent = 3;
  view.on_heartbeat(beat, 2.0);
  msg::ReaderFeedback fb;
  fb.stream = "real";
  fb.writer_id = 7;
  fb.reader_id = 1;
  fb.reader_name = "learn/mixed";
  fb.missing = {{4, 6}};
  fb.batches_received = 7;
  fb.batches_rejected = 1;
  fb.batches_repaired = 2;
  view.on_feedback(fb, 2.0);
  msg::EndOfStream end;
  end.stream = "synthetic";
  end.writer_id = 9;
  end.writer_name = "augment/shard0";
  end.status = msg::StreamStatus::Aborted;
  end.reason = "interrupted";
  end.batch_count = 4;
  end.transition_count = 800;
  view.on_end(end, 2.5);
  view.on_report(report("learn/mixed", 100, 3.5f, 50), 3.0);
  view.on_report(report("learn/mixed", 200, 5.0f, 90), 4.0);
  view.on_report(report("learn/real", 100, 2.0f, 0), 4.0);

  const json j = view.snapshot(5.0, {{"mode", "live"}});
  EXPECT_EQ(j.at("mode"), "live");
  const json& produce = named(j.at("components"), "produce");
  EXPECT_EQ(produce.at("writes"), json::array({"real"}));
  EXPECT_DOUBLE_EQ(produce.at("out_per_s").get<double>(), 1000.0);  // 2000 more in 2 s
  const json& a = named(j.at("components"), "augment/shard0");
  EXPECT_EQ(a.at("state"), "done");
  EXPECT_EQ(a.at("metrics").at("accepted"), 800.0);
  EXPECT_EQ(a.at("metrics").at("value_lift"), 0.25);
  // Both streams are known: named by the statuses, then heard of.
  ASSERT_EQ(j.at("streams").size(), 2u);
  const json& real = named(j.at("streams"), "real");
  EXPECT_EQ(real.at("transitions"), 2560);
  EXPECT_EQ(real.at("resent"), 3);
  EXPECT_EQ(real.at("rejected"), 1);
  EXPECT_EQ(real.at("repaired"), 2);
  const json& reader = named(real.at("readers"), "learn/mixed");
  EXPECT_EQ(reader.at("missing"), 3);
  EXPECT_EQ(reader.at("complete"), false);
  EXPECT_EQ(named(real.at("writers"), "produce").at("complete_readers"), 2);
  const json& synthetic = named(j.at("streams"), "synthetic");
  const json& w = named(synthetic.at("writers"), "augment/shard0");
  EXPECT_EQ(w.at("state"), "aborted");
  EXPECT_EQ(w.at("reason"), "interrupted");
  EXPECT_EQ(w.at("transitions"), 800);
  // Learners: one line each, augmented told from real-only.
  const json& mixed = named(j.at("learners"), "learn/mixed");
  EXPECT_EQ(mixed.at("points"), json::parse("[[100, 3.5], [200, 5.0]]"));
  EXPECT_EQ(mixed.at("augmented"), true);
  EXPECT_EQ(named(j.at("learners"), "learn/real").at("augmented"), false);
  // A writer heard of no more for 10 s is shown as silent.
  const json later = view.snapshot(20.0);
  EXPECT_EQ(named(named(later.at("streams"), "real").at("writers"), "produce").at("state"), "silent");
}

TEST(PipelineView, AResumedLearnersPointsReplaceItsLaterOnesAndLongCurvesAreThinnedNotCut) {
  dashboard::ViewLimits limits;
  limits.points_per_learner = 100;
  PipelineView view(limits);
  for (uint64_t step = 1; step <= 50; ++step) view.on_report(report("l", step * 10, float(step), 0), 0);
  view.on_report(report("l", 300, -1.0f, 0), 0);  // resumed from its checkpoint at step 300
  json points = named(view.snapshot(0).at("learners"), "l").at("points");
  ASSERT_EQ(points.size(), 30u);
  EXPECT_EQ(points.back(), json::parse("[300, -1.0]"));
  for (uint64_t step = 31; step <= 1000; ++step) view.on_report(report("l", step * 10, float(step), 0), 0);
  points = named(view.snapshot(0).at("learners"), "l").at("points");
  EXPECT_LE(points.size(), 100u);
  EXPECT_EQ(points.back(), json::parse("[10000, 1000.0]")) << "the latest point is kept exactly";
  EXPECT_EQ(points.front().at(0), 10) << "the first point is kept";
  for (size_t i = 1; i < points.size(); ++i) EXPECT_LT(points[i - 1].at(0), points[i].at(0));
}

TEST(PipelineView, ForeignInputIsMadeValidTextCappedAndCountedNeverTrusted) {
  dashboard::ViewLimits limits;
  limits.components = 50;
  limits.text = 40;
  PipelineView view(limits);
  // Not UTF-8 (a lone continuation byte, an overlong '/', a surrogate), control characters, a
  // script for the page, and a name 10 times the limit.
  auto s = status(std::string("bad\x80\xC0\xAF\xED\xA0\x80\x01<script>") + std::string(400, 'x'), "augmenter",
                  msg::ComponentState::Running, 0, 0, {}, {});
  s.metric_names = {"a", "b", "c"};
  s.metric_values = {1.0, std::numeric_limits<double>::quiet_NaN()};  // one value short
  view.on_status(s, 0);
  for (int i = 0; i < 500; ++i) view.on_status(status("flood/" + std::to_string(i), "x", msg::ComponentState::Running, 0, 0, {}, {}), 0);
  auto r = report("learner", 10, std::numeric_limits<float>::infinity(), 0);
  r.metric_names = {"loss"};  // no value for it
  view.on_report(r, 0);
  const json j = view.snapshot(1);
  // Valid UTF-8 throughout: a strict dump does not throw.
  std::string text;
  ASSERT_NO_THROW(text = j.dump(-1, ' ', false, json::error_handler_t::strict));
  EXPECT_EQ(j.at("components").size(), 50u);
  EXPECT_EQ(j.at("dropped").at("components"), 451);
  const json& bad = j.at("components").at(0);
  const std::string name = bad.at("name");
  EXPECT_LE(name.size(), 40u);
  EXPECT_EQ(name.rfind("bad\xEF\xBF\xBD", 0), 0u) << name;
  EXPECT_EQ(name.find('\x01'), std::string::npos);
  EXPECT_NE(name.find("<script>"), std::string::npos) << "kept as text: the page sets it as text";
  EXPECT_EQ(bad.at("metrics").size(), 2u) << "names without values are not shown";
  EXPECT_TRUE(bad.at("metrics").at("b").is_null()) << "NaN is null in JSON";
  const json& l = named(j.at("learners"), "learner");
  EXPECT_TRUE(l.at("score").is_null());
  EXPECT_TRUE(l.at("metrics").empty());
}
