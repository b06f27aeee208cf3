#pragma once
// Ctrl-C for long studies. While an InterruptHandler lives, SIGINT and SIGTERM do not kill the
// process but ask the study to stop:
//   1st Ctrl-C   stop taking new jobs; the running ones finish and are recorded;
//   2nd Ctrl-C   abandon the running jobs as well (they are not recorded);
//   SIGTERM      both at once;
//   3rd Ctrl-C   the default action (the process dies; the results file still holds whole
//                lines only, so --resume works).

#include <atomic>
#include <memory>

namespace digihyd {

struct StopRequest {
  std::atomic<bool> stop_taking{false};
  std::atomic<bool> abandon{false};
  std::atomic<int> signals{0};
};

class InterruptHandler {
 public:
  explicit InterruptHandler(StopRequest* request);  // one handler at a time
  ~InterruptHandler();
  InterruptHandler(const InterruptHandler&) = delete;
  InterruptHandler& operator=(const InterruptHandler&) = delete;

 private:
  struct Saved;
  std::unique_ptr<Saved> saved_;
};

}  // namespace digihyd
