// validate_batch on batches whose header, dimensions and array lengths come from the fuzzer.
// Oracle: no crash or UB (sanitizers), and a batch it accepts is consistent: every array has the
// length count and the dims say, the dims are the expected ones, the digest matches, no NaN/Inf.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>

#include "bus/digest.hpp"
#include "bus/validate.hpp"

using namespace hipode;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  msg::TransitionBatch b;
  b.stream = in.ConsumeBool() ? "real" : in.ConsumeRandomLengthString(16);
  b.writer_id = in.ConsumeIntegral<uint64_t>();
  b.seq = in.ConsumeIntegral<uint64_t>();
  b.first_index = in.ConsumeIntegral<uint64_t>();
  b.obs_dim = in.ConsumeIntegralInRange<uint32_t>(0, 40);
  b.action_dim = in.ConsumeIntegralInRange<uint32_t>(0, 10);
  b.count = in.ConsumeIntegralInRange<uint32_t>(0, 64);
  const bool consistent = in.ConsumeBool();
  auto length = [&](size_t want) { return consistent ? want : in.ConsumeIntegralInRange<size_t>(0, 3000); };
  auto floats = [&](std::vector<float>& v, size_t n) {
    v.resize(n);
    for (auto& x : v) x = in.ConsumeBool() ? in.ConsumeFloatingPoint<float>() : float(in.ConsumeIntegral<int8_t>());
  };
  floats(b.obs, length(size_t(b.count) * b.obs_dim));
  floats(b.actions, length(size_t(b.count) * b.action_dim));
  floats(b.rewards, length(b.count));
  floats(b.next_obs, length(size_t(b.count) * b.obs_dim));
  b.terminals.resize(length(b.count));
  for (auto& t : b.terminals) t = in.ConsumeIntegralInRange<uint8_t>(0, 2);
  b.timeouts.resize(length(b.count));
  for (auto& t : b.timeouts) t = in.ConsumeIntegralInRange<uint8_t>(0, 2);
  b.episode_ids.resize(length(b.count));
  b.step_ids.resize(length(b.count));
  b.digest = in.ConsumeBool() ? bus::payload_digest(b) : in.ConsumeIntegral<uint64_t>();

  bus::BatchExpectation e;
  e.stream = "real";
  e.obs_dim = in.ConsumeBool() ? 11 : in.ConsumeIntegralInRange<uint32_t>(0, 40);
  e.action_dim = in.ConsumeBool() ? 3 : in.ConsumeIntegralInRange<uint32_t>(0, 10);
  e.check_digest = in.ConsumeBool();
  e.check_finite = in.ConsumeBool();
  if (!bus::validate_batch(b, e).empty()) return 0;

  const size_t n = b.count;
  if (b.stream != e.stream) __builtin_trap();
  if (e.obs_dim && b.obs_dim != e.obs_dim) __builtin_trap();
  if (e.action_dim && b.action_dim != e.action_dim) __builtin_trap();
  if (b.obs.size() != n * b.obs_dim || b.next_obs.size() != n * b.obs_dim || b.actions.size() != n * b.action_dim ||
      b.rewards.size() != n || b.terminals.size() != n || b.timeouts.size() != n)
    __builtin_trap();
  if (e.check_digest && b.digest != bus::payload_digest(b)) __builtin_trap();
  if (e.check_finite)
    for (const auto* v : {&b.obs, &b.actions, &b.rewards, &b.next_obs})
      for (float x : *v)
        if (!std::isfinite(x)) __builtin_trap();
  return 0;
}
