#pragma once
// Progress of a study on stderr: done/total, failures, rate and ETA.
//
//   envelope: 37/81 points (2 failed), 1.9 points/s, 19 s elapsed, ETA 23 s
//
// On a terminal one line is rewritten in place, at most every `tty_interval_s`; otherwise a
// plain line is printed at most every `log_interval_s` (and when the study ends). Rate and ETA
// count only the jobs finished in this session, not the ones a resumed study found done. The
// ETA weighs the jobs by their cost hints when given (a study runs its longest jobs first, so a
// count-based ETA would start too high).

#include <cstdio>
#include <functional>
#include <string>

namespace digihyd {

struct ProgressOptions {
  bool enabled = true;
  std::string label = "study";  // "envelope"
  std::string unit = "jobs";    // "points"
  std::FILE* stream = stderr;
  int is_terminal = -1;  // -1: ask isatty(stream)
  double tty_interval_s = 0.25;
  double log_interval_s = 5.0;
  std::function<double()> now_s;  // seconds on a steady clock; default std::chrono::steady_clock
};

class ProgressReporter {
 public:
  // `total` jobs, of which `already_done` were finished before this session; `total_cost` the
  // sum of the cost hints of the jobs left (0: every job costs the same).
  ProgressReporter(ProgressOptions options, int total, int already_done, double total_cost = 0.0);
  // Called with the counts of this session (finished includes failed) and the cost hints of
  // the finished jobs; prints when the throttle allows or `force` is set.
  void Update(int finished, int failed, double finished_cost, bool force = false);
  // A message on a line of its own (the progress line is redrawn after it on a terminal).
  void Note(const std::string& message);
  // The last line (always printed when enabled).
  void Finish(int finished, int failed, double finished_cost);
  // The progress line for these counts at elapsed time `elapsed_s` (no I/O).
  std::string Line(int finished, int failed, double finished_cost, double elapsed_s) const;
  int lines_printed() const { return lines_printed_; }

 private:
  void Print(const std::string& line, bool final);
  ProgressOptions o_;
  int total_, already_done_;
  double total_cost_;
  bool tty_;
  double start_s_, last_print_s_;
  bool printed_any_ = false;
  bool line_open_ = false;  // a terminal line without its newline yet
  int lines_printed_ = 0;
  std::string last_line_;
};

// "2 h 05 min", "4 min 10 s", "23 s".
std::string FormatDuration(double seconds);

}  // namespace digihyd
