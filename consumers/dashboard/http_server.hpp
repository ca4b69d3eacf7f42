// The dashboard's HTTP server: GET requests answered by a handler, and one Server-Sent Events
// path whose subscribers get every broadcast. Boost.Beast on one asio thread, so thousands of open
// connections cost sockets, not threads. Built for a hostile network as much as a browser:
//   - request headers over max_header_bytes: 431; a body over max_body_bytes: 413; other than
//     GET or HEAD: 405; a malformed request: 400; then the connection is closed;
//   - past max_connections open connections a new one is closed at once (counted);
//   - a connection that sends nothing for idle_timeout_s is closed;
//   - a subscriber that does not keep up (more than max_queued events waiting) is dropped.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace hipode::dashboard {

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  std::string cache_control = "no-store";
};

struct HttpServerOptions {
  std::string bind = "127.0.0.1";
  uint16_t port = 0;                 // 0: any free port browsers load pages from (port() says which)
  std::string events_path = "/events";
  size_t max_connections = 4096;
  size_t max_header_bytes = 8192;
  size_t max_body_bytes = 0;         // GET needs none
  double idle_timeout_s = 15;
  double keepalive_every_s = 10;     // an SSE comment, so proxies and dead peers show
  size_t max_queued = 64;
};

struct HttpServerCounts {
  uint64_t accepted = 0, refused = 0, requests = 0, client_errors = 0;
  size_t open = 0, subscribers = 0;
};

// Whether browsers refuse to load pages from this port: the Fetch Standard's "bad ports"
// (https://fetch.spec.whatwg.org/#port-blocking; chromium says ERR_UNSAFE_PORT). The kernel
// hands out several of them as ephemeral ports (3659, 4045, 5060, 6000, 6665-6669, ...).
bool browsers_refuse_port(uint16_t port);

class HttpServer {
 public:
  // handler(target) answers a GET of any path but the events path; it runs on the server's thread.
  // first_event() gives a new subscriber its first event's data (the whole state).
  using Handler = std::function<HttpResponse(const std::string& target)>;
  HttpServer(HttpServerOptions options, Handler handler, std::function<std::string()> first_event);
  ~HttpServer();  // stops
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and listens (throws std::runtime_error naming the address if it cannot, or if the port
  // asked for is one browsers refuse), then serves on its own thread. Asked for any port, it
  // never keeps one browsers refuse: it asks the kernel again.
  void start();
  void stop();
  uint16_t port() const;
  // Sends `data` as an event named `event` to every subscriber; from any thread.
  void broadcast(const std::string& event, const std::string& data);
  HttpServerCounts counts() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hipode::dashboard
