#include "dashboard/pipeline_view.hpp"

#include <algorithm>
#include <cmath>

namespace hipode::dashboard {

namespace {

using nlohmann::json;

// A writer heard of neither by heartbeat nor end record for this long is shown as silent.
constexpr double kSilentAfterS = 10;

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

const char* state_name(msg::ComponentState s) {
  switch (s) {
    case msg::ComponentState::Starting: return "starting";
    case msg::ComponentState::Running: return "running";
    case msg::ComponentState::Done: return "done";
    case msg::ComponentState::Failed: return "failed";
  }
  return "unknown";
}

uint64_t range_count(const std::vector<msg::SeqRange>& ranges) {
  uint64_t n = 0;
  for (const auto& r : ranges) n += r.last >= r.first ? r.last - r.first + 1 : 0;
  return n;
}

}  // namespace

// ---- Rate ------------------------------------------------------------------------------------

void Rate::add(double t, double value) {
  if (!samples_.empty() && value < samples_.back().second) samples_.clear();  // a restart counts from 0 again
  samples_.emplace_back(t, value);
  while (samples_.size() > 2 && samples_[1].first < t - 5) samples_.pop_front();
}

std::optional<double> Rate::per_second() const {
  if (samples_.size() < 2) return std::nullopt;
  const double dt = samples_.back().first - samples_.front().first;
  if (dt < 0.5) return std::nullopt;
  return (samples_.back().second - samples_.front().second) / dt;
}

// ---- PipelineView ----------------------------------------------------------------------------

PipelineView::PipelineView(ViewLimits limits) : limits_(limits) {}

std::string PipelineView::clean(const std::string& text) const {
  // Valid UTF-8 of at most limits_.text bytes; anything else becomes U+FFFD, control characters '?'.
  std::string out;
  out.reserve(std::min(text.size(), limits_.text));
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = s[i];
    size_t len = 0;
    uint32_t cp = 0;
    if (c < 0x80) len = 1, cp = c;
    else if ((c & 0xE0) == 0xC0) len = 2, cp = c & 0x1F;
    else if ((c & 0xF0) == 0xE0) len = 3, cp = c & 0x0F;
    else if ((c & 0xF8) == 0xF0) len = 4, cp = c & 0x07;
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) ok = false;
      else cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    // Overlong forms, surrogates and code points past U+10FFFF are not UTF-8 either.
    if (ok && ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) || cp > 0x10FFFF ||
               (cp >= 0xD800 && cp <= 0xDFFF)))
      ok = false;
    std::string piece;
    if (!ok) piece = "\xEF\xBF\xBD", len = 1;
    else if (cp < 0x20 || cp == 0x7F) piece = "?";
    else piece.assign(text, i, len);
    if (out.size() + piece.size() > limits_.text) {
      // Cut at a character's start with room for an ellipsis, which says it was cut.
      const size_t room = limits_.text >= 3 ? limits_.text - 3 : 0;
      while (out.size() > room) {
        out.pop_back();
        while (!out.empty() && (static_cast<unsigned char>(out.back()) & 0xC0) == 0x80) out.pop_back();
      }
      if (!out.empty() && static_cast<unsigned char>(out.back()) >= 0xC0) out.pop_back();  // a lead byte left alone
      out += "\xE2\x80\xA6";
      break;
    }
    out += piece;
    i += len;
  }
  return out;
}

PipelineView::Stream* PipelineView::stream(const std::string& raw) {
  const std::string name = clean(raw);
  if (auto it = streams_.find(name); it != streams_.end()) return &it->second;
  if (streams_.size() >= limits_.streams) {
    ++dropped_["streams"];
    return nullptr;
  }
  ++version_;
  return &streams_[name];
}

void PipelineView::add_stream(const std::string& name) {
  if (!name.empty()) stream(name);
}

std::vector<std::string> PipelineView::stream_names() const {
  std::vector<std::string> names;
  for (const auto& [name, s] : streams_) names.push_back(name);
  return names;
}

void PipelineView::note(const std::string& text) {
  const std::string t = clean(text);
  if (std::find(notes_.begin(), notes_.end(), t) != notes_.end()) return;
  if (notes_.size() >= 32) {
    ++dropped_["notes"];
    return;
  }
  notes_.push_back(t);
  ++version_;
}

void PipelineView::on_status(const msg::ComponentStatus& raw, double t) {
  const std::string name = clean(raw.component_name);
  auto it = components_.find(name);
  if (it == components_.end()) {
    if (components_.size() >= limits_.components) {
      ++dropped_["components"];
      return;
    }
    it = components_.emplace(name, Component{}).first;
    it->second.first_heard = t;
  }
  Component& c = it->second;
  msg::ComponentStatus& s = c.status;
  s.component_name = name;
  s.role = clean(raw.role);
  s.vendor = clean(raw.vendor);
  s.pid = raw.pid;
  s.state = raw.state;
  s.detail = clean(raw.detail);
  s.items_in = raw.items_in;
  s.items_out = raw.items_out;
  s.time_ns = raw.time_ns;
  s.reads.clear();
  s.writes.clear();
  for (const auto& r : raw.reads)
    if (s.reads.size() < 8) s.reads.push_back(clean(r));
  for (const auto& w : raw.writes)
    if (s.writes.size() < 8) s.writes.push_back(clean(w));
  const size_t metrics = std::min({raw.metric_names.size(), raw.metric_values.size(), limits_.metrics_per_component});
  if (metrics < raw.metric_names.size() || metrics < raw.metric_values.size()) ++dropped_["metrics"];
  s.metric_names.clear();
  s.metric_values.clear();
  for (size_t i = 0; i < metrics; ++i) {
    s.metric_names.push_back(clean(raw.metric_names[i]));
    s.metric_values.push_back(raw.metric_values[i]);
  }
  c.last_heard = t;
  c.in_rate.add(t, double(raw.items_in));
  c.out_rate.add(t, double(raw.items_out));
  for (const auto& r : s.reads) add_stream(r);
  for (const auto& w : s.writes) add_stream(w);
  ++version_;
}

void PipelineView::on_report(const msg::LearnerReport& raw, double t) {
  const std::string name = clean(raw.learner);
  auto it = learners_.find(name);
  if (it == learners_.end()) {
    if (learners_.size() >= limits_.learners) {
      ++dropped_["learners"];
      return;
    }
    it = learners_.emplace(name, Learner{}).first;
  }
  Learner& l = it->second;
  l.last = raw;
  l.last.learner = name;
  l.last.algorithm = clean(raw.algorithm);
  const size_t metrics = std::min({raw.metric_names.size(), raw.metric_values.size(), limits_.metrics_per_component});
  l.last.metric_names.resize(metrics);
  l.last.metric_values.resize(metrics);
  for (auto& m : l.last.metric_names) m = clean(m);
  l.last_heard = t;
  // A resumed learner reports its steps again from its checkpoint on: its new points replace them.
  const double step = double(raw.step);
  while (!l.points.empty() && l.points.back().step >= step) l.points.pop_back();
  l.points.push_back({step, raw.normalized_score, raw.eval_return_mean, double(raw.real_seen), double(raw.synthetic_seen)});
  if (l.points.size() > limits_.points_per_learner) {
    // Thin the older half, so a long run keeps its shape and its latest points exactly.
    std::vector<Point> kept;
    const size_t half = l.points.size() / 2;
    for (size_t i = 0; i < l.points.size(); ++i)
      if (i >= half || i % 2 == 0) kept.push_back(l.points[i]);
    l.points = std::move(kept);
  }
  ++version_;
}

void PipelineView::on_heartbeat(const msg::Heartbeat& h, double t) {
  Stream* s = stream(h.stream);
  if (!s) return;
  auto it = s->writers.find(h.writer_id);
  if (it == s->writers.end()) {
    if (s->writers.size() >= limits_.writers_per_stream) {
      ++dropped_["writers"];
      return;
    }
    it = s->writers.emplace(h.writer_id, Writer{}).first;
  }
  Writer& w = it->second;
  w.beat = h;
  w.beat.stream = clean(h.stream);
  w.beat.writer_name = clean(h.writer_name);
  w.last_heard = t;
  w.rate.add(t, double(h.transitions_published));
  ++version_;
}

void PipelineView::on_end(const msg::EndOfStream& e, double t) {
  Stream* s = stream(e.stream);
  if (!s) return;
  auto it = s->writers.find(e.writer_id);
  if (it == s->writers.end()) {
    if (s->writers.size() >= limits_.writers_per_stream) {
      ++dropped_["writers"];
      return;
    }
    it = s->writers.emplace(e.writer_id, Writer{}).first;
    it->second.beat.writer_id = e.writer_id;
    it->second.beat.writer_name = clean(e.writer_name);
    it->second.beat.incarnation = e.incarnation;
    it->second.beat.batches_published = e.batch_count;
    it->second.beat.transitions_published = e.transition_count;
  }
  msg::EndOfStream end = e;
  end.stream = clean(e.stream);
  end.writer_name = clean(e.writer_name);
  end.reason = clean(e.reason);
  it->second.end = std::move(end);
  it->second.last_heard = t;
  ++version_;
}

void PipelineView::on_feedback(const msg::ReaderFeedback& f, double t) {
  Stream* s = stream(f.stream);
  if (!s) return;
  const auto key = std::make_pair(f.reader_id, f.writer_id);
  auto it = s->readers.find(key);
  if (it == s->readers.end()) {
    if (s->readers.size() >= limits_.readers_per_stream) {
      ++dropped_["readers"];
      return;
    }
    it = s->readers.emplace(key, Reader{}).first;
  }
  Reader& r = it->second;
  r.name = clean(f.reader_name);
  r.batches_received = f.batches_received;
  r.batches_rejected = f.batches_rejected;
  r.batches_repaired = f.batches_repaired;
  r.missing = range_count(f.missing);
  r.complete = f.complete;
  r.last_heard = t;
  ++version_;
}

void PipelineView::on_description(const msg::DatasetDescription& d, double t) {
  Stream* s = stream(d.stream);
  if (!s) return;
  msg::DatasetDescription kept;
  kept.stream = clean(d.stream);
  kept.task = clean(d.task);
  kept.dataset = clean(d.dataset);
  kept.source = clean(d.source);
  kept.obs_dim = d.obs_dim;
  kept.action_dim = d.action_dim;
  kept.transition_count = d.transition_count;
  kept.episode_count = d.episode_count;
  kept.writer_count = d.writer_count;
  s->description = std::move(kept);  // without the normalizer's arrays: the page does not draw them
  ++version_;
}

json PipelineView::snapshot(double t, const json& header) const {
  json j = header.is_object() ? header : json::object();
  j["uptime_s"] = t;
  j["version"] = version_;

  json components = json::array();
  for (const auto& [name, c] : components_) {
    const msg::ComponentStatus& s = c.status;
    json metrics = json::object();
    for (size_t i = 0; i < s.metric_names.size(); ++i) metrics[s.metric_names[i]] = number(s.metric_values[i]);
    const auto in_rate = c.in_rate.per_second(), out_rate = c.out_rate.per_second();
    components.push_back({{"name", name},
                          {"role", s.role},
                          {"vendor", s.vendor},
                          {"pid", s.pid},
                          {"state", state_name(s.state)},
                          {"detail", s.detail},
                          {"items_in", s.items_in},
                          {"items_out", s.items_out},
                          {"in_per_s", in_rate ? number(*in_rate) : json(nullptr)},
                          {"out_per_s", out_rate ? number(*out_rate) : json(nullptr)},
                          {"reads", s.reads},
                          {"writes", s.writes},
                          {"metrics", metrics},
                          {"heard_s_ago", t - c.last_heard}});
  }
  j["components"] = std::move(components);

  json streams = json::array();
  for (const auto& [name, s] : streams_) {
    json writers = json::array();
    uint64_t batches = 0, transitions = 0, resent = 0;
    double per_s = 0;
    bool any_rate = false;
    for (const auto& [id, w] : s.writers) {
      const msg::Heartbeat& b = w.beat;
      std::string state = "publishing", reason;
      if (w.end) {
        state = w.end->status == msg::StreamStatus::Complete ? "complete" : "aborted";
        reason = w.end->reason;
      } else if (t - w.last_heard > kSilentAfterS) {
        state = "silent";
      }
      const uint64_t w_batches = w.end ? std::max(b.batches_published, w.end->batch_count) : b.batches_published;
      const uint64_t w_transitions = w.end ? std::max(b.transitions_published, w.end->transition_count) : b.transitions_published;
      const auto rate = w.rate.per_second();
      if (rate && !w.end) per_s += *rate, any_rate = true;
      batches += w_batches;
      transitions += w_transitions;
      resent += b.batches_resent;
      writers.push_back({{"name", b.writer_name},
                         {"incarnation", b.incarnation},
                         {"batches", w_batches},
                         {"transitions", w_transitions},
                         {"per_s", rate && !w.end ? number(*rate) : json(nullptr)},
                         {"resent", b.batches_resent},
                         {"complete_readers", b.complete_readers.size()},
                         {"unavailable", range_count(b.unavailable)},
                         {"state", state},
                         {"reason", reason},
                         {"heard_s_ago", t - w.last_heard}});
    }
    // A reader's figures over every writer it reads on this stream.
    std::map<std::string, json> by_reader;
    std::map<std::string, bool> all_complete;
    for (const auto& [key, r] : s.readers) {
      json& e = by_reader[r.name];
      if (e.is_null()) e = {{"name", r.name}, {"batches_received", 0}, {"rejected", 0}, {"repaired", 0}, {"missing", 0}, {"writers", 0}};
      e["batches_received"] = e["batches_received"].get<uint64_t>() + r.batches_received;
      e["rejected"] = e["rejected"].get<uint64_t>() + r.batches_rejected;
      e["repaired"] = e["repaired"].get<uint64_t>() + r.batches_repaired;
      e["missing"] = e["missing"].get<uint64_t>() + r.missing;
      e["writers"] = e["writers"].get<uint64_t>() + 1;
      auto [c, fresh] = all_complete.emplace(r.name, r.complete);
      if (!fresh) c->second = c->second && r.complete;
    }
    json readers = json::array();
    uint64_t rejected = 0, repaired = 0;
    for (auto& [reader, e] : by_reader) {
      e["complete"] = all_complete[reader];
      rejected += e["rejected"].get<uint64_t>();
      repaired += e["repaired"].get<uint64_t>();
      readers.push_back(std::move(e));
    }
    json description = nullptr;
    if (s.description)
      description = {{"task", s.description->task},
                     {"dataset", s.description->dataset},
                     {"source", s.description->source},
                     {"obs_dim", s.description->obs_dim},
                     {"action_dim", s.description->action_dim},
                     {"transitions", s.description->transition_count},
                     {"episodes", s.description->episode_count},
                     {"writers", s.description->writer_count}};
    streams.push_back({{"name", name},
                       {"description", description},
                       {"batches", batches},
                       {"transitions", transitions},
                       {"per_s", any_rate ? number(per_s) : json(nullptr)},
                       {"resent", resent},
                       {"rejected", rejected},
                       {"repaired", repaired},
                       {"writers", std::move(writers)},
                       {"readers", std::move(readers)}});
  }
  j["streams"] = std::move(streams);

  json learners = json::array();
  for (const auto& [name, l] : learners_) {
    const msg::LearnerReport& r = l.last;
    json points = json::array();
    for (const Point& p : l.points) points.push_back({p.step, number(p.score)});
    json metrics = json::object();
    for (size_t i = 0; i < r.metric_names.size(); ++i) metrics[r.metric_names[i]] = number(r.metric_values[i]);
    // Augmented: it saw synthetic data, or reads a stream besides its first (the real one).
    bool augmented = r.synthetic_seen > 0;
    if (auto c = components_.find(name); c != components_.end() && c->second.status.reads.size() > 1) augmented = true;
    learners.push_back({{"name", name},
                        {"algorithm", r.algorithm},
                        {"step", r.step},
                        {"real_seen", r.real_seen},
                        {"synthetic_seen", r.synthetic_seen},
                        {"score", number(r.normalized_score)},
                        {"best", number(r.best_normalized_score)},
                        {"return_mean", number(r.eval_return_mean)},
                        {"return_std", number(r.eval_return_std)},
                        {"augmented", augmented},
                        {"metrics", metrics},
                        {"points", std::move(points)},
                        {"heard_s_ago", t - l.last_heard}});
  }
  j["learners"] = std::move(learners);
  j["notes"] = notes_;
  j["dropped"] = dropped_;
  return j;
}

}  // namespace hipode::dashboard
