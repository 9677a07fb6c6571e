#include "ffit/kernel/parallel.h"

#include <algorithm>
#include <atomic>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include "call_state.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"

namespace ffit {

// Both paths ask for a stop (Ctrl-C, or the call's callback) between ranges: a loop over millions
// of points ends within one range of the request (TBB cancels the other tasks and rethrows
// Interrupted here). The worker threads work for the calling thread's controlled call (control.h)
// while they run its loop's tasks.
void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body, std::size_t grain) {
  if (n == 0) return;
  if (n <= grain || max_threads() <= 1) {
    constexpr std::size_t chunk = 65536;
    for (std::size_t begin = 0; begin < n; begin += chunk) {
      throw_if_stop_requested();
      body(begin, std::min(n, begin + chunk));
    }
    return;
  }
  const detail::CallContext context = detail::current_call();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    const detail::CallContextGuard guard(context);
    throw_if_stop_requested();
    body(r.begin(), r.end());
  });
}

void parallel_each(const std::vector<std::size_t>& order, const std::function<void(std::size_t)>& body) {
  if (order.size() <= 1 || max_threads() <= 1) {
    for (std::size_t k : order) {
      throw_if_stop_requested();
      body(k);
    }
    return;
  }
  // (every range split down to one task, each of which takes the next of `order`: a thread that
  // finishes early takes what is left, whatever TBB's split)
  std::atomic<std::size_t> next{0};
  const detail::CallContext context = detail::current_call();
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, order.size(), 1),
      [&](const tbb::blocked_range<std::size_t>& r) {
        const detail::CallContextGuard guard(context);
        for (std::size_t n = r.begin(); n < r.end(); ++n) {
          throw_if_stop_requested();
          body(order[next++]);
        }
      },
      tbb::simple_partitioner());
}

void parallel_invoke(const std::function<void()>& first, const std::function<void()>& second) {
  if (max_threads() <= 1) {
    first();
    second();
    return;
  }
  const detail::CallContext context = detail::current_call();
  tbb::parallel_invoke(
      [&] {
        const detail::CallContextGuard guard(context);
        first();
      },
      [&] {
        const detail::CallContextGuard guard(context);
        second();
      });
}

void run_controlled(const CallControl& control, const std::function<void()>& work) {
  if (control.threads < 0)
    throw InvalidArgument("a call's threads must be 0 (the arena's) or more, not " + std::to_string(control.threads));
  detail::CallContext& outer = detail::current_call();
  if (control.empty() && outer.state) {
    // part of the call it is in: its progress that call's share given by `progress_span`, or none
    if (!outer.span) return without_progress(work);
    detail::CallContext share = outer;
    share.span = false; // (the calls it makes in turn report nothing unless it opens a share for them)
    const detail::CallContextGuard guard(share);
    report_progress(0);
    work();
    report_progress(1);
    return;
  }
  detail::CallState state;
  state.callback = control.callback;
  const auto run = [&] {
    const detail::CallContextGuard guard(detail::CallContext{&state, true});
    report_progress(0);
    work();
    detail::report_done(state); // (a false now stops nothing: the work is done)
  };
  if (control.threads == 0) return run();
  tbb::task_arena arena(control.threads);
  arena.execute(run);
}

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(int threads)
      : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads)) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads > 0) impl_ = std::make_unique<Impl>(threads);
}
ThreadLimit::~ThreadLimit() = default;

int max_threads() {
  // (the process's limit, and the arena's where a call has one of its own)
  const auto limit = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  return static_cast<int>(
      std::min<std::size_t>(limit, static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()))));
}

void start_worker_threads() {
  if (max_threads() > 1) tbb::this_task_arena::enqueue([] {});
}

} // namespace ffit
