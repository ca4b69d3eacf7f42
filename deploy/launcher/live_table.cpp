#include "live_table.hpp"

#include <sys/ioctl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <regex>
#include <streambuf>
#include <vector>

namespace hipode::launch {

namespace {

// The prefix of `line` that shows as at most `columns` characters (UTF-8: continuation bytes
// take no column).
std::string cut_to_columns(const std::string& line, int columns) {
  int shown = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    if ((static_cast<unsigned char>(line[i]) & 0xC0) == 0x80) continue;
    if (shown++ == columns) return line.substr(0, i);
  }
  return line;
}

}  // namespace

void LiveTable::draw(const std::string& block) {
  std::vector<std::string> lines;
  for (size_t start = 0; start < block.size();) {
    const size_t end = block.find('\n', start);
    lines.push_back(block.substr(start, end == std::string::npos ? std::string::npos : end - start));
    start = end == std::string::npos ? block.size() : end + 1;
  }
  // Below rows - 1 lines, so that the cursor can still reach the block's first line.
  if (rows_ >= 3 && int(lines.size()) > rows_ - 1) {
    const size_t kept = size_t(rows_ - 2);
    const std::string more = "... " + std::to_string(lines.size() - kept) + " more lines (a taller terminal shows them)";
    lines.resize(kept);
    lines.push_back(more);
  }
  std::string fitted;
  for (const std::string& line : lines) fitted += (columns_ > 1 ? cut_to_columns(line, columns_ - 1) : line) + "\n";
  clear();
  block_ = std::move(fitted);
  show();
}

void LiveTable::message(const std::string& text) {
  clear();
  out_ << text;
  if (text.empty() || text.back() != '\n') out_ << '\n';
  show();
}

void LiveTable::release() {
  block_.clear();
  lines_ = 0;
}

void LiveTable::clear() {
  if (lines_ > 0) out_ << "\x1b[" << lines_ << "F\x1b[J";
  lines_ = 0;
}

void LiveTable::show() {
  out_ << block_ << std::flush;
  lines_ = int(std::count(block_.begin(), block_.end(), '\n'));
}

// No put area: every character comes through xsputn/overflow, under the owner's lock; whole
// lines leave at sync (std::cerr is unitbuf: after every <<).
class AboveTable::LineBuffer : public std::streambuf {
 public:
  explicit LineBuffer(AboveTable& owner) : owner_(owner) {}

  // The lines not handed on yet, and what follows the last of them.
  void hand_on(bool everything) {
    const size_t end = everything ? pending_.size() : pending_.rfind('\n') + 1;  // npos + 1 == 0: no line
    if (end == 0 || pending_.empty()) return;
    owner_.table_.message(pending_.substr(0, end));
    owner_.messages_since_draw_ = true;
    pending_.erase(0, end);
  }

 protected:
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    const std::lock_guard<std::mutex> lock(owner_.mutex_);
    pending_.append(s, size_t(n));
    return n;
  }
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    const std::lock_guard<std::mutex> lock(owner_.mutex_);
    pending_.push_back(traits_type::to_char_type(c));
    return c;
  }
  int sync() override {
    const std::lock_guard<std::mutex> lock(owner_.mutex_);
    hand_on(false);
    return 0;
  }

 private:
  AboveTable& owner_;
  std::string pending_;
};

AboveTable::AboveTable(std::ostream& stream, LiveTable& table)
    : stream_(stream), original_(stream.rdbuf()), table_(table), buffer_(std::make_unique<LineBuffer>(*this)) {
  stream_.rdbuf(buffer_.get());
}

AboveTable::~AboveTable() {
  stream_.rdbuf(original_);
  const std::lock_guard<std::mutex> lock(mutex_);
  buffer_->hand_on(true);
}

void AboveTable::draw(const std::string& block) {
  const std::lock_guard<std::mutex> lock(mutex_);
  table_.draw(block);
  messages_since_draw_ = false;
}

bool AboveTable::messages_since_draw() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return messages_since_draw_;
}

void AboveTable::release() {
  const std::lock_guard<std::mutex> lock(mutex_);
  table_.release();
}

std::optional<TerminalSize> terminal_size(int fd) {
  winsize ws{};
  if (::ioctl(fd, TIOCGWINSZ, &ws) != 0 || ws.ws_col == 0) return std::nullopt;
  return TerminalSize{ws.ws_col, ws.ws_row};
}

std::string progress_bar(unsigned long long done, unsigned long long total, int cells) {
  if (total == 0 || done > total) return "";
  const long double ratio = static_cast<long double>(done) / static_cast<long double>(total);
  // Floored, and never full before the end (a ratio of huge counts may round up to 1).
  int filled = int(std::floor(ratio * cells)), percent = int(std::floor(ratio * 100));
  if (done < total) filled = std::min(filled, cells - 1), percent = std::min(percent, 99);
  char pct[8];
  std::snprintf(pct, sizeof pct, "%3d%%", percent);
  std::string bar = "[";
  bar.append(size_t(filled), '#').append(size_t(cells - filled), '-').append("] ").append(pct);
  return bar;
}

std::optional<Fraction> fraction_in(const std::string& text) {
  // Whole numbers only: not the end of a decimal before, not the start of one after.
  static const std::regex pattern("(^|[^0-9.])([0-9]+)(/| of )([0-9]+)(?![0-9]|\\.[0-9])");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), pattern); it != std::sregex_iterator(); ++it) {
    try {
      const Fraction f{std::stoull((*it)[2]), std::stoull((*it)[4])};
      if (f.total > 0 && f.done <= f.total) return f;
    } catch (const std::out_of_range&) {
    }
  }
  return std::nullopt;
}

}  // namespace hipode::launch
