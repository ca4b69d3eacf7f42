// hipode-make-datasets: makes the D4RL-style datasets of the recipe files (deploy/datasets/<task>.yaml;
// all of them unless --task names some) with hipode-collect, into <out-dir>/<task>-<kind>[-x<scale>].hdf5;
// the work is launch::DatasetMaker's (dataset_maker.hpp), this only parses the command line.
// Prints each dataset's size and episode returns (mean/min/max, over its episodes; an episode
// cut off by the end of the file is left out when there are others).
// Exit code: 0 done, 1 a dataset could not be made, 2 bad arguments or recipe.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <sstream>

#include "dataset_maker.hpp"
#include "runtime/build_stamp.hpp"

using namespace hipode;

namespace {

std::string self_dir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Make the D4RL-style datasets of the recipe files (deploy/datasets/<task>.yaml) with hipode-collect.\n"
               "  hipode-make-datasets                      every kind of every task at D4RL size\n"
               "  hipode-make-datasets --task hopper --kind medium-replay --scale 0.2"};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-make-datasets"));
  launch::DatasetRequest request;
  request.recipes_dir = std::string(HIPODE_SOURCE_DIR) + "/deploy/datasets";
  request.bin_dir = self_dir();
  bool json_out = false, list = false;
  app.add_option("--task", request.tasks, "the recipe file <recipes>/<task>.yaml (repeatable; default: every recipe there)");
  app.add_option("--kind", request.kinds, "kinds to make (repeatable; default: every kind of each recipe)");
  auto* scale_option = app.add_option("--scale", request.scale, "multiply every segment's steps by this")
                           ->check(CLI::Range(1e-6, 100.0))
                           ->capture_default_str();
  app.add_flag("--default", request.use_default,
               "each recipe's default kind and scale (the main job's embedded dataset); recipes without one are "
               "skipped unless named by --task")
      ->excludes(scale_option);
  app.add_option("--recipes", request.recipes_dir, "folder of the recipe files")->capture_default_str();
  app.add_option("--out-dir", request.out_dir, "where the files go")->capture_default_str();
  app.add_option("--bin-dir", request.bin_dir, "where hipode-collect is")->capture_default_str();
  app.add_flag("--force", request.force, "make the files again even if they match their recipe");
  app.add_flag("--list", list, "print the file each kind would make and exit");
  app.add_flag("--json", json_out, "print a JSON summary as the last stdout line");
  CLI11_PARSE(app, argc, argv);

  try {
    launch::DatasetMaker maker(request);
    if (list) {
      for (const std::string& file : maker.files()) std::cout << file << "\n";
      return 0;
    }
    std::ostringstream table;
    const int failures = maker.make(table);
    std::cout << table.str();
    if (json_out) std::cout << nlohmann::json{{"tasks", maker.tasks()}, {"datasets", maker.summary()}}.dump() << std::endl;
    return failures ? 1 : 0;
  } catch (const launch::DatasetPlanError& e) {
    std::cerr << "hipode-make-datasets: " << e.what() << std::endl;
    return 2;
  }
}
