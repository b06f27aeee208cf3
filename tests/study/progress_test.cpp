#include "study/progress.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

struct Capture {
  Capture() : f(std::tmpfile()) {}
  ~Capture() { std::fclose(f); }
  std::string Text() const {
    std::fflush(f);
    std::rewind(f);
    std::string s;
    for (int c; (c = std::fgetc(f)) != EOF;) s += static_cast<char>(c);
    return s;
  }
  std::FILE* f;
};

ProgressOptions Options(std::FILE* f, bool terminal, double* clock) {
  ProgressOptions o;
  o.label = "envelope";
  o.unit = "points";
  o.stream = f;
  o.is_terminal = terminal ? 1 : 0;
  o.now_s = [clock] { return *clock; };
  return o;
}

TEST(ProgressTest, LineHasCountsRateAndEta) {
  Capture c;
  double t = 100.0;
  const ProgressReporter p(Options(c.f, false, &t), 81, 0);
  EXPECT_EQ(p.Line(0, 0, 0.0, 0.0), "envelope: 0/81 points, 0 s elapsed, ETA --");
  EXPECT_EQ(p.Line(27, 1, 27.0, 9.0),
            "envelope: 27/81 points (1 failed), 3 points/s, 9 s elapsed, ETA 18 s");
  EXPECT_EQ(p.Line(81, 0, 81.0, 300.0),
            "envelope: 81/81 points, 16 points/min, 5 min 00 s elapsed");
  // A resumed study: the rate counts only this session's jobs.
  const ProgressReporter resumed(Options(c.f, false, &t), 10, 6);
  EXPECT_EQ(resumed.Line(2, 0, 0.0, 60.0),
            "envelope: 8/10 points, 6 from before, 2 points/min, 1 min 00 s elapsed, ETA 1 min "
            "00 s");
}

TEST(ProgressTest, EtaWeighsTheJobsByCost) {
  Capture c;
  double t = 0.0;
  // 10 jobs of total cost 40 left; the first 2 done cost 20 (the long ones run first): half
  // of the work in 30 s leaves 30 s, where counting jobs would say 120 s.
  const ProgressReporter p(Options(c.f, false, &t), 10, 0, 40.0);
  EXPECT_NE(p.Line(2, 0, 20.0, 30.0).find("ETA 30 s"), std::string::npos)
      << p.Line(2, 0, 20.0, 30.0);
}

TEST(ProgressTest, LogOutputIsThrottled) {
  Capture c;
  double t = 0.0;
  ProgressReporter p(Options(c.f, false, &t), 1000, 0);
  for (int i = 0; i < 1000; ++i) {  // 1000 jobs in 20 s: at most one line per 5 s
    t = i * 0.02;
    p.Update(i, 0, 0.0);
  }
  p.Finish(1000, 0, 0.0);
  EXPECT_LE(p.lines_printed(), 5);
  EXPECT_GE(p.lines_printed(), 4);
  const std::string text = c.Text();
  EXPECT_EQ(text.find('\r'), std::string::npos);
  EXPECT_NE(text.find("envelope: 1000/1000 points"), std::string::npos) << text;
}

TEST(ProgressTest, TerminalRewritesOneLineAFewTimesASecond) {
  Capture c;
  double t = 0.0;
  ProgressReporter p(Options(c.f, true, &t), 100, 0);
  for (int i = 0; i < 100; ++i) {  // 100 updates in 2 s
    t = i * 0.02;
    p.Update(i, 0, 0.0);
  }
  EXPECT_LE(p.lines_printed(), 9);  // <= 4 per second
  p.Note("stopping");
  p.Finish(100, 0, 0.0);
  const std::string text = c.Text();
  EXPECT_NE(text.find('\r'), std::string::npos);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2);  // the note and the final line
}

TEST(ProgressTest, DisabledPrintsNothing) {
  Capture c;
  double t = 0.0;
  ProgressOptions o = Options(c.f, true, &t);
  o.enabled = false;
  ProgressReporter p(o, 3, 0);
  p.Update(1, 0, 0.0, true);
  p.Finish(3, 0, 0.0);
  EXPECT_TRUE(c.Text().empty());
}

TEST(ProgressTest, Durations) {
  EXPECT_EQ(FormatDuration(23.4), "23 s");
  EXPECT_EQ(FormatDuration(250.0), "4 min 10 s");
  EXPECT_EQ(FormatDuration(7500.0), "2 h 05 min");
  EXPECT_EQ(FormatDuration(-1.0), "--");
}

}  // namespace
}  // namespace digihyd
