// The launcher's progress redrawn in place (deploy/launcher/live_table.hpp), on string streams:
// the exact escape sequences of a redraw, messages above the redrawn table, lines cut to the
// terminal, what a stream redirected above the table hands on, and the progress bars of what
// stages say. No processes, no DDS (hipode-launch --progress tty as a process: launch_test.cpp).
#include "live_table.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <thread>
#include <vector>

namespace hipode::launch {
namespace {

TEST(LiveTable, RedrawsInPlaceAndPrintsAMessageAboveTheRedrawnTable) {
  std::ostringstream out;
  LiveTable table(out);
  table.draw("== p at 1 s ==\nstage  state\nproduce  running\n");
  EXPECT_EQ(out.str(), "== p at 1 s ==\nstage  state\nproduce  running\n") << "nothing to clear the first time";
  EXPECT_EQ(table.lines_on_screen(), 3);
  out.str("");
  table.draw("== p at 2 s ==\nstage  state\nproduce  running\nrecord  waiting\n");
  // Up 3 lines to the first of the last table, cleared to the end of the screen, the new one.
  EXPECT_EQ(out.str(), "\x1b[3F\x1b[J== p at 2 s ==\nstage  state\nproduce  running\nrecord  waiting\n");
  out.str("");
  table.message("hipode-launch: started record (pid 42, cyclone)");
  // The 4 lines cleared, the message (newline added), the same table again below it.
  EXPECT_EQ(out.str(),
            "\x1b[4F\x1b[Jhipode-launch: started record (pid 42, cyclone)\n"
            "== p at 2 s ==\nstage  state\nproduce  running\nrecord  waiting\n");
  EXPECT_EQ(table.lines_on_screen(), 4);
  out.str("");
  table.release();
  table.message("after the run\n");
  EXPECT_EQ(out.str(), "after the run\n") << "a released table stays on screen untouched";
  EXPECT_EQ(table.lines_on_screen(), 0);
}

TEST(LiveTable, AMessageBeforeAnyTableIsPrintedAsItIs) {
  std::ostringstream out;
  LiveTable table(out);
  table.message("one\ntwo\n");
  EXPECT_EQ(out.str(), "one\ntwo\n");
  table.draw("t\n");
  EXPECT_EQ(out.str(), "one\ntwo\nt\n");
}

TEST(LiveTable, CutsLinesToTheTerminalWidthAndTheTableToItsHeight) {
  std::ostringstream out;
  LiveTable table(out);
  table.set_terminal_size(8, 5);
  // Cut to 7 columns (a full last column may wrap); UTF-8 counted by characters, not bytes.
  table.draw("0123456789\n\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\nshort\n");
  EXPECT_EQ(out.str(), "0123456\n\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\xc2\xb1\nshort\n");
  out.str("");
  // 6 lines on 5 rows: 3 kept and a line saying how many are not shown, 4 in all (below 5).
  table.set_terminal_size(0, 5);
  table.draw("a\nb\nc\nd\ne\nf\n");
  EXPECT_EQ(out.str(), "\x1b[3F\x1b[Ja\nb\nc\n... 3 more lines (a taller terminal shows them)\n");
  EXPECT_EQ(table.lines_on_screen(), 4);
}

TEST(AboveTable, WholeLinesWrittenToTheStreamGoAboveTheTable) {
  std::ostringstream terminal, elsewhere;
  LiveTable table(terminal);
  std::ostream err(elsewhere.rdbuf());
  err << std::unitbuf;  // as std::cerr
  {
    AboveTable above(err, table);
    above.draw("T1\nT2\n");
    EXPECT_FALSE(above.messages_since_draw());
    err << "warning: " << 3 << " readers" << std::endl;
    EXPECT_EQ(terminal.str(), "T1\nT2\n\x1b[2F\x1b[Jwarning: 3 readers\nT1\nT2\n");
    EXPECT_TRUE(above.messages_since_draw()) << "the table below the message is the one from before it";
    terminal.str("");
    err << "half a line";
    EXPECT_EQ(terminal.str(), "") << "a line not ended waits for its newline";
    err << ", the rest\nand a second\n";
    EXPECT_EQ(terminal.str(), "\x1b[2F\x1b[Jhalf a line, the rest\nand a second\nT1\nT2\n");
    above.draw("T3\n");
    EXPECT_FALSE(above.messages_since_draw());
    terminal.str("");
    above.release();
    err << "unended at the end";
  }
  EXPECT_EQ(terminal.str(), "unended at the end\n") << "handed on when the redirection ends";
  EXPECT_EQ(elsewhere.str(), "") << "nothing reached the stream's own buffer";
  terminal.str("");
  err << "direct\n";
  EXPECT_EQ(elsewhere.str(), "direct\n") << "the stream has its buffer back";
}

TEST(AboveTable, LinesFromSeveralThreadsArriveWhole) {
  std::ostringstream terminal, elsewhere;
  LiveTable table(terminal);
  std::ostream err(elsewhere.rdbuf());
  err << std::unitbuf;
  {
    AboveTable above(err, table);
    std::vector<std::thread> writers;
    for (int t = 0; t < 4; ++t)
      writers.emplace_back([&err, t] {
        // An ostream of its own on the redirected buffer: a stream object's state is not shared
        // between threads (std::cerr's is, but it is synchronized).
        std::ostream mine(err.rdbuf());
        mine << std::unitbuf;
        for (int i = 0; i < 200; ++i) mine << "thread " + std::to_string(t) + " line " + std::to_string(i) + "\n";
      });
    for (int i = 0; i < 50; ++i) above.draw("table " + std::to_string(i) + "\n");
    for (auto& w : writers) w.join();
  }
  std::istringstream lines(terminal.str());
  int messages = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("thread ", 0) == 0 || line.find("F\x1b[Jthread ") != std::string::npos) ++messages;
  }
  EXPECT_EQ(messages, 800);
}

TEST(ProgressBar, IsFlooredFixedWidthAndFullOnlyAtTheTotal) {
  EXPECT_EQ(progress_bar(52, 100), "[#####-----]  52%");
  EXPECT_EQ(progress_bar(0, 7), "[----------]   0%");
  EXPECT_EQ(progress_bar(7, 7), "[##########] 100%");
  EXPECT_EQ(progress_bar(999, 1000), "[#########-]  99%");
  EXPECT_EQ(progress_bar(999999999999999999ull, 1000000000000000000ull), "[#########-]  99%");
  EXPECT_EQ(progress_bar(1, 4, 4), "[#---]  25%");
  EXPECT_EQ(progress_bar(1, 0), "") << "nothing known";
  EXPECT_EQ(progress_bar(5, 3), "") << "not a fraction";
}

TEST(ProgressBar, FractionsAreReadFromWhatStagesSay) {
  const auto fraction = [](const std::string& text) {
    const auto f = fraction_in(text);
    return f ? std::to_string(f->done) + "/" + std::to_string(f->total) : std::string("none");
  };
  EXPECT_EQ(fraction("step 1200/5000, score 3.1 (best 4.0)"), "1200/5000");  // hipode-learn
  EXPECT_EQ(fraction("training 32/200"), "32/200");                          // hipode-augment's phases
  EXPECT_EQ(fraction("generating: 16384 of 80000 states, 120 accepted"), "16384/80000");
  EXPECT_EQ(fraction("publishing 'synthetic': 512/2997"), "512/2997");
  EXPECT_EQ(fraction("receiving 'real': 3000 transitions"), "none");
  EXPECT_EQ(fraction("waiting for data: 10 real, 0 synthetic"), "none");
  EXPECT_EQ(fraction("score 1.5/2.0"), "none") << "decimals are not counts";
  EXPECT_EQ(fraction("7/3 then 2/3"), "2/3") << "the first that is a fraction";
  EXPECT_EQ(fraction("0/0"), "none");
  EXPECT_EQ(fraction("99999999999999999999999/1 and 1/2"), "1/2") << "too large to be a count";
}

}  // namespace
}  // namespace hipode::launch
