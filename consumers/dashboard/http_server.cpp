#include "dashboard/http_server.hpp"

#include <algorithm>
#include <deque>
#include <utility>  // before Boost 1.74's asio, which uses std::exchange without it
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace hipode::dashboard {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using error_code = boost::system::error_code;

namespace {

std::chrono::milliseconds ms(double seconds) { return std::chrono::milliseconds(int64_t(seconds * 1000)); }

const char* reason_of(int status) {
  switch (status) {
    case 200: return "OK";
    case 400: return "Bad Request";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 413: return "Payload Too Large";
    case 431: return "Request Header Fields Too Large";
    case 500: return "Internal Server Error";
  }
  return "";
}

// The Fetch Standard's port blocking list (https://fetch.spec.whatwg.org/#port-blocking, as of
// 2024: 4190 and 6679 were the last added); chromium's and Firefox's follow it.
constexpr uint16_t kBadPorts[] = {0,    1,    7,    9,    11,   13,   15,   17,   19,   20,   21,   22,   23,   25,
                                  37,   42,   43,   53,   69,   77,   79,   87,   95,   101,  102,  103,  104,  109,
                                  110,  111,  113,  115,  117,  119,  123,  135,  137,  139,  143,  161,  179,  389,
                                  427,  465,  512,  513,  514,  515,  526,  530,  531,  532,  540,  548,  554,  556,
                                  563,  587,  601,  636,  989,  990,  993,  995,  1719, 1720, 1723, 2049, 3659, 4045,
                                  4190, 5060, 5061, 6000, 6566, 6665, 6666, 6667, 6668, 6669, 6679, 6697, 10080};

std::string event_text(const std::string& event, const std::string& data) {
  // One data line: the JSON the dashboard sends has no raw newline (strings escape it).
  return "event: " + event + "\ndata: " + data + "\n\n";
}

}  // namespace

struct HttpServer::Impl {
  HttpServerOptions options;
  Handler handler;
  std::function<std::string()> first_event;
  uint16_t port = 0;
  // Counts (written on the server's thread, read from any).
  std::atomic<uint64_t> accepted{0}, refused{0}, requests{0}, client_errors{0};
  std::atomic<size_t> open{0}, subscriber_count{0};

  class Subscriber;
  std::set<std::shared_ptr<Subscriber>> subscribers;  // the server's thread only
  // Declared last, destroyed first: the connections still pending in `io` go before what they use.
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  std::thread thread;

  // Held by a connection's session, then its subscriber: the open count drops when both are gone.
  struct OpenSlot {
    explicit OpenSlot(Impl* i) : impl(i) { ++impl->open; }
    OpenSlot(const OpenSlot&) = delete;
    OpenSlot& operator=(const OpenSlot&) = delete;
    ~OpenSlot() { --impl->open; }
    Impl* impl;
  };

  // ---- an SSE subscriber ----
  class Subscriber : public std::enable_shared_from_this<Subscriber> {
   public:
    Subscriber(Impl& impl, beast::tcp_stream stream, std::shared_ptr<OpenSlot> slot)
        : impl_(impl), stream_(std::move(stream)), slot_(std::move(slot)), keepalive_(impl.io) {}

    void start() {
      stream_.expires_never();  // a stalled reader is dropped by its queue's length instead
      impl_.subscribers.insert(shared_from_this());
      impl_.subscriber_count = impl_.subscribers.size();
      std::string head =
          "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n"
          "X-Content-Type-Options: nosniff\r\nConnection: keep-alive\r\n\r\nretry: 1000\n\n";
      push(std::make_shared<const std::string>(std::move(head)));
      push(std::make_shared<const std::string>(event_text("state", impl_.first_event())));
      watch_for_close();
      arm_keepalive();
    }

    void push(std::shared_ptr<const std::string> text) {
      if (closed_) return;
      if (queue_.size() >= impl_.options.max_queued) return close();
      queue_.push_back(std::move(text));
      if (queue_.size() == 1) write_next();
    }

    void close() {
      if (closed_) return;
      closed_ = true;
      keepalive_.cancel();
      error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
      stream_.socket().close(ignored);
      impl_.subscribers.erase(shared_from_this());
      impl_.subscriber_count = impl_.subscribers.size();
    }

   private:
    void write_next() {
      asio::async_write(stream_.socket(), asio::buffer(*queue_.front()),
                        [self = shared_from_this()](error_code ec, size_t) {
                          if (ec) return self->close();
                          self->queue_.pop_front();
                          if (!self->queue_.empty() && !self->closed_) self->write_next();
                        });
    }
    // A subscriber sends nothing more: anything it sends, or its end, closes the connection.
    void watch_for_close() {
      stream_.socket().async_read_some(asio::buffer(probe_), [self = shared_from_this()](error_code, size_t) { self->close(); });
    }
    void arm_keepalive() {
      keepalive_.expires_after(ms(impl_.options.keepalive_every_s));
      keepalive_.async_wait([self = shared_from_this()](error_code ec) {
        if (ec || self->closed_) return;
        self->push(std::make_shared<const std::string>(": keep-alive\n\n"));
        self->arm_keepalive();
      });
    }

    Impl& impl_;
    beast::tcp_stream stream_;
    std::shared_ptr<OpenSlot> slot_;
    asio::steady_timer keepalive_;
    std::deque<std::shared_ptr<const std::string>> queue_;
    char probe_[64];
    bool closed_ = false;
  };

  // ---- a connection's requests ----
  class Session : public std::enable_shared_from_this<Session> {
   public:
    Session(Impl& impl, tcp::socket socket, std::shared_ptr<OpenSlot> slot)
        : impl_(impl), stream_(std::move(socket)), slot_(std::move(slot)) {}

    void read() {
      parser_.emplace();
      parser_->header_limit(uint32_t(impl_.options.max_header_bytes));
      parser_->body_limit(impl_.options.max_body_bytes);
      stream_.expires_after(ms(impl_.options.idle_timeout_s));
      http::async_read(stream_, buffer_, *parser_,
                       [self = shared_from_this()](error_code ec, size_t) { self->on_read(ec); });
    }

   private:
    void on_read(error_code ec) {
      if (ec == http::error::header_limit) return refuse(431, "request headers too large");
      if (ec == http::error::body_limit) return refuse(413, "request body too large");
      if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::eof ||
          ec == asio::error::connection_reset || ec == asio::error::operation_aborted)
        return close();
      if (ec && ec.category() == http::make_error_code(http::error::bad_target).category())
        return refuse(400, "malformed request");
      if (ec) return close();
      ++impl_.requests;
      const auto& req = parser_->get();
      if (req.method() != http::verb::get && req.method() != http::verb::head)
        return refuse(405, "only GET and HEAD");
      const std::string target(req.target());
      const std::string path = target.substr(0, target.find('?'));
      if (path == impl_.options.events_path) {
        auto subscriber = std::make_shared<Subscriber>(impl_, std::move(stream_), std::move(slot_));
        subscriber->start();
        return;
      }
      HttpResponse answer;
      try {
        answer = impl_.handler(target);
      } catch (const std::exception& e) {
        answer = {500, "text/plain; charset=utf-8", std::string("error: ") + e.what() + "\n"};
      }
      if (answer.status >= 400 && answer.status < 500) ++impl_.client_errors;
      send(answer, req.keep_alive(), req.method() == http::verb::head);
    }

    void refuse(int status, const std::string& why) {
      ++impl_.client_errors;
      refused_ = true;
      send({status, "text/plain; charset=utf-8", std::to_string(status) + " " + reason_of(status) + ": " + why + "\n"},
           false, false);
    }

    void send(const HttpResponse& answer, bool keep_alive, bool head_only) {
      auto res = std::make_shared<http::response<http::string_body>>(http::status(answer.status), 11);
      res->set(http::field::server, "hipode-dashboard");
      res->set(http::field::content_type, answer.content_type);
      res->set(http::field::cache_control, answer.cache_control);
      res->set("X-Content-Type-Options", "nosniff");
      res->set("Content-Security-Policy", "default-src 'self'; style-src 'self'; img-src 'self' data:");
      res->keep_alive(keep_alive);
      res->body() = answer.body;
      res->prepare_payload();
      if (head_only) res->body().clear();  // the length stays: that of the GET
      stream_.expires_after(ms(impl_.options.idle_timeout_s));
      http::async_write(stream_, *res, [self = shared_from_this(), res, keep_alive](error_code ec, size_t) {
        if (!ec && self->refused_) return self->drain();
        if (ec || !keep_alive) return self->close();
        self->read();
      });
    }

    // After refusing a request whose rest is still coming (a huge header, a body): say no more,
    // read and drop what comes for a while, then close. Closing at once with unread data makes
    // the kernel reset the connection, and the client may never see the answer.
    void drain() {
      error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      stream_.expires_after(std::chrono::seconds(2));
      drain_more();
    }
    void drain_more() {
      stream_.async_read_some(asio::buffer(sink_), [self = shared_from_this()](error_code ec, size_t n) {
        self->drained_ += n;
        if (ec || self->drained_ > (1u << 20)) return self->close();
        self->drain_more();
      });
    }

    void close() {
      error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      stream_.close();
    }

    Impl& impl_;
    beast::tcp_stream stream_;
    std::shared_ptr<OpenSlot> slot_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::empty_body>> parser_;
    bool refused_ = false;
    size_t drained_ = 0;
    char sink_[4096];
  };

  void accept() {
    acceptor.async_accept([this](error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted || !acceptor.is_open()) return;
      if (!ec) {
        if (open >= options.max_connections) {
          ++refused;
          error_code ignored;
          socket.close(ignored);
        } else {
          ++accepted;
          auto slot = std::make_shared<OpenSlot>(this);
          std::make_shared<Session>(*this, std::move(socket), std::move(slot))->read();
        }
      }
      // Out of descriptors (EMFILE) and the like: the listener goes on; the next accept may succeed.
      accept();
    });
  }
};

bool browsers_refuse_port(uint16_t port) {
  return std::find(std::begin(kBadPorts), std::end(kBadPorts), port) != std::end(kBadPorts);
}

HttpServer::HttpServer(HttpServerOptions options, Handler handler, std::function<std::string()> first_event)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->handler = std::move(handler);
  impl_->first_event = std::move(first_event);
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  Impl& s = *impl_;
  error_code ec;
  const auto address = asio::ip::make_address(s.options.bind, ec);
  if (ec) throw std::runtime_error("--bind " + s.options.bind + ": not an IP address (" + ec.message() + ")");
  const std::string where = s.options.bind + ":" + std::to_string(s.options.port);
  if (s.options.port != 0 && browsers_refuse_port(s.options.port))
    throw std::runtime_error("cannot serve on " + where + ": browsers refuse to load pages from port " +
                             std::to_string(s.options.port) + " (the Fetch Standard's bad ports); choose another --port");
  const tcp::endpoint endpoint(address, s.options.port);
  // Any port: one the kernel gives that browsers refuse stays bound here while it is asked again,
  // so it cannot give the same one twice; they are let go once a good one listens.
  std::vector<tcp::acceptor> refused_by_browsers;
  for (;;) {
    s.acceptor.open(endpoint.protocol(), ec);
    if (!ec) s.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) s.acceptor.bind(endpoint, ec);
    if (!ec) s.acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
      throw std::runtime_error("cannot listen on " + where + ": " + ec.message() +
                               (ec == asio::error::address_in_use ? " (choose another --port)" : ""));
    s.port = s.acceptor.local_endpoint().port();
    if (!browsers_refuse_port(s.port)) break;
    refused_by_browsers.push_back(std::move(s.acceptor));
    s.acceptor = tcp::acceptor(s.io);
  }
  for (auto& a : refused_by_browsers) a.close(ec);
  s.accept();
  s.thread = std::thread([&s] { s.io.run(); });
}

void HttpServer::stop() {
  Impl& s = *impl_;
  if (!s.thread.joinable()) return;
  asio::post(s.io, [&s] {
    error_code ignored;
    s.acceptor.close(ignored);
    for (auto sub : std::set<std::shared_ptr<Impl::Subscriber>>(s.subscribers)) sub->close();
    s.io.stop();  // no handler runs after this one: no new subscriber
  });
  s.thread.join();
}

uint16_t HttpServer::port() const { return impl_->port; }

void HttpServer::broadcast(const std::string& event, const std::string& data) {
  auto text = std::make_shared<const std::string>(event_text(event, data));
  asio::post(impl_->io, [this, text] {
    for (auto sub : std::set<std::shared_ptr<Impl::Subscriber>>(impl_->subscribers)) sub->push(text);
  });
}

HttpServerCounts HttpServer::counts() const {
  const Impl& s = *impl_;
  return {s.accepted.load(), s.refused.load(), s.requests.load(), s.client_errors.load(), s.open.load(),
          s.subscriber_count.load()};
}

}  // namespace hipode::dashboard
