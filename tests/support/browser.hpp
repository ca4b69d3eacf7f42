// A real browser for tests of web pages: Debian's chromium, headless, driven over its DevTools
// protocol (a WebSocket, Boost.Beast). Each Browser is its own chromium process with its own
// profile folder under the test's logs; it is killed with the object.
//
//   Browser browser(logs);                 // skips nothing: throws if chromium cannot start
//   browser.navigate("http://127.0.0.1:8080/");
//   json n = browser.evaluate("document.querySelectorAll('[data-stage]').length");
//   browser.screenshot(logs + "/page.png");
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "support/process.hpp"
#include "support/scratch_dir.hpp"

namespace hipode::testing {

// The chromium executable, or "" when it is not installed (tests then exit 77: skipped).
std::string chromium_path();

class Browser {
 public:
  explicit Browser(const std::string& log_dir, int width = 1280, int height = 1400);
  ~Browser();
  Browser(const Browser&) = delete;
  Browser& operator=(const Browser&) = delete;

  // Loads `url` and waits for it; throws saying why if chromium will not load it.
  void navigate(const std::string& url);
  // The value of a JavaScript expression (awaited if a promise); throws with the page's
  // exception text if it threw.
  nlohmann::json evaluate(const std::string& expression);
  // Polls `expression` until it is true (JavaScript truthiness) or `timeout`; returns whether it
  // became true, and if not prints what the page shows to stderr.
  bool wait_until(const std::string& expression, std::chrono::milliseconds timeout);
  void screenshot(const std::string& png_path);

 private:
  nlohmann::json call(const std::string& method, const nlohmann::json& params);
  struct Connection;
  // chromium's TMPDIR: it keeps its singleton socket there (a socket path must be short: not the
  // log folder) and a killed chromium leaves it behind; removed after chromium.
  ScratchDir scratch_{"hipode-chromium"};
  std::unique_ptr<Process> chromium_;
  std::unique_ptr<Connection> connection_;
  int next_id_ = 1;
};

}  // namespace hipode::testing
