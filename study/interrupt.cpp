#include "study/interrupt.h"

#include <csignal>

namespace digihyd {

namespace {

std::atomic<StopRequest*> g_request{nullptr};

extern "C" void OnStopSignal(int sig) {
  StopRequest* r = g_request.load();
  if (r == nullptr) return;
  const int n = r->signals.fetch_add(1) + 1;
  r->stop_taking.store(true);
  if (sig == SIGTERM || n >= 2) r->abandon.store(true);
  if (n >= 3) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
}

}  // namespace

struct InterruptHandler::Saved {
  struct sigaction int_action {};
  struct sigaction term_action {};
};

InterruptHandler::InterruptHandler(StopRequest* request) : saved_(std::make_unique<Saved>()) {
  g_request.store(request);
  struct sigaction a {};
  a.sa_handler = OnStopSignal;
  sigemptyset(&a.sa_mask);
  a.sa_flags = SA_RESTART;
  sigaction(SIGINT, &a, &saved_->int_action);
  sigaction(SIGTERM, &a, &saved_->term_action);
}

InterruptHandler::~InterruptHandler() {
  sigaction(SIGINT, &saved_->int_action, nullptr);
  sigaction(SIGTERM, &saved_->term_action, nullptr);
  g_request.store(nullptr);
}

}  // namespace digihyd
