// The launcher's progress in a terminal: one block of text (the progress table) redrawn in place
// with ANSI escapes instead of appended again, messages printed above it, and a progress bar of
// what a stage says it has done. hipode-launch uses it when stderr is a terminal (--progress auto,
// or tty); into a file or pipe the tables are appended as lines (--progress lines).
#pragma once

#include <iosfwd>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace hipode::launch {

// A block redrawn in place on a terminal: draw() moves the cursor up over the block drawn last
// ("\x1b[<n>F", n its lines), clears from there down ("\x1b[J") and writes the new one; message()
// clears the block, writes the text and draws the block again below it, so nothing written
// between two draws is overwritten. With a terminal size, every line is cut to the width (a line
// that wrapped would take two rows and the count would be wrong) and the block to the height
// (rows scrolled off the top cannot be moved back to). Not thread-safe (AboveTable is).
class LiveTable {
 public:
  explicit LiveTable(std::ostream& out) : out_(out) {}

  // 0: unknown, not cut.
  void set_terminal_size(int columns, int rows) {
    columns_ = columns;
    rows_ = rows;
  }
  void draw(const std::string& block);
  // `text` above the block; a missing last newline is added.
  void message(const std::string& text);
  // Leaves the block on screen as it is: what comes next is written below it.
  void release();
  int lines_on_screen() const { return lines_; }

 private:
  void clear();
  void show();

  std::ostream& out_;
  std::string block_;  // the block as drawn (cut to the terminal)
  int lines_ = 0;      // of the block now on screen, 0 if none
  int columns_ = 0, rows_ = 0;
};

// While it lives, what is written to `stream` (std::cerr) goes above the table: whole lines are
// handed to LiveTable::message (a line not ended yet waits for its newline). Any thread may write
// to the stream (a DDS library's logging thread does); draw() and release() take the same lock.
// The stream's own buffer is given back when it ends, with a line left unended written out.
class AboveTable {
 public:
  AboveTable(std::ostream& stream, LiveTable& table);
  ~AboveTable();
  AboveTable(const AboveTable&) = delete;
  AboveTable& operator=(const AboveTable&) = delete;

  void draw(const std::string& block);
  void release();
  // Whether lines went above the table since it was last drawn: the table below them is the one
  // from before them, which they may have made stale ("... finished" above "running").
  bool messages_since_draw();

 private:
  class LineBuffer;
  std::ostream& stream_;
  std::streambuf* original_;
  LiveTable& table_;
  std::mutex mutex_;
  bool messages_since_draw_ = false;
  std::unique_ptr<LineBuffer> buffer_;
};

// The size of the terminal on `fd`, if it is one.
struct TerminalSize {
  int columns = 0, rows = 0;
};
std::optional<TerminalSize> terminal_size(int fd);

// A fixed-width bar of done/total, e.g. "[#####-----]  52%"; both floored, so it is full only at
// total. "" when total is 0 or done exceeds it: nothing is known then.
std::string progress_bar(unsigned long long done, unsigned long long total, int cells = 10);

// The first "N/M" or "N of M" (N <= M, M > 0) in a status text, as a stage says how far it is:
// "step 1200/5000", "training 32/200", "generating: 16384 of 80000 states", "publishing 'x': 5/9".
struct Fraction {
  unsigned long long done = 0, total = 0;
};
std::optional<Fraction> fraction_in(const std::string& text);

}  // namespace hipode::launch
