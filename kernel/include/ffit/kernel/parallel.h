/// \file
/// ffit's parallel loops, on TBB (Debian's libtbb-dev), behind a plain interface so that no
/// public header includes TBB. Loops that use it write one result per index and reduce in index
/// order afterwards, so a run gives the same answer on any number of threads.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

namespace ffit {

/// Calls `body(begin, end)` on disjoint ranges that cover `[0, n)`, on TBB's worker threads
/// (or inline when `n` is below `grain` or one thread is allowed). `body` must be safe to run
/// concurrently on disjoint ranges. \throw Interrupted (stop.h) when a stop is requested: the
/// loop asks between ranges (inline, ranges of 65,536 indices).
void parallel_for(std::size_t n, const std::function<void(std::size_t begin, std::size_t end)>& body,
                  std::size_t grain = 256);

/// Calls `body(k)` once for each `k` of `order`, taken in that order by whichever thread is free
/// (one after the other where one thread is allowed): for a few long tasks of unequal length,
/// listed the longest first, so that the last to start are the shortest. `body` must be safe to
/// run concurrently on distinct `k`. \throw Interrupted (stop.h) when a stop is requested: asked
/// before each task.
void parallel_each(const std::vector<std::size_t>& order, const std::function<void(std::size_t k)>& body);

/// Runs `first` and `second`, side by side on TBB's worker threads where more than one thread is
/// allowed (else one after the other, `first` first), and returns when both have. They must be
/// safe to run concurrently. An exception from either is rethrown.
void parallel_invoke(const std::function<void()>& first, const std::function<void()>& second);

/// While it lives, ffit's loops use at most `threads` threads (0: no limit, TBB's default of one
/// per core). Wraps `tbb::global_control`: it caps every TBB loop of the process, the
/// application's own too, so it is for a program that is its own job (the `ffit` tool); a library
/// call is limited by its own `CallControl::threads` (control.h).
class ThreadLimit {
 public:
  /// At most `threads` threads while it lives (0: one per core).
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The number of threads ffit's loops may use now: the process's limit (`ThreadLimit`), and the
/// arena's where a call runs in one of its own (`CallControl::threads`).
int max_threads();

/// Starts TBB's worker threads now, in the background (a task that does nothing, enqueued), and
/// returns at once: a process's first parallel loop otherwise runs on its own thread alone until
/// they are up (the set-up of a region then takes the time of one thread where the worker comes
/// late). For a program about to read its input; nothing when one thread is allowed.
void start_worker_threads();

} // namespace ffit
