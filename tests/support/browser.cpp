#include "support/browser.hpp"

#include <csignal>
#include <cstdio>
#include <utility>  // before Boost 1.74's asio, which uses std::exchange without it
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace hipode::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string base64_decode(const std::string& in) {
  static const std::string chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t buffer = 0;
  int bits = 0;
  for (const char c : in) {
    if (c == '=') break;
    const size_t v = chars.find(c);
    if (v == std::string::npos) continue;
    buffer = (buffer << 6) | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(char((buffer >> bits) & 0xFF));
    }
  }
  return out;
}

std::string http_get(uint16_t port, const std::string& target) {
  asio::io_context io;
  tcp::socket socket(io);
  socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::empty_body> req(http::verb::get, target, 11);
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  http::write(socket, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(socket, buffer, res);
  return res.body();
}

}  // namespace

std::string chromium_path() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return "";
}

struct Browser::Connection {
  asio::io_context io;
  websocket::stream<tcp::socket> ws{io};
};

Browser::Browser(const std::string& log_dir, int width, int height) {
  const std::string exe = chromium_path();
  if (exe.empty()) throw std::runtime_error("chromium is not installed (apt-get install chromium)");
  const std::string profile = log_dir + "/chromium-profile";
  fs::remove_all(profile);
  fs::create_directories(profile);
  chromium_ = std::make_unique<Process>(
      exe,
      std::vector<std::string>{"--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                               "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                               "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
                               "--user-data-dir=" + profile,
                               "--window-size=" + std::to_string(width) + "," + std::to_string(height), "about:blank"},
      log_dir, "chromium", std::vector<std::string>{"TMPDIR=" + scratch_.path().string()});
  // chromium writes the port it chose into the profile once it listens.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60 * time_scale());
  uint16_t port = 0;
  while (std::chrono::steady_clock::now() < deadline && chromium_->running()) {
    std::ifstream f(profile + "/DevToolsActivePort");
    int p = 0;
    if (f >> p && p > 0) {
      port = uint16_t(p);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!port) throw std::runtime_error("chromium did not open its DevTools port; see " + log_dir + "/chromium.err");
  // The page it opened, and its WebSocket.
  std::string ws_url;
  for (int attempt = 0; attempt < 100 && ws_url.empty(); ++attempt) {
    const json targets = json::parse(http_get(port, "/json/list"), nullptr, false);
    if (targets.is_array())
      for (const auto& t : targets)
        if (t.value("type", "") == "page" && t.contains("webSocketDebuggerUrl")) ws_url = t["webSocketDebuggerUrl"];
    if (ws_url.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (ws_url.empty()) throw std::runtime_error("chromium lists no page to drive");
  const size_t path_at = ws_url.find("/devtools/");
  if (ws_url.rfind("ws://127.0.0.1", 0) != 0 || path_at == std::string::npos)
    throw std::runtime_error("unexpected DevTools address " + ws_url);
  connection_ = std::make_unique<Connection>();
  connection_->ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  connection_->ws.read_message_max(64u << 20);  // screenshots
  connection_->ws.handshake("127.0.0.1:" + std::to_string(port), ws_url.substr(path_at));
  call("Page.enable", json::object());
  call("Runtime.enable", json::object());
}

Browser::~Browser() {
  if (connection_) {
    beast::error_code ignored;
    connection_->ws.next_layer().close(ignored);
  }
  if (chromium_ && chromium_->running()) {
    chromium_->kill(SIGKILL);
    chromium_->wait(std::chrono::seconds(10));
  }
}

json Browser::call(const std::string& method, const json& params) {
  const int id = next_id_++;
  connection_->ws.write(asio::buffer(json{{"id", id}, {"method", method}, {"params", params}}.dump()));
  for (;;) {
    beast::flat_buffer buffer;
    connection_->ws.read(buffer);
    const json message = json::parse(beast::buffers_to_string(buffer.data()), nullptr, false);
    if (!message.is_object() || message.value("id", -1) != id) continue;  // events, and answers to others
    if (message.contains("error")) throw std::runtime_error(method + ": " + message["error"].dump());
    return message.value("result", json::object());
  }
}

void Browser::navigate(const std::string& url) {
  // chromium answers a page it will not load (a refused port: ERR_UNSAFE_PORT; nothing
  // listening) with an error text and an empty page, not a failure.
  const json r = call("Page.navigate", {{"url", url}});
  if (const std::string error = r.value("errorText", std::string()); !error.empty())
    throw std::runtime_error("chromium could not load " + url + ": " + error);
  if (!wait_until("location.href === new URL(" + json(url).dump() + ").href && document.readyState === 'complete'",
                  std::chrono::seconds(30)))
    throw std::runtime_error("chromium did not finish loading " + url);
}

json Browser::evaluate(const std::string& expression) {
  const json r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}});
  if (r.contains("exceptionDetails"))
    throw std::runtime_error("the page threw on `" + expression + "`: " + r["exceptionDetails"].dump());
  const json& value = r.value("result", json::object());
  return value.contains("value") ? value["value"] : json(nullptr);
}

bool Browser::wait_until(const std::string& expression, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout * time_scale();
  for (;;) {
    if (evaluate("!!(" + expression + ")") == json(true)) return true;
    if (std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // What the page showed instead, for the test's log.
  std::string shown;
  try {
    shown = evaluate("location.href + ' (' + document.readyState + '): ' + (document.body ? document.body.innerText : '')"
                     ".slice(0, 2000)").get<std::string>();
  } catch (const std::exception& e) {
    shown = std::string("(unreadable: ") + e.what() + ")";
  }
  std::fprintf(stderr, "browser: `%s` still false after %lld ms; the page: %s\n", expression.c_str(),
               static_cast<long long>((timeout * time_scale()).count()), shown.c_str());
  return false;
}

void Browser::screenshot(const std::string& png_path) {
  const json r = call("Page.captureScreenshot", {{"format", "png"}, {"captureBeyondViewport", true}});
  std::ofstream(png_path, std::ios::binary) << base64_decode(r.value("data", std::string()));
}

}  // namespace hipode::testing
