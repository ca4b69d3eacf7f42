#include "bus/validate.hpp"

#include <cmath>
#include <sstream>

#include "bus/digest.hpp"

namespace hipode::bus {
namespace {

template <class T>
std::string check_size(const char* name, const std::vector<T>& values, size_t expected) {
  if (values.size() == expected) return "";
  std::ostringstream s;
  s << "array '" << name << "' has " << values.size() << " values, expected " << expected;
  return s.str();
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
  std::ostringstream s;
  s << (std::isnan(values[i]) ? "NaN" : "Inf") << " in '" << name << "' at transition " << i / width
    << ", component " << i % width;
  return s.str();
}

}  // namespace

std::string validate_batch(const msg::TransitionBatch& b, const BatchExpectation& e) {
  std::ostringstream s;
  if (b.stream != e.stream) {
    s << "foreign batch of stream '" << b.stream << "' on stream '" << e.stream << "'";
    return s.str();
  }
  if (e.obs_dim && b.obs_dim != e.obs_dim) {
    s << "obs_dim " << b.obs_dim << ", expected " << e.obs_dim;
    return s.str();
  }
  if (e.action_dim && b.action_dim != e.action_dim) {
    s << "action_dim " << b.action_dim << ", expected " << e.action_dim;
    return s.str();
  }
  const size_t n = b.count;
  for (const std::string& problem :
       {check_size("obs", b.obs, n * b.obs_dim), check_size("actions", b.actions, n * b.action_dim),
        check_size("rewards", b.rewards, n), check_size("next_obs", b.next_obs, n * b.obs_dim),
        check_size("terminals", b.terminals, n), check_size("timeouts", b.timeouts, n),
        check_size("episode_ids", b.episode_ids, n), check_size("step_ids", b.step_ids, n)}) {
    if (!problem.empty()) return problem + " (count " + std::to_string(n) + ")";
  }
  if (e.check_digest) {
    const uint64_t digest = payload_digest(b);
    if (digest != b.digest) {
      s << "payload digest " << std::hex << digest << " differs from the writer's " << b.digest << " (corrupted)";
      return s.str();
    }
  }
  if (e.check_finite) {
    for (const std::string& problem :
         {describe_non_finite("obs", b.obs, b.obs_dim ? b.obs_dim : 1),
          describe_non_finite("actions", b.actions, b.action_dim ? b.action_dim : 1),
          describe_non_finite("rewards", b.rewards, 1),
          describe_non_finite("next_obs", b.next_obs, b.obs_dim ? b.obs_dim : 1)}) {
      if (!problem.empty()) return problem;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (b.terminals[i] > 1 || b.timeouts[i] > 1) {
      s << "terminal/timeout flag of transition " << i << " is not 0 or 1";
      return s.str();
    }
  }
  return "";
}

}  // namespace hipode::bus
