#include "bus/dims_check.hpp"

#include <spdlog/spdlog.h>

namespace hipode::bus {

bool DimsCheck::admit(std::size_t stream, const msg::TransitionBatch& batch, uint32_t obs_dim, uint32_t action_dim) {
  if (batch.obs_dim == obs_dim && batch.action_dim == action_dim) return true;
  Rejected& r = rejected_.at(stream);
  ++r.batches;
  r.transitions += batch.count;
  auto& w = r.by_writer[batch.writer_id];
  ++w.first;
  w.second += batch.count;
  const std::string message = fmt::format(
      "stream '{}' writer '{}' ({:016x}) batch {} rejected: dims obs {} / action {}, {} are {} / {}", streams_[stream],
      batch.writer_name, batch.writer_id, batch.seq, batch.obs_dim, batch.action_dim, reference_, obs_dim, action_dim);
  constexpr std::size_t kErrorsKept = 50;
  if (r.errors.size() < kErrorsKept) r.errors.push_back(message);
  // Every rejection is counted; the log names the first ones of each stream, then every 1000th.
  if (r.batches <= 10 || r.batches % 1000 == 0) spdlog::error("{}", message);
  return false;
}

StreamReport DimsCheck::adjust(std::size_t stream, StreamReport report) const {
  const Rejected& r = rejected_.at(stream);
  if (!r.batches) return report;
  report.batches_accepted -= std::min(report.batches_accepted, r.batches);
  report.batches_rejected += r.batches;
  report.transitions_accepted -= std::min(report.transitions_accepted, r.transitions);
  report.transitions_rejected += r.transitions;
  for (auto& w : report.writers) {
    const auto it = r.by_writer.find(w.writer_id);
    if (it == r.by_writer.end()) continue;
    w.batches_accepted -= std::min(w.batches_accepted, it->second.first);
    w.batches_rejected += it->second.first;
    w.transitions_accepted -= std::min(w.transitions_accepted, it->second.second);
    w.transitions_rejected += it->second.second;
  }
  report.errors.insert(report.errors.end(), r.errors.begin(), r.errors.end());
  return report;
}

}  // namespace hipode::bus
