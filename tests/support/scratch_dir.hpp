// A folder in the system's temporary directory for files a test writes and reads back, removed
// with all it holds when the object goes (also when a failed ASSERT returns early), so that the
// suite leaves nothing in /tmp. Named by a prefix, the process id and a counter: two suites at
// once (two checkouts, one machine) or two folders in one process never share one.
#pragma once

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>

namespace hipode::testing {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix)
      : path_(std::filesystem::temp_directory_path() /
              (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(next_number()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;  // a destructor must not throw; what cannot be removed stays
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // The path of a file `name` in the folder.
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  static int next_number() {
    static std::atomic<int> counter{0};
    return counter++;
  }
  std::filesystem::path path_;
};

}  // namespace hipode::testing
