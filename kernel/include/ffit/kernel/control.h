/// \file
/// Per-call control of ffit's long calls, in CGAL's convention: a callback that sees the call's
/// progress and stops it by returning false, and a thread limit that holds for the call alone
/// (a `tbb::task_arena` of its own), never for the process. Every long call's options hold one
/// (`FitOptions::control`, `TrackOptions::control`, `prepare_region`'s argument); an empty one
/// changes nothing.
///
/// The process-wide stop of `stop.h` (`request_stop`, for a signal handler) stays: it stops
/// every call in the process, and is for a program that is its own job (the `ffit` tool).
#pragma once

#include <functional>

namespace ffit {

/// How one long call is watched and run.
struct CallControl {
  /// Called with the fraction of the call done (from 0 to 1, never decreasing) as the call goes,
  /// and at least every 50 ms or so while it runs (with the fraction so far); returning false
  /// stops the call, which then throws `Interrupted` ("stopped by its callback") and writes
  /// nothing (its answer to the last call, with 1 once the work is done, stops nothing). It is called from the calling
  /// thread or from TBB's worker threads, never from two at once; it must not call ffit itself. Empty: no callback.
  std::function<bool(double progress)> callback;
  /// At most this many threads for this call (a `tbb::task_arena` of its own: the application's
  /// other TBB work keeps its own limit); 0: the calling thread's arena's (one per core unless
  /// the application set one).
  int threads = 0;
  /// Whether it does nothing (no callback, no thread limit).
  bool empty() const { return !callback && threads == 0; }
};

/// Runs `work` as one controlled call: in an arena of `control.threads` threads where it sets
/// some, with `control.callback` watching it. An empty control inside a controlled call (a
/// recognition inside a track) runs `work` as part of that call, which keeps its callback: the
/// inner call reports no progress of its own, unless the outer one gave it a share of its
/// progress (`progress_span`), into which its reports are then mapped. \throw Interrupted when the callback stops it;
/// whatever `work` throws. \throw InvalidArgument for negative `threads`.
void run_controlled(const CallControl& control, const std::function<void()>& work);

/// Reports, from inside a controlled call, the fraction of it done (clamped to [0, 1]; a fraction
/// below one reported before is ignored): the callback sees it, and its answer is obeyed.
/// Nothing outside a controlled call, or inside one that reports no progress. \throw Interrupted
/// when the callback returns false.
void report_progress(double fraction);

/// Runs `work` as the share from `from` to `to` (fractions of the share it is in, 0 to 1) of the
/// controlled call it is in: its progress reports, and those of one call it makes with an empty
/// `CallControl` (which is then part of this call), are mapped into that share, and the share is
/// reported done when `work` returns. A call that runs two library calls as one (a region's
/// set-up, then its recognition) gives its callback one sweep from 0 to 1 so. Outside a
/// controlled call it runs `work`.
void progress_span(double from, double to, const std::function<void()>& work);

/// Runs `work` with the progress reports of the calls it makes silenced (their stop requests and
/// the callback's polling still hold): for a call that reports its own progress in coarser steps
/// around parts that would report theirs.
void without_progress(const std::function<void()>& work);

} // namespace ffit
