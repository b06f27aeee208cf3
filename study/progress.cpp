#include "study/progress.h"

#include <unistd.h>

#include <chrono>
#include <cmath>

#include <fmt/format.h>

namespace digihyd {

namespace {

double SteadyNowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "--";
  const long s = std::lround(seconds);
  if (s >= 3600) return fmt::format("{} h {:02} min", s / 3600, (s % 3600) / 60);
  if (s >= 60) return fmt::format("{} min {:02} s", s / 60, s % 60);
  return fmt::format("{} s", s);
}

ProgressReporter::ProgressReporter(ProgressOptions options, int total, int already_done,
                                   double total_cost)
    : o_(std::move(options)), total_(total), already_done_(already_done), total_cost_(total_cost) {
  if (!o_.now_s) o_.now_s = SteadyNowS;
  tty_ = o_.is_terminal >= 0 ? o_.is_terminal != 0
                             : (o_.stream != nullptr && ::isatty(::fileno(o_.stream)) == 1);
  start_s_ = o_.now_s();
  last_print_s_ = start_s_;
}

std::string ProgressReporter::Line(int finished, int failed, double finished_cost,
                                   double elapsed_s) const {
  const int done = already_done_ + finished;
  std::string s = fmt::format("{}: {}/{} {}", o_.label, done, total_, o_.unit);
  if (failed > 0) s += fmt::format(" ({} failed)", failed);
  if (already_done_ > 0) s += fmt::format(", {} from before", already_done_);
  if (finished > 0 && elapsed_s > 0.0) {
    const double rate = finished / elapsed_s;
    s += rate >= 1.0 ? fmt::format(", {:.2g} {}/s", rate, o_.unit)
                     : fmt::format(", {:.2g} {}/min", rate * 60.0, o_.unit);
  }
  s += fmt::format(", {} elapsed", FormatDuration(elapsed_s));
  const int left = total_ - done;
  if (left > 0) {
    double eta = -1.0;  // "--" until something has finished
    if (total_cost_ > 0.0 && finished_cost > 0.0) {
      eta = (total_cost_ - finished_cost) * elapsed_s / finished_cost;
    } else if (finished > 0) {
      eta = left * elapsed_s / finished;
    }
    s += ", ETA " + FormatDuration(eta);
  }
  return s;
}

void ProgressReporter::Print(const std::string& line, bool final) {
  if (tty_) {
    std::fprintf(o_.stream, "\r%s\033[K%s", line.c_str(), final ? "\n" : "");
    line_open_ = !final;
  } else {
    std::fprintf(o_.stream, "%s\n", line.c_str());
  }
  std::fflush(o_.stream);
  ++lines_printed_;
  last_line_ = line;
  printed_any_ = true;
}

void ProgressReporter::Update(int finished, int failed, double finished_cost, bool force) {
  if (!o_.enabled) return;
  const double now = o_.now_s();
  const double interval = tty_ ? o_.tty_interval_s : o_.log_interval_s;
  if (!force && printed_any_ && now - last_print_s_ < interval) return;
  if (!force && !printed_any_ && !tty_ && now - start_s_ < interval) return;
  last_print_s_ = now;
  Print(Line(finished, failed, finished_cost, now - start_s_), false);
}

void ProgressReporter::Note(const std::string& message) {
  if (!o_.enabled) return;
  if (line_open_) {
    std::fprintf(o_.stream, "\r\033[K%s\n", message.c_str());
    std::fprintf(o_.stream, "%s", last_line_.c_str());
  } else {
    std::fprintf(o_.stream, "%s\n", message.c_str());
  }
  std::fflush(o_.stream);
}

void ProgressReporter::Finish(int finished, int failed, double finished_cost) {
  if (!o_.enabled) return;
  Print(Line(finished, failed, finished_cost, o_.now_s() - start_s_), true);
}

}  // namespace digihyd
