#include "bus/validate.hpp"

#include <spdlog/fmt/fmt.h>

#include <cmath>

#include "bus/digest.hpp"

namespace hipode::bus {
namespace {

// The checks build no text unless they find something: this runs on every batch received.
template <class T>
std::string check_size(const char* name, const std::vector<T>& values, size_t expected) {
  if (values.size() == expected) return "";
  return fmt::format("array '{}' has {} values, expected {}", name, values.size(), expected);
}

// Index of the first value that is not finite, or -1. A plain loop the
// compiler vectorizes; exponent bits all ones means NaN or Inf.
int64_t first_non_finite(const std::vector<float>& values) {
  const float* v = values.data();
  const size_t n = values.size();
  uint32_t any = 0;
  for (size_t i = 0; i < n; ++i) {
    uint32_t bits;
    __builtin_memcpy(&bits, v + i, 4);
    any |= static_cast<uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  if (!any) return -1;
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return static_cast<int64_t>(i);
  return -1;
}

std::string describe_non_finite(const char* name, const std::vector<float>& values, uint32_t width) {
  const int64_t i = first_non_finite(values);
  if (i < 0) return "";
  return fmt::format("{} in '{}' at transition {}, component {}", std::isnan(values[i]) ? "NaN" : "Inf", name,
                     i / width, i % width);
}

}  // namespace

std::string validate_batch(const msg::TransitionBatch& b, const BatchExpectation& e) {
  if (b.stream != e.stream) return fmt::format("foreign batch of stream '{}' on stream '{}'", b.stream, e.stream);
  if (e.obs_dim && b.obs_dim != e.obs_dim) return fmt::format("obs_dim {}, expected {}", b.obs_dim, e.obs_dim);
  if (e.action_dim && b.action_dim != e.action_dim)
    return fmt::format("action_dim {}, expected {}", b.action_dim, e.action_dim);
  const size_t n = b.count;
  const std::string sizes[] = {check_size("obs", b.obs, n * b.obs_dim),
                               check_size("actions", b.actions, n * b.action_dim),
                               check_size("rewards", b.rewards, n),
                               check_size("next_obs", b.next_obs, n * b.obs_dim),
                               check_size("terminals", b.terminals, n),
                               check_size("timeouts", b.timeouts, n),
                               check_size("episode_ids", b.episode_ids, n),
                               check_size("step_ids", b.step_ids, n)};
  for (const std::string& problem : sizes)
    if (!problem.empty()) return problem + " (count " + std::to_string(n) + ")";
  if (e.check_digest) {
    const uint64_t digest = payload_digest(b);
    if (digest != b.digest)
      return fmt::format("payload digest {:x} differs from the writer's {:x} (corrupted)", digest, b.digest);
  }
  if (e.check_finite) {
    const std::string non_finite[] = {describe_non_finite("obs", b.obs, b.obs_dim ? b.obs_dim : 1),
                                      describe_non_finite("actions", b.actions, b.action_dim ? b.action_dim : 1),
                                      describe_non_finite("rewards", b.rewards, 1),
                                      describe_non_finite("next_obs", b.next_obs, b.obs_dim ? b.obs_dim : 1)};
    for (const std::string& problem : non_finite)
      if (!problem.empty()) return problem;
  }
  for (size_t i = 0; i < n; ++i) {
    if (b.terminals[i] > 1 || b.timeouts[i] > 1)
      return fmt::format("terminal/timeout flag of transition {} is not 0 or 1", i);
  }
  return "";
}

}  // namespace hipode::bus
