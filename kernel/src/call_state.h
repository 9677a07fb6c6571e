// The state of a controlled call (ffit/kernel/control.h), shared by stop.cpp (the stop checks,
// the progress reports) and parallel.cpp (the arena, and the state carried into worker threads).
#pragma once

#include <atomic>
#include <functional>
#include <mutex>

namespace ffit::detail {

struct CallState {
  std::function<bool(double)> callback;
  std::mutex mutex;     // one callback at a time; guards `reported`
  double reported = -1; // the largest fraction reported (-1: none yet)
  // the callback's last call (steady clock, ns): read without the lock by the polls' fast path
  std::atomic<long long> last_ns{0};
  std::atomic<bool> stopped{false};
};

// What a thread works for: the controlled call (none outside one), whether its reports count, and
// the share of the call's progress they are (a report of f is `from + (to - from) f`); `span`: the
// share was opened by `progress_span` for the calls it runs, which a nested controlled call takes
// as its own (its reports mapped into it) rather than reporting nothing.
struct CallContext {
  CallState* state = nullptr;
  bool reports = true;
  double from = 0, to = 1;
  bool span = false;
};

// This thread's context.
CallContext& current_call();

// Tells the callback the call is done (1), whatever it answers: the work is complete.
void report_done(CallState& state);

// Sets this thread's context while it lives (a worker running a task of a controlled call).
class CallContextGuard {
 public:
  explicit CallContextGuard(const CallContext& context) : saved_(current_call()) { current_call() = context; }
  ~CallContextGuard() { current_call() = saved_; }
  CallContextGuard(const CallContextGuard&) = delete;
  CallContextGuard& operator=(const CallContextGuard&) = delete;

 private:
  CallContext saved_;
};

} // namespace ffit::detail
