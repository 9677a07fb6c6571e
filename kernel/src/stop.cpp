#include "ffit/kernel/stop.h"

#include <algorithm>
#include <atomic>
#include <chrono>

#include "call_state.h"
#include "ffit/kernel/control.h"

namespace ffit {
namespace {

std::atomic<bool> stop_flag{false};
static_assert(std::atomic<bool>::is_always_lock_free, "request_stop() must be async-signal-safe");

// How long the callback may go unasked while a call runs.
constexpr auto poll_interval = std::chrono::milliseconds(50);

const char* const stopped_message = "stopped by its callback";

long long now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Asks the callback (under its lock): `report`, with a fraction larger than any before (else
// not at all); else a poll, with the fraction so far, where the callback was last asked more than
// `poll_interval` ago. Its false stops the call.
void ask(detail::CallState& state, double fraction, bool report) {
  const long long interval = std::chrono::duration_cast<std::chrono::nanoseconds>(poll_interval).count();
  if (!report && now_ns() - state.last_ns.load(std::memory_order_relaxed) < interval) return; // (the polls' fast path)
  const std::lock_guard<std::mutex> lock(state.mutex);
  if (state.stopped.load(std::memory_order_relaxed)) return;
  const long long now = now_ns();
  if (report) {
    if (!(fraction > state.reported)) return;
    state.reported = fraction;
  } else if (now - state.last_ns.load(std::memory_order_relaxed) < interval) {
    return;
  }
  state.last_ns.store(now, std::memory_order_relaxed);
  if (!state.callback(std::max(state.reported, 0.0))) state.stopped.store(true, std::memory_order_relaxed);
}

} // namespace

namespace detail {
CallContext& current_call() {
  thread_local CallContext context;
  return context;
}

void report_done(CallState& state) {
  if (state.callback) ask(state, 1, true);
}
} // namespace detail

void request_stop() noexcept { stop_flag.store(true, std::memory_order_relaxed); }
bool stop_requested() noexcept { return stop_flag.load(std::memory_order_relaxed); }
void clear_stop_request() noexcept { stop_flag.store(false, std::memory_order_relaxed); }

void throw_if_stop_requested() {
  if (stop_requested()) throw Interrupted();
  detail::CallState* state = detail::current_call().state;
  if (!state) return;
  if (state->callback && !state->stopped.load(std::memory_order_relaxed)) ask(*state, 0, false);
  if (state->stopped.load(std::memory_order_relaxed)) throw Interrupted(stopped_message);
}

void report_progress(double fraction) {
  const detail::CallContext& context = detail::current_call();
  if (!context.state || !context.reports || !context.state->callback) return throw_if_stop_requested();
  ask(*context.state, context.from + (context.to - context.from) * std::clamp(fraction, 0.0, 1.0), true);
  throw_if_stop_requested();
}

void progress_span(double from, double to, const std::function<void()>& work) {
  detail::CallContext inner = detail::current_call();
  const double a = inner.from + (inner.to - inner.from) * std::clamp(from, 0.0, 1.0);
  const double b = inner.from + (inner.to - inner.from) * std::clamp(to, 0.0, 1.0);
  inner.from = a, inner.to = std::max(a, b), inner.span = true;
  const detail::CallContextGuard guard(inner);
  work();
  report_progress(1);
}

void without_progress(const std::function<void()>& work) {
  detail::CallContext silent = detail::current_call();
  silent.reports = false;
  const detail::CallContextGuard guard(silent);
  work();
}

} // namespace ffit
