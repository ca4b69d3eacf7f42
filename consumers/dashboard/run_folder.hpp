// A finished run for hipode-dashboard --run DIR: a hipode-launch run folder (its summary.json),
// a folder of several (runs of the same pipeline with other seeds), or an experiment's results
// (hipode-experiment's learner records, results/<name>/). Learners of the same name (a pipeline's
// stage) or the same dataset, learner and condition (an experiment's) are one group: its curve is
// the mean over the seeds, with a band of one standard deviation.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace hipode::dashboard {

// The page's state in "run" mode: {mode, title, source, groups: [{label, panel (the chart: an
// experiment's dataset and learner, "" for pipeline runs), line (its name there), augmented, seeds, steps,
// mean: [[step, score]], band: [[step, lo, hi]], last_mean, last_std, best_mean, runs}], components,
// notes}. A file that cannot be read is named in notes and left out; a folder with no run at all
// throws std::runtime_error saying what was looked for.
nlohmann::json load_run_folder(const std::string& dir);

}  // namespace hipode::dashboard
