#include "ffit/kernel/parallel.h"

#include <algorithm>
#include <atomic>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include "ffit/kernel/stop.h"

namespace ffit {

// Both paths ask for a stop (Ctrl-C) between ranges: a loop over millions of points ends within
// one range of the request (TBB cancels the other tasks and rethrows Interrupted here).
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
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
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
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t n = r.begin(); n < r.end(); ++n) {
      throw_if_stop_requested();
      body(order[next++]);
    }
  }, tbb::simple_partitioner());
}

void parallel_invoke(const std::function<void()>& first, const std::function<void()>& second) {
  if (max_threads() <= 1) {
    first();
    second();
    return;
  }
  tbb::parallel_invoke(first, second);
}

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(int threads) : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads)) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads > 0) impl_ = std::make_unique<Impl>(threads);
}
ThreadLimit::~ThreadLimit() = default;

int max_threads() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

void start_worker_threads() {
  if (max_threads() > 1) tbb::this_task_arena::enqueue([] {});
}

} // namespace ffit
