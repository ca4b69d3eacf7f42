// What hipode-make-datasets does, as a class: the D4RL-style datasets of the recipe files
// (deploy/datasets/<task>.yaml, recipe.hpp), each made by hipode-collect as a child process into
// <out_dir>/<task>-<kind>[-x<scale>].hdf5. A file that exists and matches its recipe (readable, the
// recipe's size, seed and segments in its metadata) and was made by this build (its "build"
// metadata: arithmetic and compiler) is kept. Constructing the maker reads and checks every
// recipe, kind and actor file first, so a typo fails in a second, not after an hour of collection.
#pragma once

#include <cstddef>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "recipe.hpp"

namespace hipode::launch {

struct DatasetRequest {
  std::string recipes_dir;          // the folder of <task>.yaml recipes
  std::vector<std::string> tasks;   // recipes to read; empty: every recipe of the folder
  std::vector<std::string> kinds;   // kinds to make; empty: every kind of each recipe
  double scale = 1;                 // every segment's steps times this
  bool use_default = false;         // each recipe's default kind and scale instead (skipping recipes
                                    // without one unless `tasks` names them)
  std::string out_dir = "data";
  std::string bin_dir;              // where hipode-collect is
  bool force = false;               // make the files again even if they match their recipe
};

// A request that cannot be planned: no recipe for a task, no such kind, no default, an actor file
// missing. The message names the file and what is wrong.
struct DatasetPlanError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The datasets a request names, and making them.
class DatasetMaker {
 public:
  explicit DatasetMaker(DatasetRequest request);  // throws DatasetPlanError
  DatasetMaker(const DatasetMaker&) = delete;
  DatasetMaker& operator=(const DatasetMaker&) = delete;

  // The tasks whose recipes were read, and the file of every dataset, in the order they are made.
  const std::vector<std::string>& tasks() const { return request_.tasks; }
  std::vector<std::string> files() const;

  // Makes every dataset that is missing or does not match, keeps the others; progress on stderr.
  // Writes a table of every file's size and episode returns to `table`; returns how many could not
  // be made (their hipode-collect log is named on stderr); throws DatasetPlanError if out_dir
  // cannot be made. summary(): a JSON object a dataset.
  int make(std::ostream& table);
  const nlohmann::json& summary() const { return summary_; }

 private:
  struct Job {  // a kind of a recipe at a scale
    std::size_t recipe;
    std::size_t kind;
    double scale;
  };
  std::string file_of(const Job& job) const;
  std::string resolve_actor(const std::string& actor) const;  // "" if it exists nowhere

  DatasetRequest request_;
  std::string root_;  // the repository root: recipe paths are relative to it
  std::vector<Recipe> recipes_;
  std::vector<Job> jobs_;
  nlohmann::json summary_ = nlohmann::json::array();
};

}  // namespace hipode::launch
