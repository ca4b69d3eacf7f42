// hipode-dashboard: a live view of a running pipeline in a browser, or of finished runs
// (consumers/README.md). The stage is dashboard::Dashboard (consumers/dashboard/dashboard.hpp);
// this file parses its options and runs it. Exit code: 0 stopped (SIGINT, SIGTERM, --exit-after),
// 2 an error (the port is taken, the run folder holds no run, the bus cannot be joined).
#include <spdlog/spdlog.h>

#include <iostream>

#include "bus/cli.hpp"
#include "dashboard/dashboard.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Serve a live view of a hipode pipeline to a browser: the stages as a graph, every stream's accounting, "
      "the learners' scores on one chart, the augmenters' figures, updated within a second of a change.\n"
      "With --run DIR it shows finished runs instead (a hipode-launch run folder, a folder of several, or an "
      "experiment's results), seeds aggregated. Prints the URL to open once it listens."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  dashboard::DashboardConfig c;
  c.http.port = 8080;
  app.add_option("--port", c.http.port, "TCP port to serve on (0: any free one)")->capture_default_str();
  app.add_option("--bind", c.http.bind,
                 "address to listen on; 0.0.0.0 opens it to the network (the page shows what the bus carries)")
      ->capture_default_str();
  app.add_option("--stream", c.streams, "a stream to watch from the start (repeat); stages name the others")
      ->capture_default_str();
  app.add_option("--run", c.run_dir, "show this finished run folder or experiment results instead of the bus");
  app.add_option("--title", c.title, "title of the page (default: 'hipode pipeline' or the folder's name)");
  app.add_option("--push-every", c.push_every_s, "seconds between two updates to the browsers at most")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 60.0));
  app.add_option("--max-connections", c.http.max_connections, "open connections at most; more are closed at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--exit-after", c.exit_after_s, "serve this many seconds, then exit 0 (0: until stopped)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  runtime::stop_on_signals();
  try {
    std::unique_ptr<bus::Participant> participant;
    if (c.run_dir.empty()) participant = bus::make_participant(bus_options.config("hipode-dashboard"));
    dashboard::Dashboard board(c, participant.get());
    board.start();
    spdlog::info("dashboard of {}: open {}", c.run_dir.empty() ? participant->config().describe() : c.run_dir, board.url());
    std::cout << "ready " << board.url() << std::endl;
    return board.run(runtime::stop_requested());
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
