#include "runtime/announce.hpp"

#include <iostream>

namespace hipode::runtime {

void announce(bool json, std::string_view event, std::optional<std::uint64_t> count) {
  // Events are plain words chosen by the code, so no JSON escaping is needed.
  if (json) {
    std::cout << "{\"event\":\"" << event << "\"";
    if (count) std::cout << ",\"count\":" << *count;
    std::cout << "}" << std::endl;
  } else {
    std::cout << event;
    if (count) std::cout << " " << *count;
    std::cout << std::endl;
  }
}

}  // namespace hipode::runtime
