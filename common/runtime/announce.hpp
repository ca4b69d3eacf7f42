// The lines on stdout that launchers and tests wait for: "ready" (subscribed, waiting for data),
// "training", "publishing 3000", "published 12", "paused 5". With --json every stdout line is a
// JSON object, the summary last, so the same events are {"event":"ready"} and
// {"event":"publishing","count":3000}; ChildProcess::wait_for_line("ready") matches either form.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace hipode::runtime {

void announce(bool json, std::string_view event, std::optional<std::uint64_t> count = std::nullopt);

}  // namespace hipode::runtime
